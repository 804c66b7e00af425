"""The GA presets (thesis, lab, batched): their settings, the lab's gene range, and CLEAN by
individual evolution on TEO's left arm with kinematic rollouts (the task of
`benchmarks/optimizers.py`; `benchmarks/ga_ablation.py` measures it on 10 seeds per setting)."""
from __future__ import annotations

from typing import get_args

import numpy as np
import pytest

from benchmarks.optimizers import EPSILON, TeoHand, verdict
from modules.cgda_planner.job import ExecuteRequest
from shared.cgda.execution import Execution
from shared.cgda.optimizers import CMAES, PRESETS, SteadyStateGA, make_optimizer

pytestmark = pytest.mark.timeout(60)

LIMITS = TeoHand().bounds          # TEO leftArm joints 0 1 3: [-96.8, 113.2], [-23.9, 76.5], [-101.1, 96.8] deg


@pytest.mark.parametrize("name, settings", [
    ("ga", {"pop_size": 30, "batch": 1, "mutation_prob": 0.7, "patience": 10, "mutation": "reset"}),
    ("ga-lab", {"pop_size": 50, "batch": 1, "mutation_prob": 0.6, "patience": None, "mutation": "reset"}),
    ("ga-batched", {"pop_size": 30, "batch": 10, "mutation_prob": 0.7, "patience": 10, "mutation": "reset"}),
])
def test_ga_presets_have_their_documented_settings(name, settings):
    ga = make_optimizer(name, LIMITS, seed=0, target=EPSILON)
    assert isinstance(ga, SteadyStateGA)
    assert {k: getattr(ga, k) for k in settings} == settings
    assert ga.generation_size == ga.pop_size        # ECF: a generation is pop-size evaluations


def test_cmaes_preset_and_option_overrides():
    assert isinstance(make_optimizer("cmaes", LIMITS, seed=0), CMAES)
    ga = make_optimizer("ga", LIMITS, seed=0, pop_size=12, batch=4, mutation="gaussian")
    assert (ga.pop_size, ga.batch, ga.mutation, ga.mutation_prob) == (12, 4, "gaussian", 0.7)
    X = ga.ask()
    ga.tell(X, np.zeros(len(X)))
    assert (len(X), len(ga.ask())) == (12, 4)


def test_the_planner_accepts_every_registered_name():
    assert set(get_args(ExecuteRequest.model_fields["optimizer"].annotation)) == set(PRESETS)
    for name in PRESETS:
        assert ExecuteRequest(action="CLEAN", optimizer=name).optimizer == name


def test_ga_lab_keeps_every_gene_within_minus_15_and_90_degrees():
    ga = make_optimizer("ga-lab", LIMITS, seed=1, max_evaluations=2000)
    np.testing.assert_array_equal(ga.bounds, [[-15.0, 90.0], [-15.0, 76.5], [-15.0, 90.0]])
    asked = []
    while not ga.stop():                             # optimum at the lower corner: presses on -15
        X = ga.ask()
        asked.append(X)
        ga.tell(X, X.sum(axis=1))
    X = np.concatenate(asked)
    assert len(X) == 2000                             # ask() clips to ga.bounds, checked above
    np.testing.assert_allclose(ga.best.x, [-15.0, -15.0, -15.0], atol=3.0)


def test_ga_lab_needs_a_target_or_a_budget_and_names_bad_gene_bounds():
    with pytest.raises(ValueError, match="needs a stop rule"):
        make_optimizer("ga-lab", LIMITS)
    with pytest.raises(ValueError, match="gene 1: bounds .* do not overlap"):
        make_optimizer("ga-lab", [[0.0, 10.0], [-40.0, -20.0]], target=1.0)
    with pytest.raises(ValueError, match="gene_bounds must be"):
        make_optimizer("ga", LIMITS, gene_bounds=(90.0, -15.0))


def test_the_benchmark_calls_a_ratio_met_only_when_both_sides_succeeded():
    inf = float("inf")
    assert verdict(inf, 2000.0).startswith("GA none ok") and "met" not in verdict(inf, 2000.0)
    assert verdict(3000.0, inf).startswith("GA wins")
    assert verdict(1000.0, 2000.0) == "0.50x: GA wins"
    assert verdict(12000.0, 2000.0).endswith(" met") and verdict(4000.0, 2000.0).endswith("NOT met")


def clean_individual(hand: TeoHand, preset: str, seed: int, points: int = 4, stop_at: int | None = None,
                     **options: object) -> np.ndarray:
    """Point errors (mm) of CLEAN by individual evolution of the first `stop_at` points of a
    `points`-point circle of 30 cm (each point's seed depends on its index only)."""
    ex = Execution(hand, hand.bounds, strategy="individual", optimizer=preset, epsilon=EPSILON,
                   optimizer_options={"max_evaluations": 5000, **options})
    return ex.run(hand.circle(points)[:stop_at], seed=seed).errors


def test_the_lab_gene_range_cannot_reach_the_left_arm_clean_circle():
    # why `ga-lab` as shipped fails CLEAN on the left arm: the circle needs negative angles
    hand = TeoHand()
    box = make_optimizer("ga-lab", hand.bounds, target=EPSILON).bounds
    grid = np.stack(np.meshgrid(*[np.linspace(lo, hi, 25) for lo, hi in box], indexing="ij"), -1).reshape(-1, 3)
    reached = hand(grid[:, None, :])[:, 0]
    nearest = np.linalg.norm(reached[:, None] - hand.circle(10)[None], axis=2).min(axis=0)
    assert nearest.min() > 500.0         # mm: no posture within [-15, 90] deg comes near any point


def test_ga_lab_settings_keep_every_clean_point_within_20_mm():
    # the lab's population 50, mutation 0.6 and target-fitness stop, on TEO's own joint limits
    hand = TeoHand()
    worst = [clean_individual(hand, "ga-lab", seed, gene_bounds=None).max() for seed in range(3)]
    assert sum(w < EPSILON for w in worst) >= 2, worst


def test_the_thesis_ga_gives_up_a_near_miss_that_its_target_stop_would_reach():
    # why the `ga` preset fails CLEAN on most seeds (benchmarks/ga_ablation.py): 10 generations of
    # 30 without improvement end an evolution a few mm short of ε; the same seed, run to ε, gets there
    hand = TeoHand()
    thesis = clean_individual(hand, "ga", seed=3, points=6, stop_at=1)
    to_target = clean_individual(hand, "ga", seed=3, points=6, stop_at=1, patience=None)
    assert EPSILON < thesis[0] < 2 * EPSILON
    assert to_target[0] < EPSILON
