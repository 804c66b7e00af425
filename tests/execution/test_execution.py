"""Execution strategies on real kinematic worlds: CLEAN-like circle, PAINT-like wall, resume."""
from __future__ import annotations

import numpy as np
import pytest

from shared.cgda.execution import Execution, Progress, Step, dtw, euclidean, point_seed, travel

pytestmark = pytest.mark.timeout(60)


@pytest.mark.parametrize("optimizer, options", [("cmaes", {}), ("ga", {"pop_size": 30})])
def test_individual_evolution_reaches_every_point_of_a_circle(optimizer, options, arm, circle, counting):
    evaluate = counting(arm)
    ex = Execution(evaluate, arm.limits, strategy="individual", optimizer=optimizer,
                   optimizer_options={"max_evaluations": 3000, **options}, epsilon=10.0)
    result = ex.run(circle, seed=1)
    assert [s.start for s in result.steps] == list(range(len(circle)))
    assert result.joints.shape == (8, 3) and result.features.shape == (8, 2)
    assert np.all(result.errors < 10.0)
    # the features reported are what the joints really produce
    np.testing.assert_allclose(result.features, arm.fk(result.joints))
    np.testing.assert_allclose(result.errors, np.linalg.norm(arm.fk(result.joints) - circle, axis=1))
    assert result.evaluations == evaluate.rollouts
    assert np.all(evaluate.low >= arm.limits[:, 0]) and np.all(evaluate.high <= arm.limits[:, 1])


def test_epsilon_ends_each_point_at_the_first_batch_below_it(arm, circle):
    result = Execution(arm, arm.limits, strategy="individual", optimizer="ga", epsilon=25.0,
                       optimizer_options={"pop_size": 30, "patience": 50}).run(circle, seed=2)
    for step in result.steps:
        best = step.history[:, 1]
        assert best[-1] < 25.0 and np.all(best[:-1] >= 25.0)
        assert step.fitness == best[-1] and step.evaluations == step.history[-1, 0]


def test_without_epsilon_the_optimizer_stop_rules_end_each_point(arm, circle):
    # IET on a spatial task: patience (10 generations of 30) ends every point
    result = Execution(arm, arm.limits, strategy="iet", optimizer="ga",
                       optimizer_options={"pop_size": 30}).run(circle[:3], seed=0)
    for step in result.steps:
        assert step.generations >= 11 and step.evaluations == step.generations * 30


@pytest.mark.parametrize("optimizer, metric", [("cmaes", "euclidean"), ("ga", "euclidean"), ("cmaes", "dtw")])
def test_iet_paints_a_short_wall(optimizer, metric, wall):
    generalized = 100.0 * np.arange(1, 7)[:, None] / 6     # one more square per point
    ex = Execution(wall, wall.arm.limits, strategy="iet", optimizer=optimizer, metric=metric, epsilon=1.0,
                   optimizer_options={"max_evaluations": 4000})
    result = ex.run(generalized, seed=3)
    assert len(result.steps) == 6
    np.testing.assert_allclose(result.features, generalized)
    assert np.all(result.errors < 1e-9)
    # executing the winning trajectory once, as the robot will, paints one new square per point
    painted = wall.painted(result.joints[None])[0]
    np.testing.assert_array_equal(painted.sum(axis=1), [1, 2, 3, 4, 5, 6])


def test_individual_evolution_fails_a_task_that_depends_on_the_past(wall):
    # each point alone paints only what it passes on the way from home, so % cannot accumulate
    generalized = 100.0 * np.arange(1, 7)[:, None] / 6
    result = Execution(wall, wall.arm.limits, strategy="individual", epsilon=1.0,
                       optimizer_options={"max_evaluations": 1000}).run(generalized, seed=3)
    assert result.errors.max() > 1.0


def test_full_trajectory_evolution_of_a_short_path(arm, circle, counting):
    target = circle[:3]
    evaluate = counting(arm)
    ex = Execution(evaluate, arm.limits, strategy="full", optimizer="cmaes", epsilon=5.0,
                   optimizer_options={"max_evaluations": 20_000})
    result = ex.run(target, seed=0)
    assert len(result.steps) == 1 and result.steps[0].start == 0
    assert result.joints.shape == (3, 3)
    assert euclidean(arm(result.joints[None]), target)[0] < 5.0
    assert result.steps[0].fitness < 5.0 and np.all(result.errors < 5.0)
    assert result.evaluations == evaluate.rollouts


