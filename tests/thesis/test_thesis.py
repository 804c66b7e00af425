"""`cgda thesis --quick`: every chapter-7 experiment's app run through the real system (DART, camera,
tracker, recorder, demonstrator, planner on their own processes), judged into one report."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from modules.thesis.runner import ExperimentError, sized_app

ROOT = Path(__file__).resolve().parents[2]
CGDA = [sys.executable, "-c", "from modules.cli import main; main()"]


def test_an_app_is_sized_by_overrides_and_an_unknown_module_is_named(tmp_path: Path) -> None:
    from ruamel.yaml import YAML
    out = sized_app(Path("apps/thesis_blocks.yaml"), {"demonstrator": {"duration": 1.0, "bad": None}},
                    tmp_path / "app.yaml")
    demo = next(m for m in YAML().load(out.read_text())["modules"] if m["id"] == "demonstrator")
    assert demo["parameters"]["duration"] == 1.0 and "bad" not in demo["parameters"]
    with pytest.raises(ExperimentError, match="no module 'nobody'.*demonstrator"):
        sized_app(Path("apps/thesis_blocks.yaml"), {"nobody": {"x": 1}}, tmp_path / "other.yaml")


def test_an_unknown_experiment_is_refused_before_anything_runs(tmp_path: Path) -> None:
    done = subprocess.run([*CGDA, "thesis", "--only", "7.9", "--out", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "7.9" in done.stderr and "7.3.2" in done.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.timeout(480)
def test_quick_thesis_runs_every_experiment_and_reports_it_beside_the_thesis(tmp_path: Path) -> None:
    done = subprocess.run([*CGDA, "thesis", "--quick", "--out", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=450)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    rows = json.loads((tmp_path / "results.json").read_text())["rows"]
    by = {r["experiment"]: r for r in rows}
    sections = {r["experiment"].split()[0] for r in rows}
    assert sections == {"7.1", "7.2", "7.3.1", "7.3.2", "7.4", "7.5"}
    assert not [r for r in rows if r["verdict"] == "failed to run"]
    # 7.1 through the camera, even with 1 s demonstrations: the thesis's demonstrations and features
    assert by["7.1 DMF demonstration selector, summing columns (Fig. 7.4)"]["verdict"] == "reproduced"
    assert by["7.1 DMF feature selector, no normalization (Fig. 7.6)"]["verdict"] == "reproduced"
    # 7.2: each of the four queries matched its own action, with both metrics
    recognition = [r for r in rows if r["experiment"].startswith("7.2")]
    assert len(recognition) == 4 and all(r["ours"].startswith("4/4 matched") for r in recognition)
    # 7.3: one row per planner job, the PAINT one on % painted judged by the squares painted
    assert len([r for r in rows if r["experiment"].startswith("7.3.1 CLEAN")]) == 2
    paint = by["7.3.2 PAINT by IET, % painted, ga"]
    assert "/3 squares painted" in paint["ours"]
    assert any(r["experiment"] == "7.3.2 time per IET point (Fig. 7.14)" for r in rows)
    assert [r["verdict"] for r in rows if r["experiment"].split()[0] in ("7.4", "7.5")] == ["not in the project yet"] * 2
    readme = (tmp_path / "README.md").read_text()
    assert "| experiment | thesis result | ours | verdict |" in readme
    for row in rows:
        for figure in row["figures"]:
            assert (tmp_path / figure).is_file(), figure
