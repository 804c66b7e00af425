"""The PAINT app end to end, reduced to the bottom row: `cgda run` starts the simulator, a rollout
worker, the controller manager and the planner; the planner writes and learns demonstrations,
evolves by IET, streams the winner to the dynamic simulation and writes the report; the app's exit
code is the planner's."""
from __future__ import annotations

import json
import subprocess
import sys
import uuid
from pathlib import Path

import numpy as np
import pytest
from ruamel.yaml import YAML

from shared.bus import free_endpoint
from tests.support import ROOT

pytestmark = pytest.mark.timeout(120)


def reduced_app(tmp_path: Path, order: list[int]) -> Path:
    yaml = YAML()
    app = yaml.load((ROOT / "apps" / "paint_iet.yaml").read_text())
    app["zenoh"] = {"listen": free_endpoint(), "namespace": f"t{uuid.uuid4().hex[:8]}"}
    planner = next(m for m in app["modules"] if m["id"] == "planner")
    planner["parameters"].update({"order": order, "runs": str(tmp_path / "runs"),
                                  "library": str(tmp_path / "library")})
    path = tmp_path / "paint.yaml"
    with path.open("w") as f:
        yaml.dump(app, f)
    return path


def test_paint_app_paints_the_demonstrated_squares_in_order(tmp_path):
    app = reduced_app(tmp_path, [0, 1, 2, 3])
    proc = subprocess.run([sys.executable, "-m", "modules.supervisor", str(app), "--run-dir", str(tmp_path / "app")],
                          cwd=ROOT, capture_output=True, text=True, timeout=110)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    (summary_file,) = (tmp_path / "runs").glob("PAINT-iet-cmaes-s0-*/summary.json")
    assert f"report in {summary_file.parent}" in out                  # where the report is, said on the console
    summary = json.loads(summary_file.read_text())
    assert summary["demonstrated_order"] == [0, 1, 2, 3]
    assert summary["order_painted"] == {"simulated": [0, 1, 2, 3], "performed": [0, 1, 2, 3]}
    assert summary["success_by"] == {"simulated": True, "performed": True}
    assert sorted(summary["rollout_workers"]) == ["teoSim/rollout/sim", "teoSim/rollout/worker"]
    # performed through the controller manager: the arm reached the winner's joints
    winner, performed = np.array(summary["winner_joints"]), np.array(summary["performed_joints"])
    np.testing.assert_allclose(performed[:, [0, 1, 3]], winner, atol=0.25)
    assert (tmp_path / "runs" / "demonstrations-paint" / "paint-06.csv").exists()
    for png in ("features.png", "fitness.png", "time_per_point.png"):
        assert (summary_file.parent / png).stat().st_size > 1000
