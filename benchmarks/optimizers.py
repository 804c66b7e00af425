"""Evaluations to success: the thesis's steady-state GA against CMA-ES on CLEAN-like tasks.

Task (thesis 7.3.1): TEO's left arm moves the hand once round a circle of 30 cm diameter in
the frontal plane, features X Y Z in mm, 3 joints evolved (FrontalLeftShoulder,
SagittalLeftShoulder, FrontalLeftElbow; the others held at 0), joint limits from
robots/teo, ε = 20 mm. The rollout is TEO's forward kinematics (shared.robot.fk_batch), so
the count of evaluations — what a simulator rollout costs — is what is compared.

- individual evolution over the whole circle: success = every point within ε;
- full trajectory evolution (DoF·N genes) of the first few points: success = fitness
  ‖executed − generalized‖ < ε, hence every point within ε too.

Optimizers, by their registered preset names (`shared.cgda.optimizers`): `ga` (the thesis:
population 30, tournament 3, p_mut 0.7, 10-generation stop, ECF's sequential loop), `ga-lab`
(the lab's ECF files: population 50, p_mut 0.6, genes in [−15, 90]°, stop at ε), `ga-batched`
(the thesis GA with pop/3 disjoint tournaments per batch) and `cmaes` (pycma, IPOP restarts).
The table gives successes, evaluations per run, the expected evaluations to success
ERT = all evaluations spent / successes (COCO's measure, fair when some runs fail), wall time,
and the ratio ERT(GA) / ERT(CMA-ES). Target: ≥ 5, "met" only when both sides succeeded at least
once; a GA row below 1 is printed as "GA wins". The default 10 seeds took 5.5 min on 2 shared,
busy cores (load 6). `ga-lab` runs on TEO's joint limits and not on full evolution (see PRESETS).

    python benchmarks/optimizers.py [--seeds 10] [--points 10] [--full-points 3]
"""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from shared.cgda.execution import Execution, ExecutionResult
from shared.robot import fk_batch, load_robot

EPSILON = 20.0                      # mm
JOINTS = [0, 1, 3]                  # FrontalLeftShoulder, SagittalLeftShoulder, FrontalLeftElbow
CENTRE_POSE = np.array([-50.0, 20.0, 0.0, -60.0, 0.0, 0.0])   # hand in front of the chest

class TeoHand:
    """Rollout by kinematics: joint trajectories [B, P, 3] (deg) → hand X Y Z [B, P, 3] (mm)."""

    def __init__(self) -> None:
        self.arm = load_robot("teo").part("leftArm")
        self.bounds = np.column_stack([self.arm.lower[JOINTS], self.arm.upper[JOINTS]])

    def __call__(self, trajectories: np.ndarray) -> np.ndarray:
        B, P, _ = trajectories.shape
        q = np.zeros((B * P, self.arm.dof))
        q[:, JOINTS] = trajectories.reshape(B * P, len(JOINTS))
        return 1000.0 * fk_batch(self.arm, q)[:, :3, 3].reshape(B, P, 3)

    def circle(self, points: int) -> np.ndarray:
        """`points` around a 150 mm-radius circle in the frontal (y-z) plane, starting at the top."""
        centre = self(CENTRE_POSE[JOINTS][None, None])[0, 0]
        t = np.linspace(0.0, 2 * np.pi, points, endpoint=False)
        return centre + 150.0 * np.stack([np.zeros_like(t), np.sin(t), np.cos(t)], axis=1)


@dataclass
class Row:
    task: str
    optimizer: str
    successes: int
    points_reached: int
    points: int
    evaluations: list[int]
    worst_errors: list[float]         # mm, the largest point error of each run
    seconds: float

    @property
    def seeds(self) -> int:
        return len(self.evaluations)

    @property
    def ert(self) -> float:
        """Expected evaluations to a successful run."""
        return sum(self.evaluations) / self.successes if self.successes else float("inf")

    @property
    def ert_point(self) -> float:
        """Expected evaluations per point brought within ε."""
        return sum(self.evaluations) / self.points_reached if self.points_reached else float("inf")


class Runner(Protocol):
    def run(self, generalized: np.ndarray, seed: int) -> ExecutionResult: ...


