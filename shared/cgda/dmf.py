"""Dissimilarity Mapping Filtering (thesis ch. 4): demonstration and feature selection.

Preprocess (normalize; reduce each demonstration to one signal) -> dissimilarity (DTW or
Euclidean distance matrix) -> mapping (one value per signal) -> filtering (discard the most
dissimilar). Every block is a parameter; the defaults are the thesis's (no normalization,
summing columns, DTW, sum mapping, one-sided z-score with alpha = 0.5, one pass). The lab
code's choices are reachable: `Normalization.PHYSICAL` with limits for the feature selector
and `Mapping.TOTAL` (divided by the grand total, which leaves z-scores unchanged).

Selectors follow fit -> attributes: after `fit`, `scores_`, `kept_`, `discarded_` and the
intermediate matrices are available for reports and plots.

Few demonstrations or features: a filter never leaves fewer signals than the next block needs
(`keep_at_least`: 2 demonstrations for feature selection and generalization, 1 feature); the
best-scoring ones it would discard are kept back with a `DataWarning`. `select` skips, with a
warning, a selector that cannot work on the set: demonstration selection below 3
demonstrations, feature selection below 2 demonstrations or when the filter would discard some
feature whatever the data (a z-score over n values always has one at 1/sqrt(n-1) or more, so
alpha = 0.5 needs 5 features). `strict=True` turns both into errors: the thesis's blocks as
given, no fallback.
"""
from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol, TypeVar

import numpy as np

from .data import DataError, DataWarning, DemonstrationSet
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

    def can_keep_all(self, n: int) -> bool:
        """Whether some n unequal values all score at or below the threshold."""
        ...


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

    def can_keep_all(self, n: int) -> bool:
        """n z-scores have mean 0 and mean square 1, so the largest is >= 1/sqrt(n-1)."""
        return n < 2 or 1.0 / math.sqrt(n - 1) <= self.alpha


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

    def can_keep_all(self, n: int) -> bool:
        """Values split in two equal halves score +-1/1.4826 at any n."""
        return n < 2 or 1.0 / 1.4826 <= self.k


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


def _kept(labels: Sequence[str], passes: list[PassResult], minimum: int, strict: bool,
          what: str) -> tuple[np.ndarray, np.ndarray]:
    """The kept mask of the last pass and the signals kept back so that `minimum` remain:
    the best-scoring (lowest z) of those the last pass discarded, with a `DataWarning`
    (a `DataError` when `strict`)."""
    last = passes[-1]
    mask = np.zeros(len(labels), dtype=bool)
    mask[last.indices[last.kept]] = True
    short = min(minimum, len(labels)) - int(mask.sum())
    if short <= 0:
        return mask, np.array([], dtype=int)
    kept = [labels[i] for i in np.flatnonzero(mask)]
    message = (f"{what}: the filter keeps {len(kept)} of {len(labels)} "
               f"({', '.join(kept) or 'none'}) but at least {minimum} must remain")
    if strict:
        raise DataError(message)
    order = np.argsort(last.scores[~last.kept], kind="stable")
    back = np.sort(last.indices[~last.kept][order[:short]])
    mask[back] = True
    scores = dict(zip(last.indices.tolist(), last.scores.tolist()))
    warnings.warn(f"{message}; kept back the best-scoring "
                  f"{', '.join(f'{labels[i]} (z {scores[i]:+.2f})' for i in back)}",
                  DataWarning, stacklevel=4)
    return mask, back


