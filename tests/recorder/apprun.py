"""Runs an app of apps/ end to end as `cgda thesis` does (`modules.thesis.runner`: its own router port
and run folder, module parameters changed), with the recordings in the test's folder."""
from __future__ import annotations

import sys
from pathlib import Path

from ruamel.yaml import YAML

from modules.thesis.runner import run_app as run_sized_app

ROOT = Path(__file__).resolve().parents[2]
CGDA = [sys.executable, "-c", "from modules.cli import main; main()"]


def run_app(tmp_path: Path, app: str, overrides: dict[str, dict], timeout: float) -> Path:
    """Runs apps/`app` with `overrides` merged into its modules' parameters (module id → parameters);
    the tracker counts as up when it publishes what the recorder records. Returns the recordings'
    root folder."""
    yaml = YAML()
    spec = yaml.load((ROOT / "apps" / app).read_text())
    recorder = next(m for m in spec["modules"] if m["id"] == "recorder")["parameters"]
    tracker = next(m for m in spec["modules"] if m["id"] == "tracker")
    tracker["ready"]["keys"] = [overrides.get("recorder", {}).get("key", recorder["key"])]
    with (tmp_path / "base.yaml").open("w") as f:
        yaml.dump(spec, f)
    demos = tmp_path / "demos"
    overrides = {**overrides, "recorder": {**overrides.get("recorder", {}), "dir": str(demos)}}
    run = run_sized_app(tmp_path / "base.yaml", overrides, tmp_path, timeout)
    assert run.returncode == 0, f"{app} exited {run.returncode} after {run.seconds:.0f} s:\n{run.tail(40)}"
    return demos
