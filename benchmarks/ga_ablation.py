"""Why the thesis GA failed CLEAN by individual evolution: one difference at a time.

The task is `benchmarks/optimizers.py`'s (TEO's left arm, joints 0 1 3, kinematic rollouts, a
circle of 30 cm, ε = 20 mm, 5000 evaluations per point at most). The first row is the setting
shipped before issue 16 (now the `ga-batched` preset: population 30, pop/3 disjoint tournaments
per batch, mutation 0.7 resetting one gene, joint-limit bounds, Euclidean fitness, stop after 10
generations = 300 evaluations without improvement, or at ε); every other row changes ONE of
these; the last rows are the shipped presets. A run succeeds when every point is within ε.
ERT = all evaluations spent / successful runs.

The default (10 seeds, 10 points) took 10.5 min on 2 shared, busy cores (load 6-8), most of it
in the sequential rows (one candidate per rollout call).

    python benchmarks/ga_ablation.py [--seeds 10] [--points 10] > table.md
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.optimizers import EPSILON, TeoHand, execution, measure   # noqa: E402
from shared.cgda.execution import ExecutionResult, point_seed            # noqa: E402

BUDGET = 5_000


class PointwiseDTW:
    """Individual evolution with the thesis's DTW as fitness: each point a one-point `full`
    evolution (the same genes and rollout as `individual`, which itself always compares points by
    Euclidean distance). DTW of one-point sequences is half the L1 distance summed over X Y Z, so
    fitness < ε allows points up to 2ε away."""

    def __init__(self, hand: TeoHand, preset: str) -> None:
        self.execution = execution(hand, "full", BUDGET, preset, metric="dtw")

    def run(self, generalized: np.ndarray, seed: int) -> ExecutionResult:
        steps = [self.execution.run(generalized[i:i + 1], seed=point_seed(seed, i)).steps[0]
                 for i in range(len(generalized))]
        return ExecutionResult("individual", tuple(steps))


# label, preset, options overriding it (None: the DTW fitness of `PointwiseDTW`)
ROWS: list[tuple[str, str, dict[str, Any] | None]] = [
    ("shipped: batches of 10 disjoint tournaments", "ga-batched", {}),
    ("sequential loop (batch 1, ECF)", "ga-batched", {"batch": 1}),
    ("population 50", "ga-batched", {"pop_size": 50}),
    ("mutation 0.6", "ga-batched", {"mutation_prob": 0.6}),
    ("Gaussian mutation (σ = 5 % of range)", "ga-batched", {"mutation": "gaussian"}),
    ("genes in [−15, 90]° ∩ limits", "ga-batched", {"gene_bounds": (-15.0, 90.0)}),
    ("DTW fitness (1 point: L1 / 2)", "ga-batched", None),
    ("target-fitness stop (no patience)", "ga-batched", {"patience": None}),
    ("control: population 30, patience 17 generations (510 evaluations, pop 50's 500)", "ga-batched",
     {"patience": 17}),
    ("preset ga (thesis)", "ga", {}),
    ("preset ga-lab with joint-limit bounds (its [−15, 90]° cannot reach this circle)", "ga-lab",
     {"gene_bounds": None}),
    ("cmaes (reference)", "cmaes", {}),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--points", type=int, default=10, help="points round the circle")
    args = parser.parse_args()
    hand = TeoHand()
    circle = hand.circle(args.points)
    t0 = time.perf_counter()
    print(f"CLEAN by individual evolution, TEO leftArm joints 0 1 3 (kinematics), {args.points}-point circle "
          f"of 30 cm, ε = {EPSILON:g} mm, ≤ {BUDGET} evaluations per point, {args.seeds} seeds per row\n")
    print("| setting | runs ok | points within ε | worst error mm (median run) | mean evals/run | ERT/run | wall s |")
    print("|---|---|---|---|---|---|---|")
    for label, preset, options in ROWS:
        runner = PointwiseDTW(hand, preset) if options is None else execution(hand, "individual", BUDGET, preset,
                                                                              options)
        row = measure("individual", label, runner, circle, args.seeds)
        ert = f"{row.ert:.0f}" if row.successes else "∞"
        print(f"| {label} | {row.successes}/{row.seeds} | {row.points_reached}/{row.points} | "
              f"{np.median(row.worst_errors):.1f} | {np.mean(row.evaluations):.0f} | {ert} | {row.seconds:.1f} |", flush=True)
    print(f"\n{time.perf_counter() - t0:.0f} s in all")


if __name__ == "__main__":
    main()
