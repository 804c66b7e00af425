"""Runs an app of apps/ end to end (its own router port, namespace and run folder), with some
module parameters changed and the recordings in the test's folder."""
from __future__ import annotations

import signal
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
from ruamel.yaml import YAML

from shared.bus import free_endpoint

ROOT = Path(__file__).resolve().parents[2]
CGDA = [sys.executable, "-c", "from modules.cli import main; main()"]


def run_app(tmp_path: Path, app: str, overrides: dict[str, dict], timeout: float) -> Path:
    """Runs apps/`app` with `overrides` merged into its modules' parameters (module id → parameters);
    the tracker counts as up when it publishes what the recorder records. Returns the recordings'
    root folder."""
    yaml = YAML()
    spec = yaml.load((ROOT / "apps" / app).read_text())
    mods = {m["id"]: m for m in spec["modules"]}
    demos = tmp_path / "demos"
    overrides = {**overrides, "recorder": {**overrides.get("recorder", {}), "dir": str(demos)}}
    for mod, params in overrides.items():
        mods[mod]["parameters"].update(params)
    mods["tracker"]["ready"]["keys"] = [mods["recorder"]["parameters"]["key"]]
    with (tmp_path / "app.yaml").open("w") as f:
        yaml.dump(spec, f)
    with subprocess.Popen([*CGDA, "run", str(tmp_path / "app.yaml"), "--listen", free_endpoint(),
                           "--namespace", f"rec{uuid.uuid4().hex[:8]}", "--run-dir", str(tmp_path / "run")],
                          cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as run:
        try:
            out, err = run.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            run.send_signal(signal.SIGINT)            # the supervisor stops every module it started
            out, err = run.communicate(timeout=30)
            pytest.fail(f"{app} did not end within {timeout:g} s:\n{out[-3000:]}{err[-2000:]}")
    assert run.returncode == 0, out[-3000:] + err[-2000:]
    return demos
