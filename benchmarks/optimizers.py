"""Evaluations to success: the thesis's steady-state GA against CMA-ES on CLEAN-like tasks.

Task (thesis 7.3.1): TEO's left arm moves the hand once round a circle of 30 cm diameter in
the frontal plane, features X Y Z in mm, 3 joints evolved (FrontalLeftShoulder,
SagittalLeftShoulder, FrontalLeftElbow; the others held at 0), joint limits from
robots/teo, ε = 20 mm. The rollout is TEO's forward kinematics (shared.robot.fk_batch), so
the count of evaluations — what a simulator rollout costs — is what is compared.

- individual evolution over the whole circle: success = every point within ε;
- full trajectory evolution (DoF·N genes) of the first few points: success = fitness
  ‖executed − generalized‖ < ε, hence every point within ε too.

Optimizers: the thesis GA (population 30, tournament 3, p_mut 0.7, stop after 10 generations
without improvement); the same GA without that stop (runs to ε or the budget); CMA-ES. The
table gives successes, evaluations per run, the expected evaluations to success
ERT = all evaluations spent / successes (COCO's measure, fair when some runs fail), wall time,
and the ratio ERT(GA) / ERT(CMA-ES). Target: ≥ 5.

    python benchmarks/optimizers.py [--seeds 5] [--points 10] [--full-points 3]
"""
from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from shared.cgda.execution import Execution
from shared.robot import fk_batch, load_robot

EPSILON = 20.0                      # mm
JOINTS = [0, 1, 3]                  # FrontalLeftShoulder, SagittalLeftShoulder, FrontalLeftElbow
CENTRE_POSE = np.array([-50.0, 20.0, 0.0, -60.0, 0.0, 0.0])   # hand in front of the chest

OPTIMIZERS: dict[str, tuple[str, dict[str, Any]]] = {
    "GA (thesis: pop 30, 10-gen stop)": ("ga", {"pop_size": 30}),
    "GA (pop 30, to ε or budget)": ("ga", {"pop_size": 30, "patience": None}),
    "CMA-ES (pycma, IPOP restarts)": ("cmaes", {}),
}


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
    seconds: float

    @property
    def ert(self) -> float:
        """Expected evaluations to a successful run."""
        return sum(self.evaluations) / self.successes if self.successes else float("inf")

    @property
    def ert_point(self) -> float:
        """Expected evaluations per point brought within ε."""
        return sum(self.evaluations) / self.points_reached if self.points_reached else float("inf")


def measure(task: str, label: str, hand: TeoHand, target: np.ndarray, strategy: str,
            seeds: int, budget: int) -> Row:
    name, options = OPTIMIZERS[label]
    ex = Execution(hand, hand.bounds, strategy=strategy, optimizer=name, epsilon=EPSILON,
                   optimizer_options={"max_evaluations": budget, **options})
    successes, reached, evaluations, t0 = 0, 0, [], time.perf_counter()
    for seed in range(seeds):
        result = ex.run(target, seed=seed)
        successes += bool(result.errors.max() < EPSILON and all(s.fitness < EPSILON for s in result.steps))
        reached += int((result.errors < EPSILON).sum())
        evaluations.append(result.evaluations)
    return Row(task, label, successes, reached, seeds * len(target), evaluations, time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--points", type=int, default=10, help="points round the circle (individual)")
    parser.add_argument("--full-points", type=int, default=3, help="points for full trajectory evolution")
    args = parser.parse_args()
    hand = TeoHand()
    circle = hand.circle(args.points)
    tasks = [(f"individual, {args.points}-point circle", circle, "individual", 5_000),
             (f"full, first {args.full_points} points ({3 * args.full_points} genes)",
              circle[: args.full_points], "full", 40_000)]
    print(f"CLEAN-like, TEO leftArm joints {JOINTS}, ε = {EPSILON} mm, {args.seeds} seeds; "
          f"budget per evolution: individual 5000, full 40000\n")
    header = f"{'task':<32} {'optimizer':<34} {'runs ok':>7} {'points ok':>9} {'evals/run median [min-max]':>27} " \
             f"{'ERT/run':>8} {'ERT/point':>9} {'wall s':>6}  {'ratio run':>9} {'ratio point':>11}"
    print(header)
    print("-" * len(header))
    summary = []
    for task, target, strategy, budget in tasks:
        rows = [measure(task, label, hand, target, strategy, args.seeds, budget) for label in OPTIMIZERS]
        cma = rows[-1]
        for r in rows:
            ev = np.array(r.evaluations)
            spread = f"{int(np.median(ev))} [{ev.min()}-{ev.max()}]"
            print(f"{r.task:<32} {r.optimizer:<34} {r.successes:>4}/{args.seeds:<2} {r.points_reached:>5}/{r.points:<3} "
                  f"{spread:>27} {r.ert:>8.0f} {r.ert_point:>9.0f} {r.seconds:>6.2f}  "
                  f"{r.ert / cma.ert:>8.1f}x {r.ert_point / cma.ert_point:>10.1f}x")
        summary.append((task, rows[0], rows[1], cma))
        print()
    print("ratio = ERT(optimizer) / ERT(CMA-ES); inf: the optimizer had no successful run. Per point, the thesis GA\n"
          "looks cheaper than it is: its 10-generation stop gives up on hard points early, so the run fails.")
    for task, thesis, unlimited, cma in summary:
        ratios = (thesis.ert / cma.ert, unlimited.ert / cma.ert)
        print(f"{task}: CMA-ES needs {ratios[0]:.1f}x fewer evaluations per successful run than the thesis GA, "
              f"{ratios[1]:.1f}x than the GA without its stop rule (per point within ε: "
              f"{thesis.ert_point / cma.ert_point:.1f}x, {unlimited.ert_point / cma.ert_point:.1f}x); "
              f"target >= 5x per run: {'met' if min(ratios) >= 5 else 'NOT met'}")

if __name__ == "__main__":
    main()