def execution(hand: TeoHand, strategy: str, budget: int, optimizer: str, options: dict[str, Any] | None = None,
              metric: str = "euclidean") -> Execution:
    """The benchmark's execution: ε = 20 mm, at most `budget` evaluations per evolution."""
    return Execution(hand, hand.bounds, strategy=strategy, optimizer=optimizer, epsilon=EPSILON, metric=metric,
                     optimizer_options={"max_evaluations": budget, **(options or {})})


def measure(task: str, label: str, runner: Runner, target: np.ndarray, seeds: int) -> Row:
    """`seeds` runs of one setting; success = every point within ε (and every step's fitness)."""
    successes, reached, evaluations, worst, t0 = 0, 0, [], [], time.perf_counter()
    for seed in range(seeds):
        result = runner.run(target, seed=seed)
        successes += bool(result.errors.max() < EPSILON and all(s.fitness < EPSILON for s in result.steps))
        reached += int((result.errors < EPSILON).sum())
        evaluations.append(result.evaluations)
        worst.append(float(result.errors.max()))
    return Row(task, label, successes, reached, seeds * len(target), evaluations, worst, time.perf_counter() - t0)


def verdict(ga_ert: float, cma_ert: float, target: float = 5.0) -> str:
    """ERT(GA) / ERT(CMA-ES) in words: a ratio is "met" only when both sides had successes."""
    if np.isinf(ga_ert) and np.isinf(cma_ert):
        return "n/a (neither succeeded)"
    if np.isinf(ga_ert):
        return "GA none ok (CMA-ES better; no ratio)"
    if np.isinf(cma_ert):
        return "GA wins (CMA-ES none ok)"
    ratio = ga_ert / cma_ert
    if ratio < 1:
        return f"{ratio:.2f}x: GA wins"
    return f"{ratio:.1f}x: target >= {target:g}x {'met' if ratio >= target else 'NOT met'}"


# preset: options. The lab's genes in [−15, 90]° cannot reach this circle of the left arm (every
# posture in that box is > 500 mm from it, tests/execution/test_ga_presets.py), so `ga-lab` runs
# here on TEO's joint limits; it is not run on full evolution, for which the lab's files (IET) have
# no setting and whose ε it rarely reaches, so that without patience it spends the whole budget.
PRESETS: dict[str, dict[str, Any]] = {"ga": {}, "ga-lab": {"gene_bounds": None}, "ga-batched": {}, "cmaes": {}}
FULL_PRESETS = ("ga", "ga-batched", "cmaes")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--points", type=int, default=10, help="points round the circle (individual)")
    parser.add_argument("--full-points", type=int, default=3, help="points for full trajectory evolution")
    args = parser.parse_args()
    hand = TeoHand()
    circle = hand.circle(args.points)
    tasks = [(f"individual, {args.points}-point circle", circle, "individual", 5_000, tuple(PRESETS)),
             (f"full, first {args.full_points} points ({3 * args.full_points} genes)",
              circle[: args.full_points], "full", 40_000, FULL_PRESETS)]
    print(f"CLEAN-like, TEO leftArm joints {JOINTS}, ε = {EPSILON} mm, {args.seeds} seeds; "
          f"budget per evolution: individual 5000, full 40000; ga-lab on TEO's joint limits\n")
    header = (f"{'task':<32} {'optimizer':<11} {'runs ok':>7} {'points ok':>9} {'evals/run median [min-max]':>27} "
              f"{'ERT/run':>8} {'ERT/point':>9} {'wall s':>6}  ERT(GA)/ERT(CMA-ES) per run")
    print(header)
    print("-" * len(header))
    for task, target, strategy, budget, presets in tasks:
        rows = {name: measure(task, name, execution(hand, strategy, budget, name, PRESETS[name]), target, args.seeds)
                for name in presets}
        cma = rows["cmaes"]
        for name, r in rows.items():
            ev = np.array(r.evaluations)
            spread = f"{int(np.median(ev))} [{ev.min()}-{ev.max()}]"
            print(f"{r.task:<32} {name:<11} {r.successes:>4}/{r.seeds:<2} {r.points_reached:>5}/{r.points:<3} "
                  f"{spread:>27} {r.ert:>8.0f} {r.ert_point:>9.0f} {r.seconds:>6.1f}  "
                  + (verdict(r.ert, cma.ert) if name != "cmaes" else ""), flush=True)
        print()
    print("ERT: inf when the optimizer had no successful run. Per point, a GA with a patience stop looks\n"
          "cheaper than it is: it gives up on hard points early, so the run fails.")


if __name__ == "__main__":
    main()
