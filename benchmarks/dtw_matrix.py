"""Our DTW distance matrix against dtaidistance's C code, measured side by side in one run.

Workload: 50 series x 200 samples x 13 features (random walks, seed 0), the issue's size.
Ours compares feature by feature with the thesis/lab definition (L1 local cost, path cost
/ (n + m)), which for 1-D series is dtaidistance's C DTW with inner_dist="euclidean"; we
call it and divide. Printed, best of --repeat runs each:

- ours, 13 features (independent, eq. 5.5) vs dtaidistance dependent DTW on all 13 features
  at once (`dtw_ndim.distance_matrix_fast`): the issue's baseline. Independent DTW does 13x
  the dynamic-programming work, so this ratio is about the definition, not the overhead.
- ours, one summed-columns signal (what DMF's demonstration selector compares for these 50
  demonstrations) vs the same dependent baseline;
- ours vs raw dtaidistance on the same 13 1-D matrices: the cost of our wrapper;
- the pure-Python reference `dtw_reference` (extrapolated from a few pairs) for scale.

    .venv/bin/python benchmarks/dtw_matrix.py [--repeat 3] [--serial]
"""
from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from dtaidistance import dtw as dtai
from dtaidistance import dtw_ndim

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shared.cgda.dtw import dtw_independent_matrix, dtw_matrix, dtw_reference  # noqa: E402


def best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--serial", action="store_true", help="no OpenMP threads, both sides")
    args = parser.parse_args()
    parallel = not args.serial
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(size=(50, 200, 13)), axis=1)
    series = list(x)
    features = [np.ascontiguousarray(x[:, :, k]) for k in range(13)]
    summed = list(x.sum(axis=2))

    # correctness first: our fast path equals the reference definition
    ours = dtw_independent_matrix(series, parallel)
    for i, j in ((0, 1), (3, 17), (48, 49)):
        ref = sum(dtw_reference(x[i, :, k], x[j, :, k]) for k in range(13))
        assert abs(ours[i, j] - ref) <= 1e-9 * ref, (i, j, ours[i, j], ref)

    t_dep = best(lambda: dtw_ndim.distance_matrix_fast(x, parallel=parallel), args.repeat)
    t_ours13 = best(lambda: dtw_independent_matrix(series, parallel), args.repeat)
    t_raw13 = best(lambda: [dtai.distance_matrix_fast(f, inner_dist="euclidean",
                                                       parallel=parallel) for f in features],
                   args.repeat)
    t_ours1 = best(lambda: dtw_matrix(summed, parallel), args.repeat)
    pairs = ((0, 1), (2, 3))
    start = time.perf_counter()
    for i, j in pairs:
        dtw_reference(x[i, :, 0], x[j, :, 0])
    t_ref13 = (time.perf_counter() - start) / len(pairs) * 1225 * 13

    print(f"DTW matrix 50 x 200 x 13, {'serial' if args.serial else 'OpenMP'}, best of "
          f"{args.repeat}")
    print(f"  dtaidistance dependent (dtw_ndim, baseline)   {t_dep:8.3f} s")
    print(f"  ours, 13 features (independent, eq. 5.5)      {t_ours13:8.3f} s   "
          f"ratio {t_ours13 / t_dep:5.2f}")
    print(f"  ours, summed columns (DMF demo selector)      {t_ours1:8.3f} s   "
          f"ratio {t_ours1 / t_dep:5.2f}")
    print(f"  raw dtaidistance, the same 13 1-D matrices    {t_raw13:8.3f} s   "
          f"ours/raw {t_ours13 / t_raw13:5.2f}")
    print(f"  pure-Python reference (extrapolated)          {t_ref13:8.1f} s   "
          f"ratio {t_ref13 / t_dep:5.0f}")


if __name__ == "__main__":
    main()
