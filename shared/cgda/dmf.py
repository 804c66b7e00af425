"""Dissimilarity Mapping Filtering (thesis ch. 4): demonstration and feature selection.

Preprocess (normalize; reduce each demonstration to one signal) -> dissimilarity (DTW or
Euclidean distance matrix) -> mapping (one value per signal) -> filtering (discard the most
dissimilar). Every block is a parameter; the defaults are the thesis's (no normalization,
summing columns, DTW, sum mapping, one-sided z-score with alpha = 0.5, one pass). The lab
code's choices are reachable: `Normalization.PHYSICAL` with limits for the feature selector
and `Mapping.TOTAL` (divided by the grand total, which leaves z-scores unchanged).

Selectors follow fit -> attributes: after `fit`, `scores_`, `kept_`, `discarded_` and the
intermediate matrices are available for reports and plots.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol

import numpy as np

from .data import DataError, DemonstrationSet
from .dtw import dtw_matrix, euclidean_matrix

__all__ = ["Normalization", "Reduction", "Dissimilarity", "Mapping", "ZScoreFilter",
           "MedianMADFilter", "Filter", "PassResult", "DemonstrationSelector",
           "FeatureSelector", "Selection", "select", "normalize", "reduce"]


class Normalization(StrEnum):
    """Preprocessing of each feature (eq. 4.1-4.4)."""

    NONE = "none"
    MINMAX = "minmax"              # per feature per demonstration to [0, 1] (eq. 4.1)
    STANDARDIZED = "standardized"  # per feature per demonstration, zero mean unit std (4.2)
    WHOLE = "whole"                # divided by the feature's largest magnitude in the set (4.3)
    PHYSICAL = "physical"          # (x - lo) / (hi - lo) with the sensor's limits (4.4)


class Reduction(StrEnum):
    """How a demonstration becomes one signal for the demonstration selector (4.2.1)."""

    COLUMNS = "columns"  # sum of all features at each time step: N x 1
    ROWS = "rows"        # sum over time of each feature: 1 x M


class Dissimilarity(StrEnum):
    DTW = "dtw"
    EUCLIDEAN = "euclidean"


class Mapping(StrEnum):
    """Distance matrix -> one value per signal (eq. 4.8)."""

    SUM = "sum"      # V_i = sum_j C(d_i, d_j), the thesis
    TOTAL = "total"  # the same divided by the grand total of the matrix, the lab code


def normalize(demos: DemonstrationSet, method: Normalization | str) -> list[np.ndarray]:
    """Each demonstration's values (N_i, M) after `method`; constant features map to 0."""
    method = Normalization(method)
    values = [d.values for d in demos]
    if method is Normalization.NONE:
        return values
    if method is Normalization.MINMAX:
        return [_safe_divide(v - v.min(axis=0), np.ptp(v, axis=0)) for v in values]
    if method is Normalization.STANDARDIZED:
        return [_safe_divide(v - v.mean(axis=0), v.std(axis=0)) for v in values]
    if method is Normalization.WHOLE:
        peak = np.max([np.abs(v).max(axis=0) for v in values], axis=0)
        return [_safe_divide(v, peak) for v in values]
    missing = [f.name for f in demos.features if f.limits is None]
    if missing:
        raise DataError(f"physical normalization needs limits for feature(s) {missing} "
                        f"({demos.sources[0]} and others)")
    lo = np.array([f.limits[0] for f in demos.features])  # type: ignore[index]
    hi = np.array([f.limits[1] for f in demos.features])  # type: ignore[index]
    if np.any(hi <= lo):
        bad = [f.name for f, a, b in zip(demos.features, lo, hi) if b <= a]
        raise DataError(f"physical limits of {bad} are empty (high <= low)")
    return [(v - lo) / (hi - lo) for v in values]