@pytest.mark.parametrize("strategy", ["iet", "individual"])
def test_resume_from_a_checkpoint_repeats_the_uninterrupted_run(strategy, arm, circle):
    ex = Execution(arm, arm.limits, strategy=strategy, optimizer="ga", epsilon=5.0,
                   optimizer_options={"pop_size": 30, "max_evaluations": 600})
    whole = ex.run(circle[:5], seed=11)
    # the planner checkpointed after point 2, then died
    checkpoint = []
    for step in ex.steps(circle[:5], seed=11):
        checkpoint.append(step.to_dict())
        if step.stop == 2:
            break
    resumed = ex.run(circle[:5], seed=11, done=[Step.from_dict(d) for d in checkpoint])
    np.testing.assert_array_equal(resumed.joints, whole.joints)
    np.testing.assert_array_equal(resumed.features, whole.features)
    assert [s.evaluations for s in resumed.steps] == [s.evaluations for s in whole.steps]
    assert ex.run(circle[:5], seed=12).joints.tolist() != whole.joints.tolist()


def test_progress_reports_point_generation_and_running_evaluations(arm, circle):
    seen: list[Progress] = []
    ex = Execution(arm, arm.limits, strategy="iet", epsilon=10.0, optimizer_options={"max_evaluations": 2000})
    result = ex.run(circle[:3], seed=0, progress=seen.append)
    assert {p.point for p in seen} == {0, 1, 2} and all(p.points == 3 for p in seen)
    assert [p.point for p in seen] == sorted(p.point for p in seen)
    evaluations = [p.evaluations for p in seen]
    assert evaluations == sorted(evaluations) and evaluations[-1] == result.evaluations
    assert seen[-1].best_fitness == result.steps[-1].fitness


def test_cancel_by_raising_from_progress(arm, circle):
    class Cancelled(Exception):
        pass

    def cancel_at_point_1(p: Progress) -> None:
        if p.point == 1:
            raise Cancelled
    ex = Execution(arm, arm.limits, strategy="individual", epsilon=10.0)
    finished = []
    with pytest.raises(Cancelled):
        for step in ex.steps(circle, seed=0, progress=cancel_at_point_1):
            finished.append(step)
    assert [s.start for s in finished] == [0]


def test_rollouts_with_non_finite_features_count_as_worst(arm, circle):
    def unstable(trajectories):
        F = arm(trajectories)
        F[::3] = np.nan          # a third of the rollouts blew up
        return F
    result = Execution(unstable, arm.limits, strategy="individual", epsilon=10.0,
                       optimizer_options={"max_evaluations": 3000}).run(circle[:3], seed=0)
    assert np.all(np.isfinite(result.features)) and np.all(result.errors < 10.0)


def test_metrics():
    a = np.array([[[0.0], [1.0], [2.0], [2.0]]])
    b = np.array([[0.0], [1.0], [1.0], [2.0]])
    assert euclidean(a, b)[0] == pytest.approx(1.0)
    assert dtw(a, b)[0] == pytest.approx(0.0)       # a time shift costs DTW nothing
    # thesis normalization: L1 path cost / (n + m), summed over features
    assert dtw(np.ones((1, 2, 2)), np.zeros((2, 2)))[0] == pytest.approx(2 * 2.0 / 4.0)
    assert point_seed(1, 0) != point_seed(1, 1) and point_seed(1, 0) == point_seed(1, 0)


