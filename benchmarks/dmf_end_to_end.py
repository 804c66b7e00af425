"""DMF end to end on 50 block-moving demonstrations, against the plain definition, one run.

40 correct and 10 wrong synthetic demonstrations (about 9-13 s at 25 Hz, 13 features): the
demonstration selector (summing columns, DTW, z-score) then the feature selector (13 DTW
matrices over the kept demonstrations). The baseline is the same pipeline with the
pure-Python `dtw_reference` in place of the dtaidistance-backed matrices, measured on a
sample of pairs and extrapolated to all pairs (running it in full takes many minutes).

    .venv/bin/python benchmarks/dmf_end_to_end.py [--repeat 3] [--sample-pairs 3]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from shared.cgda.dmf import DemonstrationSelector, FeatureSelector, reduce, select  # noqa: E402
from shared.cgda.dtw import dtw_reference  # noqa: E402
from shared.cgda.synthetic import block_moving  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--sample-pairs", type=int, default=3)
    args = parser.parse_args()
    demos = block_moving(n_correct=40, n_wrong=10, seed=0)

    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        result = select(demos, DemonstrationSelector(), FeatureSelector())
        times.append(time.perf_counter() - start)
    ours = min(times)
    kept = result.demonstrations.kept_

    signals = reduce([d.values for d in demos], "columns")
    start = time.perf_counter()
    for i in range(args.sample_pairs):
        dtw_reference(signals[i], signals[i + 1])
    per_pair = (time.perf_counter() - start) / args.sample_pairs
    n, r = len(demos), len(kept)
    pairs = n * (n - 1) // 2 + 13 * r * (r - 1) // 2
    baseline = per_pair * pairs

    wrong = set(range(40, 50))
    print(f"DMF on {n} demonstrations x 13 features (mean {demos.durations.mean():.1f} s, "
          f"{np.mean([len(d.t) for d in demos]):.0f} samples), best of {args.repeat}")
    print(f"  discarded demonstrations: {result.demonstrations.discarded_.tolist()} "
          f"(wrong ones: 40-49; missed {sorted(wrong - set(result.demonstrations.discarded_))})")
    print(f"  discarded features: {list(result.features.discarded_)}")
    print(f"  ours (dtaidistance C behind dtw_matrix)        {ours:8.3f} s")
    print(f"  pure-Python reference DTW ({pairs} pairs, ex.)  {baseline:8.1f} s   "
          f"speed-up {baseline / ours:6.0f}x")


if __name__ == "__main__":
    main()
