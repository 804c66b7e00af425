"""The ask/tell optimizers on problems with known optima, their stop rules and their guards."""
from __future__ import annotations

import numpy as np
import pytest

from shared.cgda.optimizers import CMAES, SteadyStateGA, make_optimizer

pytestmark = pytest.mark.timeout(30)


def minimise(opt, f):
    """Runs an optimizer to its stop on `f(X) -> [batch]`, returning every batch it asked."""
    asked = []
    while not opt.stop():
        X = opt.ask()
        asked.append(X)
        opt.tell(X, f(X))
    return np.concatenate(asked)


SHIFT = np.array([1.5, -2.0, 0.5, 3.0, -1.0])


def shifted_sphere(X: np.ndarray) -> np.ndarray:
    return ((X - SHIFT) ** 2).sum(axis=1)


IK_TARGET = np.array([500.0, 400.0])   # mm, reachable within the arm's limits


@pytest.fixture
def ik(arm):
    """Distance (mm) of the planar arm's hand from IK_TARGET, per candidate."""
    return lambda X: np.linalg.norm(arm.fk(X) - IK_TARGET, axis=1)


@pytest.fixture
def LIMITS(arm):
    return arm.limits


@pytest.mark.parametrize("name, options", [("ga", {"patience": 100}), ("ga-batched", {"patience": 100}),
                                           ("cmaes", {})])
def test_reaches_the_optimum_of_a_shifted_sphere(name, options):
    opt = make_optimizer(name, [[-5.0, 5.0]] * 5, seed=1, target=1e-3, max_evaluations=60_000, **options)
    minimise(opt, shifted_sphere)
    assert opt.best.f < 1e-3
    np.testing.assert_allclose(opt.best.x, SHIFT, atol=0.05)
    assert opt.evaluations < 60_000


@pytest.mark.parametrize("name, options", [("ga", {}), ("ga-batched", {}), ("cmaes", {})])
def test_solves_planar_three_link_ik_to_a_millimetre(name, options, arm, ik, LIMITS):
    opt = make_optimizer(name, LIMITS, seed=3, target=1.0, max_evaluations=20_000, **options)
    minimise(opt, ik)
    assert opt.best.f < 1.0
    assert np.linalg.norm(arm.fk(opt.best.x) - IK_TARGET) < 1.0


@pytest.mark.parametrize("name", ["ga", "ga-batched", "cmaes"])
def test_every_candidate_stays_within_the_bounds(name):
    # The optimum of sum(x) is the lower corner, so the search presses against the bounds.
    bounds = np.array([[-15.0, 90.0], [-15.0, 100.0], [5.0, 10.0]])
    opt = make_optimizer(name, bounds, seed=0, max_evaluations=3000)
    X = minimise(opt, lambda X: X.sum(axis=1))
    assert np.all(X >= bounds[:, 0]) and np.all(X <= bounds[:, 1])
    np.testing.assert_allclose(opt.best.x, bounds[:, 0], atol=2.0)


@pytest.mark.parametrize("name", ["ga", "ga-lab", "ga-batched", "cmaes"])
def test_same_seed_same_run_even_when_interleaved(name, ik, LIMITS):
    a, b, c = (make_optimizer(name, LIMITS, seed=s, max_evaluations=300) for s in (7, 7, 8))
    while not a.stop():
        for opt in (a, b, c):      # interleaving must not couple the random streams
            X = opt.ask()
            opt.tell(X, ik(X))
        np.random.seed(123)        # nor may the global numpy state matter
    assert a.history == b.history
    np.testing.assert_array_equal(a.best.x, b.best.x)
    assert a.history != c.history


def test_ga_steady_state_replaces_only_tournament_losers(ik, LIMITS):
    ga = SteadyStateGA(LIMITS, seed=2, pop_size=12, batch=4)
    X = ga.ask()
    assert X.shape == (12, 3)      # first ask: the initial population
    ga.tell(X, ik(X))
    for _ in range(30):
        before, best_before = ga.population.copy(), ga.fitness.min()
        children = ga.ask()
        assert children.shape == (4, 3)
        ga.tell(children, ik(children))
        changed = np.flatnonzero((ga.population != before).any(axis=1))
        assert len(changed) <= 4
        # the best individual is never the worst of its tournament, so it survives every batch
        assert ga.fitness.min() <= best_before


