"""The PAINT and CLEAN apps end to end, reduced: `cgda run` starts the simulator (with its camera),
the camera tracker, rollout workers, the controller manager and the planner; the planner writes and
learns demonstrations, evolves, sends the winner as one trajectory to the controller manager, which
runs it on the dynamic simulation while the tracker measures the features on the rendered images, and
writes the report; the app's exit code is the planner's."""
from __future__ import annotations

import json
import subprocess
import sys
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ruamel.yaml import YAML

from shared.bus import free_endpoint
from shared.cgda.execution import travel
from tests.support import ROOT

pytestmark = pytest.mark.timeout(120)


def reduced_app(tmp_path: Path, app_name: str, **planner: Any) -> Path:
    yaml = YAML()
    app = yaml.load((ROOT / "apps" / f"{app_name}.yaml").read_text())
    app["zenoh"] = {"listen": free_endpoint(), "namespace": f"t{uuid.uuid4().hex[:8]}"}
    params = next(m for m in app["modules"] if m["id"] == "planner")["parameters"]
    params.update({"runs": str(tmp_path / "runs"), "library": str(tmp_path / "library")})
    extra = planner.pop("set", [])
    params.update(planner)
    params["set"] = list(params["set"]) + extra
    path = tmp_path / f"{app_name}.yaml"
    with path.open("w") as f:
        yaml.dump(app, f)
    return path


def run_app(tmp_path: Path, app: Path, action: str) -> tuple[dict[str, Any], Path]:
    proc = subprocess.run([sys.executable, "-m", "modules.supervisor", str(app), "--run-dir", str(tmp_path / "app")],
                          cwd=ROOT, capture_output=True, text=True, timeout=110)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    (summary_file,) = (tmp_path / "runs").glob(f"{action}-*/summary.json")
    assert f"report in {summary_file.parent}" in out                  # where the report is, said on the console
    for png in ("features.png", "fitness.png", "time_per_point.png", "joints.png"):
        assert (summary_file.parent / png).stat().st_size > 1000
    return json.loads(summary_file.read_text()), summary_file.parent


def camera_and_performed(summary: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The camera's measurements (NaN where it missed) and the dynamic simulation's own features."""
    assert summary["camera"] is not None, "no camera measurement was received"
    camera = np.array(summary["camera"], dtype=float)
    performed = np.array(summary["performed"])
    assert camera.shape == performed.shape == (summary["points"], len(summary["features"]))
    assert summary["camera_missed"] == 0 and not np.isnan(camera).any()
    np.testing.assert_allclose(summary["camera_measurement_error"], np.linalg.norm(camera - performed, axis=1))
    assert summary["camera_max_error"] == pytest.approx(
        np.linalg.norm(camera - np.array(summary["generalized"]), axis=1).max())
    return camera, performed


def test_paint_app_paints_the_demonstrated_squares_in_order_seen_by_the_camera(tmp_path):
    summary, _ = run_app(tmp_path, reduced_app(tmp_path, "paint_iet", order=[0, 1, 2, 3]), "PAINT")
    assert summary["demonstrated_order"] == [0, 1, 2, 3]
    assert summary["order_painted"] == {"simulated": [0, 1, 2, 3], "performed": [0, 1, 2, 3]}
    assert summary["success_by"] == {"simulated": True, "performed": True}
    assert sorted(summary["rollout_workers"]) == ["teoSim/rollout/sim", "teoSim/rollout/worker"]
    # performed through the controller manager: the arm reached the winner's joints
    winner, performed_joints = np.array(summary["winner_joints"]), np.array(summary["performed_joints"])
    np.testing.assert_allclose(performed_joints[:, [0, 1, 3]], winner, atol=0.25)
    assert (tmp_path / "runs" / "demonstrations-paint" / "paint-06.csv").exists()
    camera, performed = camera_and_performed(summary)
    assert summary["features"] == ["painted", "painted_Y", "painted_Z"]
    # the path's travel, the evaluations as counted, and what produced the report
    assert summary["travel"]["simulated"] == pytest.approx(travel(np.zeros(3), winner))
    # the arm follows the winner's path (each point within 0.25 deg, above), so its travel is the same
    assert summary["travel"]["performed"] == pytest.approx(summary["travel"]["simulated"], abs=0.5 * len(winner))
    counts = summary["accounting"]
    assert counts["evaluations_asked"] == counts["evaluations_asked_this_run"] == summary["evaluations"]
    assert counts["rollouts_this_run"] == summary["evaluations"] + 1          # + the whole winner once
    assert 0 < counts["distinct_trajectories_this_run"] <= counts["rollouts_this_run"]
    assert all(counts["seconds"][phase] > 0 for phase in ("process_start_to_job", "evolution", "performing", "plots"))
    provenance = summary["provenance"]
    assert provenance["seed"] == 0 and provenance["app"] == str((tmp_path / "app" / "app.yaml").resolve())
    assert len(provenance["commit"]) == 40 and provenance["packages"]["numpy"] == np.__version__
    # nothing streamed: the controller's watchdog never fired during the performance
    assert "command stream silent" not in (tmp_path / "app" / "logs" / "control.log").read_text()
    # the arm in front of the wall hides part of it: % painted within one square's share (6.25 points),
    # the painted region's centroid within 40 mm at most points (where the arm splits the region,
    # the tracker measures its largest part)
    assert np.abs(camera[:, 0] - performed[:, 0]).max() < 100.0 / 16
    assert np.median(np.linalg.norm(camera[:, 1:] - performed[:, 1:], axis=1)) < 40.0


def test_clean_app_draws_the_circle_and_the_camera_sees_the_marker_within_20_mm(tmp_path):
    app = reduced_app(tmp_path, "clean_ec", set=["points=5"])
    summary, _ = run_app(tmp_path, app, "CLEAN")
    assert summary["points"] == 5 and summary["features"] == ["X", "Y", "Z"]
    assert summary["success_by"] == {"simulated": True, "performed": True}
    camera, performed = camera_and_performed(summary)
    assert np.linalg.norm(camera - performed, axis=1).max() < 20.0
    assert summary["camera_measurement_max_error"] < 20.0
