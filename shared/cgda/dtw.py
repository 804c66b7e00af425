"""Dynamic Time Warping as the thesis and the lab code define it (eq. 4.5-4.7, 5.5).

The local cost is L1 (|a-b| for the 1-D signals DMF and recognition compare), the recursion
takes the cheapest of the three neighbours (i-1, j), (i, j-1), (i-1, j-1), and the path cost
is divided by n + m, the lengths of both signals (the normalized path cost CPnorm).

For 1-D series this equals dtaidistance's C DTW with `inner_dist="euclidean"` (|a-b|, no
square root) followed by the division, so the fast path uses dtaidistance;
`dtw_reference` is the plain definition the fast path is tested against.
Multi-feature signals are compared feature by feature and the costs summed (eq. 5.5).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from dtaidistance import dtw as _dtai
from scipy.spatial.distance import pdist, squareform

__all__ = ["dtw_reference", "dtw_distance", "dtw_matrix", "dtw_independent",
           "dtw_independent_matrix", "euclidean_matrix", "resample"]

_INNER = "euclidean"  # dtaidistance's name for |a-b| on 1-D series, result not square-rooted


def _series(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"DTW needs a non-empty 1-D series, got shape {a.shape}")
    return a


def dtw_reference(a: np.ndarray, b: np.ndarray) -> float:
    """The definition, one cell at a time: L1 cost, 3-neighbour recursion, / (n + m)."""
    a, b = _series(a), _series(b)
    n, m = len(a), len(b)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            acc[i, j] = abs(a[i - 1] - b[j - 1]) + min(acc[i - 1, j], acc[i, j - 1],
                                                       acc[i - 1, j - 1])
    return float(acc[n, m] / (n + m))


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Normalized DTW path cost of two 1-D series (dtaidistance C)."""
    a, b = _series(a), _series(b)
    return _dtai.distance_fast(a, b, inner_dist=_INNER, use_pruning=False) / (len(a) + len(b))


def dtw_matrix(series: Sequence[np.ndarray], parallel: bool = True) -> np.ndarray:
    """Symmetric matrix of normalized DTW costs between 1-D series of any lengths (eq. 4.7)."""
    prepared = [_series(s) for s in series]
    if len(prepared) < 2:
        return np.zeros((len(prepared), len(prepared)))
    raw = np.asarray(_dtai.distance_matrix_fast(prepared, inner_dist=_INNER, parallel=parallel))
    lengths = np.array([len(s) for s in prepared], dtype=float)
    return raw / (lengths[:, None] + lengths[None, :])


def dtw_independent(a: np.ndarray, b: np.ndarray) -> float:
    """Sum over features of the normalized 1-D DTW costs of (N, M) and (K, M) arrays (eq. 5.5)."""
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"feature counts differ: {a.shape} vs {b.shape}")
    return float(sum(dtw_distance(a[:, k], b[:, k]) for k in range(a.shape[1])))


def dtw_independent_matrix(series: Sequence[np.ndarray], parallel: bool = True) -> np.ndarray:
    """Matrix of `dtw_independent` costs between (N_i, M) arrays: one 1-D matrix per feature."""
    widths = {s.shape[1] for s in series}
    if len(widths) != 1:
        raise ValueError(f"feature counts differ between series: {sorted(widths)}")
    return sum(dtw_matrix([s[:, k] for s in series], parallel) for k in range(widths.pop()))


def resample(signal: np.ndarray, n: int) -> np.ndarray:
    """`signal` (N,) linearly resampled to `n` samples over normalized time (eq. 5.6)."""
    return np.interp(np.linspace(0.0, 1.0, n), np.linspace(0.0, 1.0, len(signal)), signal)


def euclidean_matrix(series: Sequence[np.ndarray]) -> np.ndarray:
    """‖x_i − x_j‖ between 1-D series after time normalization to the longest length."""
    n = max(len(s) for s in series)
    stacked = np.stack([resample(np.asarray(s, dtype=float), n) for s in series])
    return squareform(pdist(stacked))
