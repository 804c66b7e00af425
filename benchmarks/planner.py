"""The planner on the simulator: evaluations and wall time to success, GA vs CMA-ES, per strategy,
on CLEAN and PAINT; and rollout throughput with 1 and 2 simulator workers.

Everything goes through the real path of `cgda_planner`: `SimRollouts` → `spread_rollouts` over
Zenoh → `rollout_worker` processes, on a private router and namespace. Demonstrations are the
planner's scripted ones, learned with DMF and generalization as the apps do.

- CLEAN (TEO's left arm, joints 0 1 3, features X Y Z mm, ε = 20 mm): individual evolution over
  the 10-point circle; IET over it; full trajectory evolution of its first 3 points (9 genes).
  Success: every point of the winner within ε.
- PAINT (right arm, joints 0 1 3, % painted + painted centroid, ε = 8): IET over the 16 squares;
  full trajectory evolution of the first 3 squares. Success: the demonstrated squares painted in
  the demonstrated order by the whole winner. (Individual evolution cannot succeed on PAINT: each
  point alone starts from the same pose, so % painted cannot accumulate; it is not measured.)

Optimizers, by preset name (`shared.cgda.optimizers`): `ga-batched` (the thesis GA, population
30, tournament 3, p_mut 0.7, stop after 10 generations without improvement, with 10 disjoint
tournaments per rollout request) and `cmaes` (pycma, IPOP restarts), the same ε and evaluation
budget per evolution. The sequential `ga` and `ga-lab` send one candidate per request, which
would make this benchmark take hours; `benchmarks/optimizers.py` measures them (10 seeds,
kinematic rollouts). ERT = all evaluations
spent / successful runs (COCO's expected running time); a ratio is "met" only when both sides
succeeded, a GA below CMA-ES is printed as "GA wins".

Throughput: batches of PAINT trajectories through `SimRollouts` (features included), 1 and 2
workers alternating 7 times, 0.5 s each, medians. A request costs about 1 ms whatever its size,
so small batches gain less from a second worker than large ones. Balance: 2 workers pinned to
cores 0 and 1 with a busy process on core 1, the pool's balanced dispatch against an even split.
Targets: ERT(GA) / ERT(CMA-ES) ≥ 5; 2 workers ≥ 1.6× the rollout throughput of 1.

    python benchmarks/planner.py [--seeds 5] [--batch 64 256]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from modules.cgda_planner import demonstrations                      # noqa: E402
from modules.cgda_planner.features import FeatureMap                  # noqa: E402
from modules.cgda_planner.rollouts import SimRollouts                 # noqa: E402
from shared.contracts.rollouts import RolloutPool, RolloutRequest     # noqa: E402
from shared.scene import load_scene                         # noqa: E402
from modules.supervisor.process import end_processes                  # noqa: E402
from shared.bus import BusSettings, Node                              # noqa: E402
from shared.cgda.data import read_demonstrations                      # noqa: E402
from shared.cgda.dmf import DemonstrationSelector                     # noqa: E402
from shared.cgda.execution import Execution                           # noqa: E402
from shared.cgda.generalization import GeneralizedAction, learn       # noqa: E402
from shared.robot import load_robot                                   # noqa: E402
from benchmarks.optimizers import verdict                             # noqa: E402

PAINT_SCENE = "apps/scenes/paint_wall.yaml"
PAINT_ORDER = [0, 1, 2, 3, 7, 6, 5, 4, 8, 9, 10, 11, 15, 14, 13, 12]
CLEAN_CENTRE = [633.0, 533.0, 456.0]
JOINTS = [0, 1, 3]
OPTIMIZERS: dict[str, dict[str, Any]] = {"ga-batched": {}, "cmaes": {"restarts": 6}}   # preset: options


@dataclass(frozen=True)
class Task:
    name: str
    scene: str
    arm: str
    model: GeneralizedAction
    features: FeatureMap
    strategy: str
    points: int
    epsilon: float
    budget: int


class Workers:
    """A private router and `rollout_worker` processes, ended by pid."""

    def __init__(self) -> None:
        import socket
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.endpoint, self.namespace = f"tcp/127.0.0.1:{port}", f"bench-{uuid.uuid4().hex[:6]}"
        self.router = Node("bench-router", BusSettings(mode="router", listen=(self.endpoint,), connect=(),
                                                       namespace=self.namespace), presence=False)
        self.node = Node("bench", BusSettings(connect=(self.endpoint,), namespace=self.namespace))
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, scene: str) -> None:
        env = {**os.environ, **self.node.settings.to_env(), "PYTHONPATH": str(ROOT)}
        self.procs[name] = subprocess.Popen([sys.executable, "-m", "modules.rollout_worker", "--name", name, "--scene",
                                             scene], env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                                            stderr=subprocess.DEVNULL)
        presence = self.node.watch_presence()
        if not presence.wait(lambda alive: name in alive, 30):
            raise RuntimeError(f"worker {name} did not come up")

    def stop(self, name: str) -> None:
        proc = self.procs.pop(name)
        end_processes([psutil.Process(proc.pid)], timeout=5)
        proc.wait()
        gone = self.node.watch_presence()
        if not gone.wait(lambda alive: name not in alive, 10):
            raise RuntimeError(f"worker {name} is still announced after it ended")

    def stop_all(self) -> None:
        for name in list(self.procs):
            self.stop(name)

    def close(self) -> None:
        self.stop_all()
        self.node.close()
        self.router.close()


def learned(kind: str, folder: Path) -> GeneralizedAction:
    if kind == "CLEAN":
        files = demonstrations.clean(folder / "clean", CLEAN_CENTRE)
    else:
        files = demonstrations.paint(folder / "paint", load_scene(PAINT_SCENE).wall, PAINT_ORDER)
    return learn(read_demonstrations(files), kind, DemonstrationSelector())[0]


def success(task: Task, evaluate: SimRollouts, joints: np.ndarray, target: np.ndarray) -> bool:
    features = evaluate(joints[None])[0]
    if task.features.wall is not None:
        return evaluate.last_orders[0] == task.features.order_of(target)
    return bool(np.all(np.linalg.norm(features - target, axis=1) < task.epsilon))


def measure(task: Task, node: Node, label: str, seeds: int) -> dict[str, Any]:
    arm = load_robot("teo").part(task.arm)
    bounds = np.column_stack([arm.lower[JOINTS], arm.upper[JOINTS]])
    evaluate = SimRollouts(node, task.arm, JOINTS, np.zeros(arm.dof), task.features)
    target = task.model.points[: task.points]
    ex = Execution(evaluate, bounds, strategy=task.strategy, optimizer=label, epsilon=task.epsilon,
                   optimizer_options={"max_evaluations": task.budget, **OPTIMIZERS[label]})
    evals, seconds, ok = [], [], 0
    for seed in range(seeds):
        t0 = time.perf_counter()
        result = ex.run(target, seed=seed)
        seconds.append(time.perf_counter() - t0)
        evals.append(result.evaluations)
        ok += success(task, evaluate, result.joints, target)
    return {"ok": ok, "evals": evals, "seconds": seconds,
            "ert": sum(evals) / ok if ok else float("inf"), "wall": sum(seconds) / ok if ok else float("inf")}


def rate(run_batch: Callable[[], object], batch: int, seconds: float = 0.5) -> float:
    """Trajectories per second of `run_batch` called again and again for `seconds`."""
    done, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        run_batch()
        done += batch
    return done / elapsed


def pairs_text(numerator: list[float], denominator: list[float]) -> str:
    """The ratio of each measured pair: median [min-max]."""
    r = np.array(numerator) / np.array(denominator)
    return f"median {np.median(r):.2f}x [{r.min():.2f}-{r.max():.2f}]"


def throughput(node: Node, workers: Workers, batch: int, scene: str,
               repeats: int = 7) -> tuple[list[float], list[float]]:
    """Rollouts/s of PAINT-like trajectories (16 points) with 1 worker and with 2, measured in
    alternation (`repeats` pairs), so that the two of a pair see the same machine."""
    arm = load_robot("teo").part("rightArm")
    rng = np.random.default_rng(0)
    features = FeatureMap(("painted", "painted_Y", "painted_Z"), load_scene(scene).wall)
    Q = rng.uniform(arm.lower[JOINTS], arm.upper[JOINTS], (batch, 16, len(JOINTS)))
    rates: dict[int, list[float]] = {1: [], 2: []}
    workers.stop_all()
    workers.start("w0", scene)
    for _ in range(repeats):
        for n in (1, 2):
            if n == 2:
                workers.start("w1", scene)
            evaluate = SimRollouts(node, "rightArm", JOINTS, np.zeros(arm.dof), features)   # sees the n workers
            for _ in range(2):                                 # warm-up: discovery, first queries
                evaluate(Q)
            assert len(evaluate.workers) == n, evaluate.workers
            rates[n].append(rate(lambda: evaluate(Q), batch))
            if n == 2:
                workers.stop("w1")
    return rates[1], rates[2]


def balance(node: Node, workers: Workers, batch: int, scene: str, repeats: int = 5) -> tuple[list[float], list[float]]:
    """Rollouts/s with 2 workers on cores 0 and 1 while a busy process shares core 1: the pool's
    balanced dispatch against an even split (one chunk per worker), alternating `repeats` pairs."""
    arm = load_robot("teo").part("rightArm")
    points = np.random.default_rng(1).uniform(arm.lower[JOINTS], arm.upper[JOINTS], (batch, 16, len(JOINTS)))
    request = RolloutRequest(part="rightArm", joints=JOINTS, points=points, start=np.zeros(arm.dof))
    workers.stop_all()
    for k in range(2):
        workers.start(f"w{k}", scene)
        subprocess.run(["taskset", "-a", "-p", "-c", str(k), str(workers.procs[f"w{k}"].pid)],
                       check=True, stdout=subprocess.DEVNULL)
    balanced, even = RolloutPool(node), RolloutPool(node)
    even.CHUNKS_PER_WORKER, even.MIN_CHUNK = 1, 1
    hog = subprocess.Popen(["taskset", "-c", "1", sys.executable, "-c", "while True: pass"])
    rates: dict[int, list[float]] = {0: [], 1: []}
    try:
        for pool in (balanced, even):                      # warm-up
            pool.run(request)
        for _ in range(repeats):
            for i, pool in enumerate((balanced, even)):
                rates[i].append(rate(lambda: pool.run(request), batch))
    finally:
        hog.kill()
        hog.wait()
    return rates[0], rates[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--batch", type=int, nargs="+", default=[64, 256, 1024],
                        help="trajectories per rollout batch (throughput)")
    parser.add_argument("--throughput-only", action="store_true", help="skip the GA vs CMA-ES table")
    args = parser.parse_args()
    workers = Workers()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            clean, paint = learned("CLEAN", Path(tmp)), learned("PAINT", Path(tmp))
        cf, pf = FeatureMap(clean.feature_names), FeatureMap(paint.feature_names, load_scene(PAINT_SCENE).wall)
        tasks = [Task("CLEAN 10-pt circle", "clean", "leftArm", clean, cf, "individual", 10, 20.0, 5000),
                 Task("CLEAN 10-pt circle", "clean", "leftArm", clean, cf, "iet", 10, 20.0, 5000),
                 Task("CLEAN first 3 pts", "clean", "leftArm", clean, cf, "full", 3, 20.0, 20000),
                 Task("PAINT 16 squares", PAINT_SCENE, "rightArm", paint, pf, "iet", 16, 8.0, 5000),
                 Task("PAINT first 3 squares", PAINT_SCENE, "rightArm", paint, pf, "full", 3, 8.0, 20000)]
        if args.throughput_only:
            tasks = []
        print(f"{args.seeds} seeds per row; joints {JOINTS}; one rollout_worker; budget per evolution as listed\n")
        head = (f"{'task':<22} {'strategy':<10} {'optimizer':<12} {'ok':>5} {'evals median [min-max]':>24} "
                f"{'ERT':>8} {'s/success':>9}")
        print(head)
        print("-" * len(head))
        ratios = []
        scene = None
        for task in tasks:
            if task.scene != scene:
                workers.stop_all()
                workers.start("w0", task.scene)
                scene = task.scene
            rows = {label: measure(task, workers.node, label, args.seeds) for label in OPTIMIZERS}
            ratios.extend((task, label, rows[label], rows["cmaes"]) for label in rows if label != "cmaes")
            for label, r in rows.items():
                ev = np.array(r["evals"])
                print(f"{task.name:<22} {task.strategy:<10} {label:<12} {r['ok']:>2}/{args.seeds:<2} "
                      f"{f'{int(np.median(ev))} [{ev.min()}-{ev.max()}]':>24} {r['ert']:>8.0f} {r['wall']:>9.2f}")
        print()
        for batch in args.batch:
            one, two = throughput(workers.node, workers, batch, PAINT_SCENE)
            print(f"rollout throughput, PAINT trajectories of 16 points, batches of {batch}: "
                  f"1 worker {np.median(one):.0f}/s, 2 workers {np.median(two):.0f}/s (medians); "
                  f"ratio of each pair: {pairs_text(two, one)} (target >= 1.6x) on {os.cpu_count()} cores")
        if {0, 1} <= os.sched_getaffinity(0):
            for batch in args.batch:
                balanced, even = balance(workers.node, workers, batch, PAINT_SCENE)
                print(f"2 workers, one sharing its core with a busy process, batches of {batch}: balanced "
                      f"{np.median(balanced):.0f}/s, even split {np.median(even):.0f}/s (medians); "
                      f"balanced / even per pair: {pairs_text(balanced, even)}")
        for task, label, ga, cma in ratios:
            print(f"{task.name} / {task.strategy}: ERT({label}) / ERT(cmaes) = {verdict(ga['ert'], cma['ert'])}; "
                  f"wall time per success: {verdict(ga['wall'], cma['wall'])}")
    finally:
        workers.close()


if __name__ == "__main__":
    main()
