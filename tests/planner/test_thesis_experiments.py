"""Chapter 7's experiments on the planner side: PAINT's goal follows its features (the thesis's % alone
counts squares, ours orders them), Fig. 7.14's linear fit, and several jobs in one planner run."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from modules.cgda_planner import demonstrations
from modules.cgda_planner.features import FeatureError, FeatureMap, WallGoal
from modules.cgda_planner.job import ExecuteRequest, summarize
from modules.cgda_planner.module import Planner
from modules.cgda_planner.report import LAB_PAINT_IET_CUMULATIVE_EVALUATIONS, linear_fit, point_growth
from modules.supervisor.app import load_app, parameter_args
from shared.cgda.data import read_demonstrations
from shared.cgda.dmf import DemonstrationSelector
from shared.cgda.execution import ExecutionResult, Step
from shared.cgda.generalization import learn
from shared.scene import load_scene
from tests.planner.conftest import SCENE
from tests.support import ROOT, Bus

pytestmark = pytest.mark.timeout(60)
ORDER = [0, 1, 2, 3, 7, 6]


def learned(tmp_path: Path, features: list[str] | None):
    wall = load_scene(SCENE).wall
    files = demonstrations.paint(tmp_path, wall, ORDER, features=features)
    model, _ = learn(read_demonstrations(files), "PAINT", DemonstrationSelector())
    return model, FeatureMap(model.feature_names, wall)


def test_with_percent_only_the_goal_is_the_number_of_squares(tmp_path):
    model, fm = learned(tmp_path, ["painted"])
    assert model.feature_names == ("painted",)
    goal = fm.goal(model.points)
    assert goal == WallGoal(count=len(ORDER), ordered=False)
    assert goal.met([15, 14, 13, 12, 11, 10])                   # any six squares: % cannot see which
    assert not goal.met(ORDER[:-1]) and not goal.met(ORDER + [5])
    assert goal.criterion.startswith("6 squares painted, as many as demonstrated")


def test_with_percent_and_centroid_the_goal_is_the_demonstrated_order(tmp_path):
    model, fm = learned(tmp_path, None)
    goal = fm.goal(model.points)
    assert goal == WallGoal(count=len(ORDER), ordered=True, order=ORDER)
    assert goal.met(ORDER) and not goal.met([15, 14, 13, 12, 11, 10])
    undefined = fm.goal(model.points[::2])                        # two squares added between points
    assert undefined.order is None and not undefined.met(ORDER) and "does not define" in undefined.criterion
    assert FeatureMap(("X", "Y", "Z"), load_scene(SCENE).wall).goal(np.zeros((3, 3))) is None


def test_scripted_demonstrations_refuse_features_they_do_not_record(tmp_path):
    with pytest.raises(ValueError, match=r"scripted paint demonstrations: features \['area'\]"):
        demonstrations.paint(tmp_path, load_scene(SCENE).wall, ORDER, features=["area"])
    with pytest.raises(FeatureError, match="centroid needs `painted`"):
        FeatureMap(("painted_Y", "painted_Z"), load_scene(SCENE).wall)


def test_linear_fit_on_known_data():
    fit = linear_fit([1, 2, 3, 4], [3.0, 5.0, 7.0, 9.0])
    assert fit == pytest.approx({"slope": 2.0, "intercept": 1.0, "r": 1.0})
    fit = linear_fit([1, 2, 3, 4, 5], [2.0, 1.0, 4.0, 3.0, 5.0])
    assert fit == pytest.approx({"slope": 0.8, "intercept": 0.6, "r": 0.8})      # r = 8 / sqrt(10 · 10)
    assert linear_fit([1, 2, 3], [4.0, 4.0, 4.0])["r"] is None
    with pytest.raises(ValueError, match="at least 2 distinct x"):
        linear_fit([1, 1], [1.0, 2.0])


def step(point: int, seconds: float, evaluations: int, points: int = 1) -> Step:
    return Step(point, np.zeros((points, 3)), np.zeros((points, 1)), np.zeros(points), 0.0, evaluations, 1, seconds,
                np.zeros((0, 2)))


def test_time_per_point_fits_verdicts_and_the_lab_curve():
    steps = [step(k, 0.1 * (k + 1), 10 * (k + 1)) for k in range(5)]
    growth = point_growth(steps, LAB_PAINT_IET_CUMULATIVE_EVALUATIONS)
    assert growth["points"] == [1, 2, 3, 4, 5] and growth["cumulative_evaluations"] == [10, 30, 60, 100, 150]
    assert growth["seconds_fit"] == pytest.approx({"slope": 0.1, "intercept": 0.0, "r": 1.0}, abs=1e-12)
    assert growth["verdict"] == "grows about linearly: r = 1.00, slope 0.1 s per point"
    assert growth["lab_cumulative_evaluations"][-1] == 539.2
    assert growth["lab_evaluations"][:2] == pytest.approx([10, 12.4])           # per point, from the cumulative
    flat = point_growth([step(k, [0.5, 0.1, 0.4, 0.2][k], 10) for k in range(4)])
    assert flat["verdict"].startswith("does not grow linearly: r = -0.")
    assert flat["evaluations_verdict"] == "does not grow linearly: r undefined (the same value at every point)"
    assert "lab_evaluations" not in flat
    assert point_growth([step(0, 1.0, 30, points=10)]) is None    # full evolution: no time per point


@pytest.mark.timeout(90)
def test_several_jobs_run_in_sequence_each_with_its_report(bus: Bus, tmp_path: Path):
    bus.spawn("-m", "modules.rollout_worker", "--name", "sim", "--scene", SCENE, name="sim", ready_timeout=30)
    runs = tmp_path / "runs"
    planner = bus.spawn("-m", "modules.cgda_planner", "--name", "planner", "--scene", SCENE,
                        "--library", str(tmp_path / "library"), "--runs", str(runs), "--demos", "paint",
                        "--order", "0", "1", "2", "--execute", "PAINT", "--set", "epsilon=8", "--no-perform",
                        "--jobs", "action=PAINT_THESIS features=painted epsilon=3", "seed=1",
                        "--exit", name="planner", ready_timeout=30)
    assert planner.wait(timeout=60) == 0, bus.output(planner)
    out = bus.output(planner, wait=5)
    summaries = {p.parent.name.rsplit("-", 2)[0]: json.loads(p.read_text()) for p in runs.glob("*/summary.json")}
    assert sorted(summaries) == ["PAINT-iet-cmaes-s1", "PAINT_THESIS-iet-cmaes-s0"]
    thesis, ours = summaries["PAINT_THESIS-iet-cmaes-s0"], summaries["PAINT-iet-cmaes-s1"]
    assert thesis["features"] == ["painted"] and thesis["epsilon"] == 3 and thesis["request"]["perform"] is False
    assert thesis["criterion"].startswith("3 squares painted") and thesis["squares_painted"] == {"simulated": 3}
    assert ours["features"] == ["painted", "painted_Y", "painted_Z"] and ours["demonstrated_order"] == [0, 1, 2]
    assert thesis["success"] and ours["success"]
    for summary in (thesis, ours):
        growth = summary["time_per_point"]
        assert growth["lab_cumulative_evaluations"] == list(LAB_PAINT_IET_CUMULATIVE_EVALUATIONS)
        assert sum(growth["evaluations"]) == summary["evaluations"] and growth["points"] == [1, 2, 3]
    assert "(1 of 2) done: success" in out and "(2 of 2) done: success" in out
    assert "2 of 2 jobs met their criterion; exit code 0" in out
    assert (runs / "demonstrations-paint-painted" / "paint-01.csv").read_text().startswith("t [s],painted [%]\n")


def test_a_clean_summary_says_which_feature_holds_the_error_and_a_failed_performance_fails(tmp_path):
    model, _ = learn(read_demonstrations(demonstrations.clean(tmp_path, [600.0, 300.0, 400.0])), "CLEAN",
                     DemonstrationSelector())
    target = model.points
    reached = target + [0.0, 0.0, 30.0]                                 # every point 30 mm off in Z
    steps = tuple(Step(k, np.zeros((1, 3)), reached[k:k + 1], np.array([30.0]), 30.0, 50, 2, 0.1 * (k + 1),
                       np.zeros((0, 2))) for k in range(len(target)))
    request = ExecuteRequest(action="CLEAN", strategy="individual", metric="dtw", epsilon=20.0, arm="leftArm")
    summary = summarize(request, model, target, FeatureMap(model.feature_names), ExecutionResult("individual", steps),
                        reached, [], None, 0, 1.0, 1.0, ["teoSim/rollout/sim"], "PerformanceError: arm stuck")
    json.dumps(summary, allow_nan=False)
    assert (summary["strategy"], summary["metric"], summary["tolerance"]) == ("individual", "dtw", 20.0)
    assert summary["criterion"] == "every point within 20 mm"
    assert summary["simulated_max_error_by_feature"] == pytest.approx({"X": 0.0, "Y": 0.0, "Z": 30.0})
    assert summary["success_by"] == {"simulated": False, "performed": False} and not summary["success"]
    assert summary["performance_error"] == "PerformanceError: arm stuck"
    assert [p["error"] for p in summary["per_point"]] == [30.0] * len(target)
    assert summary["time_per_point"]["verdict"].startswith("grows about linearly: r = 1.00")
    assert "lab_cumulative_evaluations" not in summary["time_per_point"]          # the lab's curve is PAINT's


def app_jobs(name: str, **overrides: Any) -> list[tuple[ExecuteRequest, list[str] | None]]:
    """The jobs the planner of `apps/<name>.yaml` would run, with `overrides` of its parameters."""
    planner = next(m for m in load_app(ROOT / "apps" / f"{name}.yaml").modules if m.id == "planner")
    return Planner.jobs(Planner.parser().parse_args(parameter_args({**planner.parameters, **overrides})))


def test_the_thesis_apps_run_the_chapters_jobs_and_their_size_is_overridable():
    clean = app_jobs("thesis_clean")
    assert [(r.strategy, r.optimizer, r.metric, r.epsilon, r.points) for r, _ in clean] == [
        ("full", "ga", "dtw", 20.0, 10), ("individual", "ga", "dtw", 20.0, 10),
        ("individual", "ga-lab", "dtw", 20.0, 10), ("full", "cmaes", "dtw", 20.0, 10),
        ("individual", "cmaes", "dtw", 20.0, 10)]
    assert clean[2][0].options["gene_bounds"] is None               # the lab's GA on the joint limits
    reduced = app_jobs("thesis_clean", points=4, **{"max-evaluations": 300, "no-perform": True})
    assert {(r.points, r.options["max_evaluations"], r.perform) for r, _ in reduced} == {(4, 300, False)}
    assert {r.seed for r, _ in app_jobs("thesis_clean", seed=3)} == {3}
    paint = app_jobs("thesis_paint")
    assert [(r.action, r.strategy, r.optimizer, features) for r, features in paint] == [
        ("PAINT_THESIS", "iet", "ga", ["painted"]), ("PAINT", "iet", "ga", None)]   # PAINT: as --demos learns it
    with pytest.raises(ValueError, match=r"PAINT is learned with features \['painted', 'painted_Y', 'painted_Z'\]; "
                                         r"give this job its own action=NAME"):
        app_jobs("thesis_paint", jobs=["features=painted"])