def test_ga_sequential_loop_asks_one_child_at_a_time(ik, LIMITS):
    # ECF's loop (batch=1, the default): each child is evaluated and placed before the next tournament
    ga = SteadyStateGA(LIMITS, seed=2, pop_size=12)
    X = ga.ask()
    ga.tell(X, ik(X))
    for _ in range(24):
        child = ga.ask()
        assert child.shape == (1, 3)
        ga.tell(child, ik(child))
        assert any(np.array_equal(child[0], x) for x in ga.population)   # it already competes
    assert ga.evaluations == 36 and ga.generations == 3


def test_ga_generation_is_pop_size_evaluations_and_patience_stops_it(LIMITS):
    ga = SteadyStateGA(LIMITS, seed=0, pop_size=30, patience=10)
    minimise(ga, lambda X: np.ones(len(X)))       # flat: only the first generation improves (on inf)
    assert ga.generations == 11
    assert ga.evaluations == 11 * 30
    assert ga.stalled == 10


def test_target_stops_at_the_first_batch_below_it(ik, LIMITS):
    opt = make_optimizer("cmaes", LIMITS, seed=4, target=20.0)
    minimise(opt, ik)
    best = [f for _, f in opt.history]
    assert best[-1] < 20.0 and all(f >= 20.0 for f in best[:-1])


@pytest.mark.parametrize("name, options", [("ga", {"patience": 100}), ("ga-batched", {"patience": 100}),
                                           ("cmaes", {})])
def test_failed_evaluations_count_as_worst_and_do_not_stop_the_search(name, options, ik, LIMITS):
    evaluated = [0]

    def flaky(X):
        f = ik(X)
        index = evaluated[0] + np.arange(len(f))
        evaluated[0] += len(f)
        f[index % 2 == 0] = np.nan       # every other evaluation is e.g. a rollout that blew up
        return f
    opt = make_optimizer(name, LIMITS, seed=5, target=5.0, max_evaluations=5000, **options)
    minimise(opt, flaky)
    assert np.isfinite(opt.best.f) and opt.best.f < 5.0


def test_ask_tell_misuse_and_bad_configuration_are_named(LIMITS):
    opt = CMAES(LIMITS, seed=0)
    with pytest.raises(RuntimeError, match="without a pending ask"):
        opt.tell(np.zeros((7, 3)), np.zeros(7))
    with pytest.raises(RuntimeError, match="no candidate"):
        opt.best
    X = opt.ask()
    with pytest.raises(RuntimeError, match="ask\\(\\) called twice"):
        opt.ask()
    with pytest.raises(ValueError, match="one value per candidate"):
        opt.tell(X, np.zeros(len(X) + 1))
    with pytest.raises(ValueError, match="returned by the last ask"):
        opt.tell(X + 1.0, np.zeros(len(X)))
    with pytest.raises(ValueError, match="gene 1 .* lower < upper"):
        make_optimizer("ga", [[0, 1], [5, 5]])
    with pytest.raises(ValueError, match="gene 0 .* finite"):
        make_optimizer("cmaes", [[np.nan, 1]])
    with pytest.raises(ValueError, match="shape \\[dim, 2\\]"):
        make_optimizer("ga", [1, 2, 3])
    with pytest.raises(ValueError, match="unknown optimizer 'pso'"):
        make_optimizer("pso", LIMITS)
    with pytest.raises(ValueError, match="bad options for optimizer 'ga'"):
        make_optimizer("ga", LIMITS, popsize=10)
    with pytest.raises(ValueError, match="batch must be in"):
        SteadyStateGA(LIMITS, pop_size=10, batch=4)
    with pytest.raises(ValueError, match="x0 must be"):
        CMAES(LIMITS, x0=[500.0, 0.0, 0.0])
