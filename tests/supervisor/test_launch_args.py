"""`cgda run APP MODULE.PARAM=VALUE…` and sweeps (`--repeat`, `--seeds`): parsing, the override rule,
errors before anything starts, one real run and one real sweep of tiny apps."""
from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from ruamel.yaml import YAML

from modules.supervisor.app import AppError, check_app, load_app, read_app
from modules.supervisor.sweep import Sweep, parse_seeds
from shared.launch import apply_overrides, parse_overrides
from shared.yamlfile import YamlFileError

ROOT = Path(__file__).resolve().parents[2]
PAINT = ROOT / "apps" / "paint_iet.yaml"
CGDA = [sys.executable, "-m", "modules.cli"]
pytestmark = pytest.mark.timeout(60)


def planner_parameters(tree) -> dict:
    return next(m for m in tree["modules"] if m["id"] == "planner")["parameters"]


def cgda_run(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    """`cgda run ARGS` from the project root; ended by its pid (SIGINT, then SIGKILL) if it outlives `timeout`."""
    proc = subprocess.Popen([*CGDA, "run", *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
        pytest.fail(f"cgda run {' '.join(args)} still running after {timeout} s:\n{out}\n{err}")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


# -- parsing and the rule (no process) -----------------------------------------------------------------
def test_values_are_read_as_yaml_and_the_last_of_a_repeated_one_wins() -> None:
    assert parse_overrides(["planner.seed=3", "planner.epsilon=6.5", "planner.joints=[0, 1]", "sim.no-camera=true",
                            "planner.strategy=full", "planner.order=", "planner.seed=4"]) == {
        "planner": {"seed": 4, "epsilon": 6.5, "joints": [0, 1], "strategy": "full", "order": None},
        "sim": {"no-camera": True}}


@pytest.mark.parametrize("arg,message", [("planner.seed", "expected MODULE.PARAM=VALUE"),
                                         ("seed=3", "expected MODULE.PARAM=VALUE"),
                                         (".seed=3", "expected MODULE.PARAM=VALUE"),
                                         ("planner.x=[1, 2", "VALUE is not YAML")])
def test_a_malformed_launch_argument_is_named(arg: str, message: str) -> None:
    with pytest.raises(YamlFileError, match=re.escape(f"command line: '{arg}': {message}")):
        parse_overrides([arg])


def test_a_parameter_is_replaced_else_a_set_entry_else_added() -> None:
    overrides = parse_overrides(["planner.seed=3", "planner.epsilon=6", "planner.runs=runs/r",
                                 "planner.max-evaluations=200", "planner.segment=", "planner.exit=",
                                 'planner.options={"restarts": 2}'])
    tree = read_app(PAINT, overrides)
    params = planner_parameters(tree)
    assert params["runs"] == "runs/r" and params["max-evaluations"] == 200 and "exit" not in params
    assert params["set"] == ["strategy=iet", "optimizer=cmaes", "arm=rightArm", "joints=[0,1,3]", "seed=3",
                             "epsilon=6", "warm_start=true", 'options={"restarts": 2}']
    app = check_app(tree, PAINT)
    argv = app.module("planner").argv()
    assert argv[argv.index("--set") + 1:][:8] == params["set"] and argv[-2:] == ["--max-evaluations", "200"]


def test_an_unknown_module_or_literal_parameters_are_named_with_the_modules() -> None:
    with pytest.raises(AppError, match=r"command line: no module 'planer' to set seed on; "
                                       r"modules: sim, worker, tracker, control, planner"):
        read_app(PAINT, {"planer": {"seed": 3}}, source="command line")
    tree = YAML().load("name: t\nmodules:\n  - {id: raw, command: [sh], parameters: [-c, 'true']}\n")
    with pytest.raises(YamlFileError, match="raw.x: the parameters of 'raw' are literal arguments"):
        apply_overrides(tree, {"raw": {"x": 1}}, "here")


def test_an_override_is_validated_like_the_app_file() -> None:
    with pytest.raises(AppError, match=r"paint_iet.yaml:\d+: modules.sim.parameters.scene: Input should be a valid list"):
        load_app(PAINT, parse_overrides(["sim.scene={a: 1}"]))


def test_seeds_and_repeats_plan_the_runs_with_the_seed_on_the_main_module() -> None:
    assert parse_seeds("0..3") == [0, 1, 2, 3] and parse_seeds("5,1") == [5, 1] and parse_seeds("7") == [7]
    for bad in ("3..1", "a..b", "1,x", ""):
        with pytest.raises(AppError, match="--seeds"):
            parse_seeds(bad)
    app = load_app(PAINT)
    sweep = Sweep.plan(PAINT, app, ["planner.epsilon=6"], repeat=2, seeds="0..1")
    assert [(r.label, r.seed) for r in sweep.runs] == [("1-seed0", 0), ("2-seed0", 0), ("3-seed1", 1), ("4-seed1", 1)]
    args = sweep.args_for(sweep.runs[2], Path("/x/3-seed1"))
    assert args == ["planner.epsilon=6", "planner.seed=1", 'planner.runs="/x/3-seed1/reports"']
    assert planner_parameters(read_app(PAINT, parse_overrides(args)))["runs"] == "/x/3-seed1/reports"
    with pytest.raises(AppError, match="both set the seed"):
        Sweep.plan(PAINT, app, ["planner.seed=2"], repeat=1, seeds="1")
    with pytest.raises(AppError, match="no `main` module"):
        demo = ROOT / "apps" / "demo_bus.yaml"
        Sweep.plan(demo, load_app(demo), [], repeat=1, seeds="1")


# -- real runs ------------------------------------------------------------------------------------------
def test_an_unknown_module_exits_2_before_anything_starts(tmp_path: Path) -> None:
    done = cgda_run(str(PAINT), "planner.seed=3", "planer.epsilon=6", "--run-dir", str(tmp_path / "run"))
    assert done.returncode == 2
    assert "no module 'planer' to set epsilon on; modules: sim, worker, tracker, control, planner" in done.stderr
    assert not (tmp_path / "run").exists()


def tiny_app(tmp_path: Path, bus, module: str) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(bus.header("tiny") + f"main: job\nmodules:\n{module}")
    return path


def test_an_override_reaches_the_module_and_the_run_folder_copy(tmp_path: Path, bus, counter) -> None:
    app = tiny_app(tmp_path, bus, f"""  - id: job
    command: {counter('job')}
    parameters: {{exit-after: 100000, exit-code: 0}}
""")
    done = cgda_run(str(app), "job.exit-after=3", "job.exit-code=7", "--run-dir", str(tmp_path / "run"))
    assert done.returncode == 7, done.stdout + done.stderr
    assert "main module job ended: stopping the app with its exit code 7" in done.stdout
    copy = YAML().load((tmp_path / "run" / "app.yaml").read_text())
    assert copy["modules"][0]["parameters"] == {"exit-after": 3, "exit-code": 7}
    assert copy["zenoh"]["listen"] == bus.endpoint


REPORTER = ("import json, pathlib, sys; a = dict(zip(sys.argv[1::2], sys.argv[2::2])); "
            "d = pathlib.Path(a['--runs']) / 'job'; d.mkdir(parents=True); "
            "(d / 'summary.json').write_text(json.dumps({'evaluations': 100 + int(a['--seed']), 'wall_seconds': 0.25}))")


def test_a_sweep_runs_each_in_its_own_folder_and_tabulates_the_reports(tmp_path: Path, bus) -> None:
    app = tiny_app(tmp_path, bus, f"""  - id: job
    command: [python, -c, {json.dumps(REPORTER)}]
    parameters: {{runs: not-used}}
    ready: {{presence: false}}
""")
    sweep = tmp_path / "sweep"
    done = cgda_run(str(app), "--repeat", "2", "--seeds", "7", "--run-dir", str(sweep), timeout=40)
    assert done.returncode == 0, done.stdout + done.stderr
    table = json.loads((sweep / "sweep.json").read_text())
    assert [(r["run"], r["seed"], r["exit_code"], r["success"], r["evaluations"], r["report_seconds"])
            for r in table["runs"]] == [("1-seed7", 7, 0, True, 107, 0.25), ("2-seed7", 7, 0, True, 107, 0.25)]
    assert table["totals"]["successes"] == 2 and table["totals"]["evaluations"] == {"mean": 107, "min": 107, "max": 107}
    for run in ("1-seed7", "2-seed7"):
        copy = YAML().load((sweep / run / "app.yaml").read_text())
        assert copy["modules"][0]["parameters"] == {"runs": str(sweep.resolve() / run / "reports"), "seed": 7}
        assert (sweep / run / "reports" / "job" / "summary.json").is_file()
    assert "successes 2/2; evaluations mean 107 (107–107)" in (sweep / "sweep.md").read_text()


def test_a_value_an_app_file_cannot_hold_is_named() -> None:
    with pytest.raises(YamlFileError, match=r"'planner.seed=2024-01-01': VALUE is a date"):
        parse_overrides(["planner.seed=2024-01-01"])