def _safe_divide(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return np.divide(num, den, out=np.zeros_like(num), where=den != 0)


def reduce(values: Sequence[np.ndarray], reduction: Reduction | str) -> list[np.ndarray]:
    """Each (N_i, M) demonstration to one 1-D signal (summing columns or rows)."""
    axis = 1 if Reduction(reduction) is Reduction.COLUMNS else 0
    return [v.sum(axis=axis) for v in values]


def distance_matrix(signals: Sequence[np.ndarray], metric: Dissimilarity | str) -> np.ndarray:
    if Dissimilarity(metric) is Dissimilarity.DTW:
        return dtw_matrix(signals)
    return euclidean_matrix(signals)


def map_values(matrix: np.ndarray, mapping: Mapping | str) -> np.ndarray:
    """Row sums of the distance matrix (eq. 4.8), divided by the grand total for TOTAL."""
    values = matrix.sum(axis=1)
    if Mapping(mapping) is Mapping.TOTAL and matrix.sum() > 0:
        values = values / matrix.sum()
    return values


class Filter(Protocol):
    """Scores values and keeps those at or below the threshold (one-sided)."""

    threshold: float

    def scores(self, values: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class ZScoreFilter:
    """The thesis filter (eq. 4.9): z = (V - mean) / std (ddof 0), discard z > alpha.

    One-sided because only the largest dissimilarities are outliers. All-equal values give
    z = 0. Assumes the relevant signals outnumber the irrelevant ones.
    """

    alpha: float = 0.5

    @property
    def threshold(self) -> float:
        return self.alpha

    def scores(self, values: np.ndarray) -> np.ndarray:
        std = values.std()
        return np.zeros_like(values) if std == 0 else (values - values.mean()) / std


@dataclass(frozen=True)
class MedianMADFilter:
    """Robust alternative (not in the thesis): z = (V - median) / (1.4826 MAD), discard z > k.

    The median and the median absolute deviation ignore up to half the signals being
    irrelevant, which is where the mean and std of the z-score get dragged (thesis 4.2.4).
    k = 3.5 is Iglewicz and Hoaglin's customary outlier cut; when more than half the values
    equal the median (MAD = 0) their fallback, 1.2533 x the mean absolute deviation, is used.
    """

    k: float = 3.5

    @property
    def threshold(self) -> float:
        return self.k

    def scores(self, values: np.ndarray) -> np.ndarray:
        deviation = values - np.median(values)
        scale = 1.4826 * np.median(np.abs(deviation))
        if scale == 0:
            scale = 1.2533 * np.mean(np.abs(deviation))
        return np.zeros_like(values) if scale == 0 else deviation / scale


@dataclass(frozen=True)
class PassResult:
    """One filtering pass over the signals `indices` (into the fitted set)."""

    indices: np.ndarray
    values: np.ndarray
    scores: np.ndarray
    kept: np.ndarray  # bool per entry of `indices`


def _filter_passes(matrices: np.ndarray, mapping: Mapping | str, filt: Filter,
                   passes: int) -> list[PassResult]:
    """Iterated map + filter over the (R, R) distance matrix `matrices`.

    Each pass maps over the remaining signals only, by slicing the matrix (thesis 4.2.4:
    apply the filter again; twice is enough for most cases).
    """
    if passes < 1:
        raise ValueError(f"passes must be >= 1, got {passes}")
    remaining = np.arange(len(matrices))
    results = []
    for _ in range(passes):
        values = map_values(matrices[np.ix_(remaining, remaining)], mapping)
        scores = filt.scores(values)
        kept = scores <= filt.threshold
        results.append(PassResult(remaining, values, scores, kept))
        if kept.all() or kept.sum() < 2:
            break
        remaining = remaining[kept]
    return results


def _final_scores(n: int, passes: list[PassResult]) -> np.ndarray:
    """Per signal: its score at the last pass it took part in."""
    scores = np.full(n, np.nan)
    for p in passes:
        scores[p.indices] = p.scores
    return scores


def _kept(n: int, passes: list[PassResult]) -> np.ndarray:
    last = passes[-1]
    mask = np.zeros(n, dtype=bool)
    mask[last.indices[last.kept]] = True
    return mask


@dataclass
class DemonstrationSelector:
    """DMF as demonstration selector (thesis 4.2): discards badly performed or sensed ones."""

    normalization: Normalization | str = Normalization.NONE
    reduction: Reduction | str = Reduction.COLUMNS
    dissimilarity: Dissimilarity | str = Dissimilarity.DTW
    mapping: Mapping | str = Mapping.SUM
    filter: Filter = field(default_factory=ZScoreFilter)
    passes: int = 1

    def fit(self, demos: DemonstrationSet) -> DemonstrationSelector:
        """Sets signals_, distance_matrix_, passes_, values_, scores_, kept_, discarded_."""
        demos.require(3, "demonstration selection")
        self.signals_ = reduce(normalize(demos, self.normalization), self.reduction)
        self.distance_matrix_ = distance_matrix(self.signals_, self.dissimilarity)
        self.passes_ = _filter_passes(self.distance_matrix_, self.mapping, self.filter,
                                      self.passes)
        self.values_ = self.passes_[0].values
        self.scores_ = _final_scores(len(demos), self.passes_)
        mask = _kept(len(demos), self.passes_)
        self.kept_ = np.flatnonzero(mask)
        self.discarded_ = np.flatnonzero(~mask)
        return self

    def params(self) -> dict[str, object]:
        return _params(self)


@dataclass
class FeatureSelector:
    """DMF as feature selector (thesis 4.3): per feature, a DTW matrix over demonstrations,
    V = the matrix's total, z-score over features, discard z > alpha."""

    normalization: Normalization | str = Normalization.NONE
    dissimilarity: Dissimilarity | str = Dissimilarity.DTW
    mapping: Mapping | str = Mapping.SUM
    filter: Filter = field(default_factory=ZScoreFilter)
    passes: int = 1

    def fit(self, demos: DemonstrationSet) -> FeatureSelector:
        """Sets feature_names_, matrices_ (M, R, R), passes_, values_, scores_, kept_ and
        discarded_ (names)."""
        demos.require(2, "feature selection")
        if len(demos.features) < 2:
            raise DataError(f"feature selection needs at least 2 features; "
                            f"{demos.sources[0]} has {list(demos.feature_names)}")
        self.feature_names_ = demos.feature_names
        values = normalize(demos, self.normalization)
        self.matrices_ = np.stack([distance_matrix([v[:, k] for v in values], self.dissimilarity)
                                   for k in range(len(demos.features))])
        totals = self.matrices_.sum(axis=(1, 2))
        # The per-feature totals do not depend on each other, so a pass over the remaining
        # features is the same map+filter over a diagonal "matrix" of totals.
        self.passes_ = _filter_passes(np.diag(totals), self.mapping, self.filter, self.passes)
        self.values_ = self.passes_[0].values
        self.scores_ = _final_scores(len(totals), self.passes_)
        mask = _kept(len(totals), self.passes_)
        names = np.array(demos.feature_names)
        self.kept_ = tuple(names[mask].tolist())
        self.discarded_ = tuple(names[~mask].tolist())
        return self

    def params(self) -> dict[str, object]:
        return _params(self)


def _params(selector: DemonstrationSelector | FeatureSelector) -> dict[str, object]:
    out: dict[str, object] = {}
    for name in selector.__dataclass_fields__:
        value = getattr(selector, name)
        if name == "filter":
            out[name] = {"kind": type(value).__name__, "threshold": value.threshold}
        else:
            out[name] = str(value) if isinstance(value, StrEnum) else value
    return out


@dataclass(frozen=True)
class Selection:
    """Result of DMF: demonstrations first, then features on the kept ones (thesis 3.2)."""

    demonstrations: DemonstrationSelector | None
    features: FeatureSelector | None
    selected: DemonstrationSet


def select(demos: DemonstrationSet,
           demonstration_selector: DemonstrationSelector | None = None,
           feature_selector: FeatureSelector | None = None) -> Selection:
    """Runs the selectors given (None skips one) in the thesis's order."""
    selected = demos
    if demonstration_selector is not None:
        demonstration_selector.fit(demos)
        selected = demos.subset(demonstration_selector.kept_)
    if feature_selector is not None:
        feature_selector.fit(selected)
        selected = selected.select_features(feature_selector.kept_)
    return Selection(demonstration_selector, feature_selector, selected)
