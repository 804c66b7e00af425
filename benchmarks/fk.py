"""Forward-kinematics throughput: batched numpy DH (`fk_batch`) against DART, same arm, same run.

Baseline: the bare dartpy loop a rollout would otherwise run, `skel.setPositions(q)` then the
tool BodyNode's `getWorldTransform()` per configuration, on TEO's URDF loaded with a fixed
root. Also shown: the per-call numpy `fk`. Both sides return the full 4×4 tool pose; the
script checks they agree before timing. Prints configurations per second and the ratio
fk_batch / DART for each batch size.

    python benchmarks/fk.py [--robot teo] [--part leftArm] [--seconds 0.5]
"""
from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import dartpy as dart
import numpy as np

from shared.robot import fk, fk_batch, load_robot
from shared.robot.urdf import to_urdf


def rate(run: Callable[[], None], configs_per_run: int, seconds: float) -> float:
    """Configurations per second, the best of three timed windows of about `seconds` each."""
    run()                                            # warm-up
    best = 0.0
    for _ in range(3):
        n, t0 = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - t0) < seconds:
            run()
            n += 1
        best = max(best, n * configs_per_run / elapsed)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="teo")
    ap.add_argument("--part", default="leftArm")
    ap.add_argument("--seconds", type=float, default=0.5, help="length of each timed window")
    args = ap.parse_args()

    robot = load_robot(args.robot)
    arm = robot.part(args.part)
    loader = dart.utils.DartLoader()
    opts = dart.utils.DartLoaderOptions()
    opts.mDefaultRootJointType = dart.utils.DartLoaderRootJointType.FIXED
    loader.setOptions(opts)
    skel = loader.parseSkeletonString(to_urdf(robot), "")
    dofs = [skel.getJoint(j.name).getIndexInSkeleton(0) for j in arm.joints]
    tool = skel.getBodyNode(arm.tool_link)
    rng = np.random.default_rng(0)
    Q = rng.uniform(arm.lower, arm.upper, size=(10_000, arm.dof))
    positions = np.zeros((len(Q), skel.getNumDofs()))
    positions[:, dofs] = np.radians(Q)

    def dart_loop(rows: np.ndarray) -> np.ndarray:
        out = np.empty((len(rows), 4, 4))
        for k, q in enumerate(rows):
            skel.setPositions(q)
            out[k] = tool.getWorldTransform().matrix()
        return out

    check = slice(0, 200)
    assert np.allclose(dart_loop(positions[check]), fk_batch(arm, Q[check]), atol=1e-9), "DART and DH disagree"

    n_dart = 2000
    dart_rate = rate(lambda: dart_loop(positions[:n_dart]), n_dart, args.seconds)
    single_rate = rate(lambda: [fk(arm, q) for q in Q[:500]], 500, args.seconds)
    print(f"{robot.name} {arm.name} ({arm.dof} DoF), full 4x4 tool pose per configuration")
    print(f"{'method':<34}{'configs/s':>14}{'vs DART':>10}")
    print(f"{'DART setPositions+getWorldTransform':<34}{dart_rate:>14,.0f}{1.0:>10.2f}")
    print(f"{'numpy fk (one per call)':<34}{single_rate:>14,.0f}{single_rate / dart_rate:>10.2f}")
    for batch in (1, 10, 100, 1000, 10_000):
        r = rate(lambda: fk_batch(arm, Q[:batch]), batch, args.seconds)
        print(f"{f'numpy fk_batch, batch {batch}':<34}{r:>14,.0f}{r / dart_rate:>10.2f}")


if __name__ == "__main__":
    main()