def test_bad_input_is_named(arm, circle):
    with pytest.raises(ValueError, match="unknown strategy 'sics'"):
        Execution(arm, arm.limits, strategy="sics")
    with pytest.raises(ValueError, match="unknown metric 'cosine'"):
        Execution(arm, arm.limits, metric="cosine")
    with pytest.raises(ValueError, match="unknown optimizer"):
        Execution(arm, arm.limits, optimizer="pso")
    with pytest.raises(ValueError, match="epsilon"):
        Execution(arm, arm.limits, epsilon=float("nan"))
    ex = Execution(arm, arm.limits, strategy="iet", epsilon=10.0)
    bad = circle.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="point 5, feature 1"):
        ex.run(bad, seed=0)
    with pytest.raises(ValueError, match="shape \\[points, features\\]"):
        ex.run(circle[:, 0], seed=0)
    with pytest.raises(ValueError, match="evaluate\\(\\) returned features of shape"):
        Execution(lambda Q: arm(Q)[:, :, :1], arm.limits).run(circle, seed=0)
    with pytest.raises(ValueError, match="evaluate\\(\\) returned features of shape"):
        Execution(lambda Q: arm(Q)[:, -1], arm.limits).run(circle, seed=0)
    step = next(ex.steps(circle, seed=0))
    outside = Step.from_dict({**step.to_dict(), "joints": [[200.0, 0.0, 0.0]]})
    with pytest.raises(ValueError, match="joint 0 at point 0 is 200.0 deg, outside"):
        ex.run(circle, seed=0, done=[outside])
    with pytest.raises(ValueError, match="done step 0 starts at point 1"):
        ex.run(circle, seed=0, done=[Step.from_dict({**step.to_dict(), "start": 1})])
    with pytest.raises(ValueError, match="no field 'errors'"):
        Step.from_dict({k: v for k, v in step.to_dict().items() if k != "errors"})
    with pytest.raises(ValueError, match="field 'joints' is malformed"):
        Step.from_dict({**step.to_dict(), "joints": [1.0, 2.0]})
    with pytest.raises(ValueError, match="does not fit a 'full' execution"):
        Execution(arm, arm.limits, strategy="full").run(circle, seed=0, done=[step])


def test_a_warm_start_moves_less_on_a_wall(wall):
    """Beyond the thesis: each point searched from the last one (the wall's home first), ties within ε
    broken by the joint move. Over 6 seeds the path is shorter than with every point searched from a
    random start, and every point is still exact. (Whether it also costs fewer evaluations depends on
    the task: on TEO's PAINT wall it does, `benchmarks/warm_start.py`; on this toy arc it does not.)"""
    generalized = 100.0 * np.arange(1, 7)[:, None] / 6
    paths = {False: 0.0, True: 0.0}
    for seed in range(6):
        for warm in (False, True):
            ex = Execution(wall, wall.arm.limits, strategy="iet", epsilon=1.0, start=wall.home, warm_start=warm,
                           optimizer_options={"max_evaluations": 4000})
            result = ex.run(generalized, seed=seed)
            np.testing.assert_allclose(result.features, generalized)
            paths[warm] += travel(wall.home, result.joints)
    assert paths[True] < 0.9 * paths[False]


def test_within_epsilon_the_candidate_nearest_the_previous_point_wins(arm):
    """Every candidate of a batch reaches the point (ε is large): the one nearest `start` is kept,
    not the one of lowest fitness."""
    target = arm.fk(np.array([[30.0, 40.0, 20.0]]))
    start = np.array([0.0, 0.0, 0.0])
    ex = Execution(arm, arm.limits, strategy="individual", epsilon=1e6, start=start, warm_start=True,
                   optimizer_options={"popsize": 12})
    seen: list[np.ndarray] = []

    def evaluate(Q: np.ndarray) -> np.ndarray:
        seen.append(Q[:, 0].copy())
        return arm(Q)

    ex.evaluate = evaluate
    step = ex.run(target, seed=0).steps[0]
    (batch,) = seen
    moves = np.abs(batch - start).max(axis=1)
    np.testing.assert_allclose(step.joints[0], batch[np.argmin(moves)])
    assert np.linalg.norm(arm.fk(batch) - target, axis=1).argmin() != np.argmin(moves)   # fitness would differ


def test_warm_start_is_refused_where_it_means_nothing(arm):
    with pytest.raises(ValueError, match="warm_start applies to 'individual' and 'iet'"):
        Execution(arm, arm.limits, strategy="full", warm_start=True)
    with pytest.raises(ValueError, match="start must be 3 joint values within the bounds"):
        Execution(arm, arm.limits, start=[500.0, 0.0, 0.0])
