"""Warm-started searches against the thesis's cold ones: evaluations and joint travel, PAINT and CLEAN.

The main jobs' own settings (`apps/paint_iet.yaml`: IET, CMA-ES with 6 restarts, % painted and the
painted centroid, ε = 8; `apps/clean_ec.yaml`: individual evolution, X Y Z, ε = 12 mm), learned from
the planner's scripted demonstrations, with kinematic rollouts of the scene's world in this process
(the rollout workers' own `Rollout`, without the bus: the counts do not depend on transport).
Cold: every point's search starts at a random point (Algorithm 1); warm: at the previous point,
and within ε the candidate nearest it wins (`Execution(warm_start=True)`). Seeds alternate cold and
warm. Per side: successes (PAINT: the demonstrated squares in order; CLEAN: every point within
20 mm), evaluations (median and range), ERT = all evaluations / successes, and travel (Σ of the
largest joint move per point from the start pose, deg). Reported: ERT(cold) / ERT(warm), the
travel ratio warm / cold per seed, and the issue's targets — PAINT in ≤ 539 evaluations (the lab's
mean with its GA on % painted only: not like for like, the figure to beat) and travel ≤ 0.5×.

    python benchmarks/warm_start.py [--seeds 10] [--task paint clean]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.cgda_planner import demonstrations                      # noqa: E402
from modules.cgda_planner.features import FeatureMap                  # noqa: E402
from shared.cgda.data import read_demonstrations                      # noqa: E402
from shared.cgda.dmf import DemonstrationSelector                     # noqa: E402
from shared.cgda.execution import Execution, travel                   # noqa: E402
from shared.cgda.generalization import learn                          # noqa: E402
from shared.contracts.rollouts import RolloutRequest                  # noqa: E402
from shared.robot import load_robot                                   # noqa: E402
from shared.scene import load_scene                                   # noqa: E402
from shared.sim.rollout import Rollout, choose_kinematics              # noqa: E402
from shared.sim.world import SimWorld                                  # noqa: E402

JOINTS = [0, 1, 3]
PAINT_ORDER = [0, 1, 2, 3, 7, 6, 5, 4, 8, 9, 10, 11, 15, 14, 13, 12]
LAB_PAINT_EVALUATIONS = 539


@dataclass
class Task:
    name: str
    execution: Callable[[bool], Execution]
    target: np.ndarray
    success: Callable[[np.ndarray], bool]


def task(name: str, folder: Path) -> Task:
    scene = load_scene("paint_wall" if name == "paint" else "clean")
    world = SimWorld(load_robot(scene.robot), scene)
    snapshot, rollout = world.snapshot(), Rollout(choose_kinematics(world.skel, world.robot))
    if name == "paint":
        files, arm, strategy, epsilon = demonstrations.paint(folder, scene.wall, PAINT_ORDER), "rightArm", "iet", 8.0
    else:
        files, arm, strategy, epsilon = demonstrations.clean(folder, [633, 533, 456]), "leftArm", "individual", 12.0
    model = learn(read_demonstrations(files), name.upper(), DemonstrationSelector())[0]
    features = FeatureMap(model.feature_names, scene.wall)
    part = load_robot(scene.robot).part(arm)
    start = np.zeros(part.dof)
    bounds = np.column_stack([part.lower[JOINTS], part.upper[JOINTS]])

    def evaluate(Q: np.ndarray) -> np.ndarray:
        request = RolloutRequest(part=arm, joints=JOINTS, points=np.ascontiguousarray(Q, float), start=start,
                                 substeps=20)
        reply = rollout.run(request, snapshot)
        evaluate.orders = reply.order
        return features.from_rollout(reply)

    def execution(warm: bool) -> Execution:
        return Execution(evaluate, bounds, strategy=strategy, optimizer="cmaes", epsilon=epsilon,
                         optimizer_options={"restarts": 6, "max_evaluations": 5000},
                         start=start[JOINTS], warm_start=warm)

    goal = features.goal(model.points)

    def success(joints: np.ndarray) -> bool:
        simulated = evaluate(joints[None])[0]
        if goal is not None:
            return goal.met(evaluate.orders[0])
        return bool(np.all(np.linalg.norm(simulated - model.points, axis=1) < 20.0))

    return Task(name, execution, model.points, success)


def measure(t: Task, seeds: int) -> None:
    rows: dict[bool, list[tuple[int, bool, float, float]]] = {False: [], True: []}
    for seed in range(seeds):
        for warm in (False, True):
            t0 = time.perf_counter()
            result = t.execution(warm).run(t.target, seed)
            rows[warm].append((result.evaluations, t.success(result.joints), travel(np.zeros(3), result.joints),
                               time.perf_counter() - t0))
    ert = {}
    print(f"\n{t.name.upper()} ({seeds} seeds)")
    print(f"{'search':6} {'ok':>6} {'evaluations median [range]':>28} {'ERT':>8} {'travel median':>14} {'s/run':>6}")
    for warm, r in rows.items():
        evals, ok = np.array([e for e, *_ in r]), sum(o for _, o, *_ in r)
        ert[warm] = evals.sum() / ok if ok else float("inf")
        print(f"{'warm' if warm else 'cold':6} {ok:>3}/{seeds:<2} {np.median(evals):>10.0f} [{evals.min()}-{evals.max()}]"
              f"{'':>6} {ert[warm]:>8.0f} {np.median([x[2] for x in r]):>14.0f} {np.mean([x[3] for x in r]):>6.1f}")
    ratio = np.array([w[2] / c[2] for c, w in zip(rows[False], rows[True])])
    cold_ok, warm_ok = (sum(o for _, o, *_ in rows[w]) for w in (False, True))
    speed = f"{ert[False] / ert[True]:.2f}x fewer" if cold_ok and warm_ok else "no ratio (a side had no success)"
    print(f"ERT cold / warm: {speed}; travel warm / cold per seed: median {np.median(ratio):.2f}x "
          f"[{ratio.min():.2f}-{ratio.max():.2f}] (target <= 0.5x {'met' if np.median(ratio) <= 0.5 else 'NOT met'})")
    if t.name == "paint":
        met = warm_ok and ert[True] <= LAB_PAINT_EVALUATIONS
        print(f"PAINT warm ERT {ert[True]:.0f} against the lab's {LAB_PAINT_EVALUATIONS}: {'met' if met else 'NOT met'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--task", nargs="+", choices=["paint", "clean"], default=["paint", "clean"])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.task:
            measure(task(name, Path(tmp) / name), args.seeds)


if __name__ == "__main__":
    main()
