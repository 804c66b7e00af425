"""Features from real rollouts (DART scene, TEO kinematics), requests and run folders."""
from __future__ import annotations

import json

import numpy as np
import pytest

from modules.cgda_planner import demonstrations
from modules.cgda_planner.features import FeatureError, FeatureMap
from modules.cgda_planner.job import ExecuteRequest, RequestError
from modules.cgda_planner.report import RunFolder, RunFolderError
from shared.contracts.rollouts import RolloutRequest
from shared.sim.rollout import Rollout, choose_kinematics
from shared.scene import load_scene
from shared.sim.world import SimWorld
from shared.cgda.data import read_demonstrations
from shared.cgda.dmf import DemonstrationSelector
from shared.cgda.execution import Step
from shared.cgda.generalization import learn
from shared.robot import load_robot

pytestmark = pytest.mark.timeout(60)
ORDER = [0, 1, 2, 3, 7, 6, 5, 4]


@pytest.fixture(scope="module")
def paint_world():
    scene = load_scene("paint_wall")
    world = SimWorld(load_robot("teo"), scene)
    return scene.wall, Rollout(choose_kinematics(world.skel, world.robot)), world.snapshot()


def test_rollout_features_follow_the_squares_painted(paint_world):
    wall, rollout, snap = paint_world
    fm = FeatureMap(("painted", "painted_Y", "painted_Z", "X"), wall)
    rng = np.random.default_rng(4)
    part = snap.robot.part("rightArm")
    pts = rng.uniform(part.lower[[0, 1, 3]], part.upper[[0, 1, 3]], (40, 3, 3))
    reply = rollout.run(RolloutRequest(part="rightArm", joints=[0, 1, 3], points=pts, start=np.zeros(6)), snap)
    F = fm.from_rollout(reply)
    assert F.shape == (40, 3, 4)
    np.testing.assert_allclose(F[..., 0], reply.painted)
    np.testing.assert_allclose(F[..., 3], reply.xyz[..., 0])
    painted_some = 0
    for b in range(40):
        for t in range(3):
            n = int(round(reply.painted[b, t] / 100 * 16))
            np.testing.assert_allclose(F[b, t, 1:3], fm.painted_centroid(reply.order[b][:n]))
            painted_some += n > 0
    assert painted_some > 0                      # the sample is not all misses
    # nothing painted: the wall's centre (y, z in mm)
    np.testing.assert_allclose(fm.painted_centroid([]), fm.wall.centres.mean(axis=0)[1:] * 1000)


def test_learned_paint_action_carries_the_demonstrated_order(tmp_path, paint_world):
    wall = paint_world[0]
    files = demonstrations.paint(tmp_path, wall, ORDER)
    model, selection = learn(read_demonstrations(files), "PAINT", DemonstrationSelector())
    assert [s for s, _ in model.provenance.discarded_demonstrations] == [str(files[-1])]   # the wrong one
    fm = FeatureMap(model.feature_names, wall)
    assert fm.order_of(model.points) == ORDER
    assert fm.order_of(model.points[::-1]) is None      # squares removed: no order


def test_clean_demonstrations_are_a_30_cm_circle(tmp_path):
    files = demonstrations.clean(tmp_path, [600.0, 300.0, 400.0])
    model, _ = learn(read_demonstrations(files), "CLEAN", DemonstrationSelector())
    assert model.feature_names == ("X", "Y", "Z")
    assert len(model.provenance.discarded_demonstrations) == 1
    radius = np.linalg.norm(model.points[:, 1:] - [300.0, 400.0], axis=1)
    assert np.all(np.abs(radius - 150.0) < 25.0) and np.all(np.abs(model.points[:, 0] - 600.0) < 5.0)


def test_features_the_simulator_cannot_measure_are_refused(paint_world):
    with pytest.raises(FeatureError, match=r"\['area'\] cannot be measured"):
        FeatureMap(("X", "area"))
    with pytest.raises(FeatureError, match="need a scene with a paint wall"):
        FeatureMap(("painted",), None)


def test_execute_words_are_validated_with_the_option_named():
    r = ExecuteRequest.from_words("PAINT", ["--strategy", "individual", "--joints", [0, 1, 2], "--seed", 3])
    assert (r.strategy, r.joints, r.seed, r.optimizer) == ("individual", (0, 1, 2), 3, "cmaes")
    with pytest.raises(RequestError, match="--strategy"):
        ExecuteRequest.from_words("PAINT", ["--strategy", "sideways"])
    with pytest.raises(RequestError, match="unknown option '--speed'"):
        ExecuteRequest.from_words("PAINT", ["--speed", 3])
    with pytest.raises(RequestError, match="pairs"):
        ExecuteRequest.from_words("PAINT", ["--seed"])
    with pytest.raises(RequestError, match="distinct"):
        ExecuteRequest.from_words("PAINT", ["--joints", [1, 1]])
    with pytest.raises(RequestError, match="--epsilon"):
        ExecuteRequest.from_words("PAINT", ["--epsilon", float("nan")])
    with pytest.raises(RequestError, match="--warm_start: .*warm_start searches point by point"):
        ExecuteRequest.from_words("PAINT", ["--strategy", "full", "--warm-start", True])
    with pytest.raises(RequestError, match=r"joints \[6\] are out of range for rightArm"):
        ExecuteRequest.from_words("PAINT", ["--joints", [0, 6]]).check_against(load_robot("teo").part("rightArm"))


def test_run_folder_checkpoints_round_trip_and_bad_ones_are_named(tmp_path):
    folder = RunFolder.create(tmp_path, ExecuteRequest(action="PAINT").model_dump())
    assert RunFolder.unfinished(tmp_path)[0].path == folder.path
    step = Step(start=0, joints=np.ones((1, 3)), features=np.zeros((1, 2)), errors=np.zeros(1), fitness=0.5,
                evaluations=10, generations=1, seconds=0.1, history=np.array([[10.0, 0.5]]))
    folder.save_steps([step])
    (loaded,) = folder.load_steps()
    np.testing.assert_array_equal(loaded.joints, step.joints)
    assert ExecuteRequest.parse(folder.request()) == ExecuteRequest(action="PAINT")
    folder.write_summary({"success": True})
    assert RunFolder.unfinished(tmp_path) == []
    (folder.path / "checkpoint.json").write_text(json.dumps({"steps": [{"start": 0}]}))
    with pytest.raises(RunFolderError, match=r"checkpoint.json: steps.0: .*'joints'"):
        folder.load_steps()
    (folder.path / "checkpoint.json").write_text('{"steps": [')
    with pytest.raises(RunFolderError, match=r"checkpoint.json:1:\d+: not valid JSON"):
        folder.load_steps()


def test_the_trackers_lower_case_position_names_are_accepted(paint_world):
    wall, rollout, snap = paint_world
    fm = FeatureMap(("x", "y", "z"))
    assert fm.spatial and fm.names == ("x", "y", "z")
    reply = rollout.run(RolloutRequest(part="rightArm", joints=[0], points=np.zeros((1, 2, 1))), snap)
    np.testing.assert_allclose(fm.from_rollout(reply), reply.xyz)
