"""App files: bad ones are refused before anything starts, naming the file, the line and the field."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from modules.cli import app as cgda
from modules.supervisor.app import AppError, load_app, schema

ROOT = Path(__file__).resolve().parents[2]

GOOD = """\
name: good
description: two sleepers
prefix: teo
zenoh: {listen: 'tcp/127.0.0.1:7500', namespace: exp1}
modules:
  - id: late
    command: [python, -c, "pass"]
    needs: [early]
    parameters: {period: 0.05, verbose: true, quiet: false, joints: [1, 2]}
    env: {LEVEL: 3}
  - id: early
    command: [sleep, "1"]
    parameters: [--flag, x]
    restart: on-failure
    ready: {presence: false, keys: ['teo/*/state'], timeout: 2}
main: late
"""

# (what is wrong, the app file, what the error must say: file line and field)
BAD = [
    ("unknown key", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    restrat: always\n",
     ":5: modules.a.restrat: unknown field"),
    ("wrong type", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    stop_timeout: soon\n",
     ":5: modules.a.stop_timeout: Input should be a valid number"),
    ("bad restart policy", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    restart: sometimes\n",
     ":5: modules.a.restart: Input should be 'never', 'on-failure', 'on-abnormal' or 'always'"),
    ("bad give-up choice", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    on_give_up: shrug\n",
     ":5: modules.a.on_give_up: Input should be 'stop-app' or 'mark-failed'"),
    ("window not positive", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    restart_window: 0\n",
     ":5: modules.a.restart_window: Input should be greater than 0"),
    ("a budget the backoff never spends", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n"
     "    restart: always\n    max_restarts: 5\n    restart_window: 10\n    backoff: 0.5\n",
     ":7: modules.a.restart_window: 10 s cannot hold 5 restarts whose backoff alone spaces them over 15 s"),
    ("missing module package", "name: x\nmodules:\n  - id: a\n    module: no_such_module\n",
     ":4: modules.a.module: no module package modules/no_such_module"),
    ("unknown need", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    needs: [a2, b]\n"
     "  - id: b\n    command: [sleep, '1']\n", ":5: modules.a.needs[0]: unknown module 'a2'"),
    ("cycle in needs", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    needs: [b]\n"
     "  - id: b\n    command: [sleep, '1']\n    needs: [a]\n", ":5: modules.a.needs: dependency cycle: a needs b needs a"),
    ("invalid key expression", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n"
     "    ready:\n      keys: ['teo/**/*']\n", ":6: modules.a.ready.keys[0]: invalid key expression 'teo/**/*'"),
    ("invalid prefix", "name: x\nprefix: teo/sim\nmodules:\n  - id: a\n    command: [sleep, '1']\n",
     ":2: prefix: invalid prefix 'teo/sim'"),
    ("duplicate id", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n  - id: a\n    command: [sleep, '2']\n",
     ":5: modules.a.id: module id 'a' is used twice"),
    ("module and command", "name: x\nmodules:\n  - id: a\n    module: dart_sim\n    command: [sleep, '1']\n",
     ":3: modules.a: give exactly one of `module`"),
    ("missing field", "name: x\n", ":1: modules: Field required"),
    ("unknown main", "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\nmain: b\n", ":5: main: unknown module 'b'"),
    ("router port 0", "name: x\nzenoh:\n  listen: tcp/127.0.0.1:0\nmodules:\n  - id: a\n    command: [sleep, '1']\n",
     ":3: zenoh.listen: endpoint 'tcp/127.0.0.1:0': modules need a known port"),
    ("reserved parameter", "name: x\nmodules:\n  - id: a\n    module: supervisor\n    parameters: {connect: x}\n",
     ":5: modules.a.parameters.connect: --connect is not a parameter"),
    ("program not found", "name: x\nmodules:\n  - id: a\n    command: [no-such-program-here]\n",
     ":4: modules.a.command: program 'no-such-program-here' not found"),
    ("YAML syntax", "name: x\nmodules: [\n  - id: a\n", ":3: not valid YAML"),
    ("not a mapping", "- a\n- b\n", ":1: an app file is a mapping"),
]


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "app.yaml"
    path.write_text(text)
    return path


def test_a_good_app_loads_with_dependency_order_and_command_lines(tmp_path: Path) -> None:
    app = load_app(write(tmp_path, GOOD))
    assert [[m.id for m in batch] for batch in app.start_batches()] == [["early"], ["late"]]
    late, early = app.modules
    assert late.argv() == [sys.executable, "-c", "pass", "--period", "0.05", "--verbose", "--joints", "1", "2"]
    assert early.argv() == ["sleep", "1", "--flag", "x"]
    assert (app.main, app.prefix, app.zenoh.namespace, early.ready.keys) == ("late", "teo", "exp1", ["teo/*/state"])


@pytest.mark.parametrize(("text", "expected"), [case[1:] for case in BAD], ids=[case[0] for case in BAD])
def test_a_bad_app_names_file_line_and_field(tmp_path: Path, text: str, expected: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(AppError) as caught:
        load_app(path)
    assert f"{path}{expected}" in str(caught.value), str(caught.value)


def test_every_problem_is_reported_at_once(tmp_path: Path) -> None:
    text = "name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n    needs: [zz]\n  - id: b\n    module: nope\n"
    with pytest.raises(AppError) as caught:
        load_app(write(tmp_path, text))
    assert len(caught.value.problems) == 2
    assert ":5: modules.a.needs[0]" in caught.value.problems[0] and ":7: modules.b.module" in caught.value.problems[1]


def test_cgda_run_refuses_a_bad_file_with_exit_code_2_and_publishes_a_schema(tmp_path: Path) -> None:
    runner = CliRunner()
    bad = runner.invoke(cgda, ["run", str(write(tmp_path, BAD[0][1]))])
    assert bad.exit_code == 2 and "modules.a.restrat: unknown field" in bad.output
    printed = json.loads(runner.invoke(cgda, ["run", "--schema"]).output)
    assert printed == schema() and "restart" in printed["$defs"]["ModuleSpec"]["properties"]
    ok = runner.invoke(cgda, ["run", "--check", str(write(tmp_path, GOOD))])
    assert ok.exit_code == 0 and "valid (2 modules)" in ok.output
    override = runner.invoke(cgda, ["run", "--check", "--listen", "tcp/x", str(write(tmp_path, GOOD))])
    assert override.exit_code == 2 and "invalid endpoint 'tcp/x'" in override.output


def test_the_demo_app_is_valid() -> None:
    demo = ROOT / "apps" / "demo_bus.yaml"
    app = load_app(demo)
    assert app.modules and all(m.module is not None for m in app.modules)


def test_each_restart_policy_restarts_the_exits_it_names(tmp_path: Path) -> None:
    """-9: killed by SIGKILL; -15: asked to end by SIGTERM; 3: a job's own result (the planner's
    criterion not met), which on-abnormal leaves as the app's exit code."""
    exits = [0, 3, -9, -15]
    expected = {"never": [False] * 4, "on-failure": [False, True, True, True],
                "on-abnormal": [False, False, True, False], "always": [True] * 4}
    for policy, wanted in expected.items():
        spec = load_app(write(tmp_path, f"name: x\nmodules:\n  - id: a\n    command: [sleep, '1']\n"
                                        f"    restart: {policy}\n")).modules[0]
        assert [spec.wants_restart(code) for code in exits] == wanted, policy