@dataclass
class DemonstrationSelector:
    """DMF as demonstration selector (thesis 4.2): discards badly performed or sensed ones."""

    normalization: Normalization | str = Normalization.NONE
    reduction: Reduction | str = Reduction.COLUMNS
    dissimilarity: Dissimilarity | str = Dissimilarity.DTW
    mapping: Mapping | str = Mapping.SUM
    filter: Filter = field(default_factory=ZScoreFilter)
    passes: int = 1
    keep_at_least: int = 2  # what feature selection and generalization need
    strict: bool = False

    def skip_reason(self, demos: DemonstrationSet) -> str | None:
        """Why this selector cannot work on `demos` (None when it can)."""
        if len(demos) < 3:
            return (f"demonstration selection needs at least 3 demonstrations to tell an "
                    f"outlier; got {len(demos)} ({', '.join(demos.sources)})")
        return None

    def fit(self, demos: DemonstrationSet) -> DemonstrationSelector:
        """Sets signals_, distance_matrix_, passes_, values_, scores_, kept_, discarded_ and
        kept_back_ (indices the filter discarded but `keep_at_least` kept)."""
        demos.require(3, "demonstration selection")
        self.signals_ = reduce(normalize(demos, self.normalization), self.reduction)
        self.distance_matrix_ = distance_matrix(self.signals_, self.dissimilarity)
        self.passes_ = _filter_passes(self.distance_matrix_, self.mapping, self.filter,
                                      self.passes)
        self.values_ = self.passes_[0].values
        self.scores_ = _final_scores(len(demos), self.passes_)
        mask, self.kept_back_ = _kept(demos.sources, self.passes_, self.keep_at_least,
                                      self.strict, "demonstration selection")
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
    keep_at_least: int = 1  # an action needs a feature
    strict: bool = False

    def skip_reason(self, demos: DemonstrationSet) -> str | None:
        """Why this selector cannot work on `demos` (None when it can): too few
        demonstrations or features, or so few features that the filter would discard one
        whatever the data (then it cannot tell relevant from irrelevant)."""
        names = ", ".join(demos.feature_names)
        if len(demos) < 2:
            return f"feature selection needs at least 2 demonstrations; got {demos.sources[0]}"
        if len(demos.features) < 2:
            return f"feature selection needs at least 2 features; {demos.sources[0]} has {names}"
        if not self.filter.can_keep_all(len(demos.features)):
            return (f"feature selection: with {len(demos.features)} features ({names}) the "
                    f"{type(self.filter).__name__} (threshold {self.filter.threshold:g}) would "
                    f"discard at least one whatever the data")
        return None

    def fit(self, demos: DemonstrationSet) -> FeatureSelector:
        """Sets feature_names_, matrices_ (M, R, R), passes_, values_, scores_, kept_,
        discarded_ and kept_back_ (names)."""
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
        mask, back = _kept(demos.feature_names, self.passes_, self.keep_at_least, self.strict,
                           "feature selection")
        names = np.array(demos.feature_names)
        self.kept_ = tuple(names[mask].tolist())
        self.discarded_ = tuple(names[~mask].tolist())
        self.kept_back_ = tuple(names[back].tolist())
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


_S = TypeVar("_S", DemonstrationSelector, FeatureSelector)


@dataclass(frozen=True)
class Selection:
    """Result of DMF: demonstrations first, then features on the kept ones (thesis 3.2).

    A selector that was given but could not work on the set is None, and `skipped` says why.
    """

    demonstrations: DemonstrationSelector | None
    features: FeatureSelector | None
    selected: DemonstrationSet
    skipped: tuple[str, ...] = ()


def select(demos: DemonstrationSet,
           demonstration_selector: DemonstrationSelector | None = None,
           feature_selector: FeatureSelector | None = None) -> Selection:
    """Runs the selectors given (None skips one) in the thesis's order.

    The one rule the command line and the planner share: a selector that cannot work on the
    set (its `skip_reason`) is skipped with a `DataWarning`, unless it is `strict`, when its
    `fit` raises instead.
    """
    skipped: list[str] = []

    def runs(selector: _S | None, on: DemonstrationSet) -> _S | None:
        reason = None if selector is None or selector.strict else selector.skip_reason(on)
        if reason is None:
            return selector
        warnings.warn(f"{reason}; skipped", DataWarning, stacklevel=3)
        skipped.append(reason)
        return None

    selected = demos
    if (ds := runs(demonstration_selector, demos)) is not None:
        selected = demos.subset(ds.fit(demos).kept_)
    if (fs := runs(feature_selector, selected)) is not None:
        selected = selected.select_features(fs.fit(selected).kept_)
    return Selection(ds, fs, selected, tuple(skipped))
