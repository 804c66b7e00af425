"""The `cgda select | learn | recognize` commands, run as a user runs them."""
import json
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from modules.cli import app
from shared.cgda.synthetic import actions, block_moving

from .conftest import write_lab, write_yarp


def _cgda(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", "from modules.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def block_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blocks")
    return [str(write_lab(folder / f"demo-{k + 1:02d}.txt", d))
            for k, d in enumerate(block_moving(seed=0))]


@pytest.fixture(scope="module")
def action_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("actions")
    return {name: [str(write_yarp(folder / f"{name.lower()}-{k + 1}.log", d))
                   for k, d in enumerate(s)] for name, s in actions(seed=0).items()}


def test_select_json_on_stdout(block_files):
    out = _cgda("select", *block_files, "--format", "lab", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert [d["kept"] for d in data["demonstrations"]] == [True] * 8 + [False] * 2
    discarded = {f["name"] for f in data["features"] if not f["kept"]}
    assert discarded == {"col3", "col4", "col6", "col7"}  # x2, y2, x1-x2, y1-y2
    assert all(f["z"] > 0.5 for f in data["features"] if not f["kept"])


def test_select_table_and_plots(block_files, tmp_path):
    result = CliRunner().invoke(app, ["select", *block_files, "--plot", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "Demonstrations (discard z > 0.5)" in result.output
    assert (tmp_path / "demonstration-zscores.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "feature-zscores.png").stat().st_size > 1000


def test_learn_then_recognize(action_files, tmp_path):
    lib, plots = tmp_path / "lib", tmp_path / "plots"
    runner = CliRunner()
    for name, files in action_files.items():
        result = runner.invoke(app, ["learn", *files[:6], "--name", name, "--library", str(lib),
                                     "--no-select", "--columns", "0,1,2,3,4,5,6,7",
                                     "--format", "yarp", "--json",
                                     *(["--plot", str(plots)] if name == "MOVE" else [])])
        assert result.exit_code == 0, result.output
        model = json.loads(result.stdout)
        assert model["name"] == name and len(model["points"]) == len(model["times"]) > 5
        assert model["provenance"]["demonstrations"] == files[:6]
    assert sorted(p.name for p in lib.iterdir()) == [f"{n}.json" for n in sorted(action_files)]
    assert (plots / "MOVE-col0.png").exists() and not (plots / "ROTATE-col0.png").exists()
    # headerless files: --columns by index names them col0..; learn used the same indices
    out = _cgda("recognize", action_files["CLEAN"][6], "--library", str(lib), "--json")
    assert out.returncode == 0, out.stderr
    ranking = json.loads(out.stdout)["ranking"]
    assert ranking[0]["action"] == "CLEAN" and len(ranking) == 4
    assert ranking[1]["cost"] >= 10 * ranking[0]["cost"]
    queries = [files[6] for files in action_files.values()]
    result = runner.invoke(app, ["recognize", *queries, "--library", str(lib), "--metric",
                                 "euclidean", "--json", "--plot", str(plots)])
    data = json.loads(result.stdout)
    assert [q["ranking"][0]["action"] for q in data["queries"]] == list(action_files)
    assert (plots / "recognition-costs.png").exists()


def test_learn_with_selection_records_discarded_demonstrations(block_files, tmp_path):
    result = CliRunner().invoke(app, ["learn", *block_files, "--name", "push", "--library",
                                      str(tmp_path), "--interval-rule", "lab", "--period", "2",
                                      "--kernel", "multiquadric", "--json"])
    assert result.exit_code == 0, result.output
    prov = json.loads(result.stdout)["provenance"]
    assert [d["name"] for d in prov["discarded_demonstrations"]] == block_files[8:]
    assert prov["parameters"]["generalization"]["interval_rule"] == "lab"


def test_bad_input_is_an_error_naming_the_file(block_files, tmp_path):
    ragged = tmp_path / "ragged.txt"
    ragged.write_text("0 1 2\n0.04 1\n")
    out = _cgda("select", block_files[0], str(ragged))
    assert out.returncode == 2
    assert f"error: {ragged}:2: 2 columns, but line 1 has 3" in out.stderr
    assert out.stdout == ""
    single = CliRunner().invoke(app, ["learn", block_files[0], "--name", "x", "--library",
                                      str(tmp_path)])
    assert single.exit_code == 2 and "demo-01.txt" in single.stderr
    missing = CliRunner().invoke(app, ["recognize", block_files[0], "--library",
                                       str(tmp_path / "none")])
    assert missing.exit_code == 2 and "no such action library" in missing.stderr


def test_warnings_go_to_stderr_and_json_stays_exact(block_files, tmp_path):
    copy = tmp_path / "copy.txt"
    copy.write_text(open(block_files[0]).read())
    out = CliRunner().invoke(app, ["select", *block_files, str(copy), "--json"])
    assert out.exit_code == 0, out.output
    assert "warning:" in out.stderr and "identical" in out.stderr
    assert np.isfinite([d["z"] for d in json.loads(out.stdout)["demonstrations"]]).all()


def test_few_features_skip_feature_selection_unless_strict(block_files, tmp_path):
    args = ["select", *block_files[:5], "--columns", "0,1,2", "--json"]
    out = CliRunner().invoke(app, args)
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert "features" not in data and "col0, col1, col2" in data["skipped"][0]
    assert "warning: feature selection: with 3 features" in out.stderr
    strict = CliRunner().invoke(app, [*args, "--strict"])
    assert strict.exit_code == 0, strict.output
    strict_data = json.loads(strict.stdout)
    assert strict_data["skipped"] == [] and sum(not f["kept"] for f in strict_data["features"]) >= 1
    two = CliRunner().invoke(app, ["learn", *block_files[:2], "--name", "two", "--library", str(tmp_path),
                                     "--strict"])
    assert two.exit_code == 2 and "demonstration selection needs at least 3 demonstrations" in two.stderr
