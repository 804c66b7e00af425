"""Generalization (thesis 5.1): time rescaling, averaging in temporal intervals, RBF.

Every demonstration is rescaled to t in [0, 1]; all samples form one point cloud; the cloud
is cut into temporal intervals and each interval's point is the mean of its samples
(eq. 5.1, time included); an RBF interpolant through the points is the generalized feature
trajectory. Thesis defaults: one interval per second of the mean duration, closed last
interval, linear RBF. Lab code: `IntervalRule.LAB` (`int(mean(ceil(durations))) // period`
half-open intervals) and scipy's legacy `Rbf` default, which is `kernel="multiquadric"`,
`degree=-1` here (the shape parameter defaults to the same value Rbf picks).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from enum import StrEnum

import numpy as np
from scipy.interpolate import RBFInterpolator

from .data import DataError, DataWarning, DemonstrationSet, Feature
from .dmf import DemonstrationSelector, FeatureSelector, Selection, select

__all__ = ["IntervalRule", "KERNELS", "Provenance", "GeneralizedAction", "Generalizer", "learn"]

# scipy.interpolate.RBFInterpolator's kernels, with the polynomial degree it adds by default.
KERNELS = {"linear": 0, "thin_plate_spline": 1, "cubic": 1, "quintic": 2, "multiquadric": 0,
           "inverse_multiquadric": 0, "inverse_quadratic": 0, "gaussian": 0}


class IntervalRule(StrEnum):
    THESIS = "thesis"  # round(mean duration / period) intervals, the last one closed
    LAB = "lab"        # int(mean(ceil(durations))) // period intervals, all half-open


@dataclass(frozen=True)
class Provenance:
    """Where a model came from: the demonstrations used and what DMF discarded, and why."""

    demonstrations: tuple[str, ...]
    durations: tuple[float, ...]
    discarded_demonstrations: tuple[tuple[str, float], ...] = ()  # (source, z-score)
    demonstration_scores: tuple[float, ...] = ()  # z-score of each used demonstration
    feature_scores: tuple[tuple[str, float], ...] = ()  # (feature, z-score), kept ones
    discarded_features: tuple[tuple[str, float], ...] = ()
    parameters: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class GeneralizedAction:
    """A generalized action: interval points through which the RBF trajectory passes."""

    name: str
    features: tuple[Feature, ...]
    times: np.ndarray   # (K,) normalized times of the interval points
    points: np.ndarray  # (K, M) interval points (eq. 5.1)
    mean_duration: float
    kernel: str
    epsilon: float      # RBF shape parameter (unused by the scale-free kernels)
    degree: int         # degree of the RBF's added polynomial; -1 for none
    provenance: Provenance

    def __post_init__(self) -> None:
        if self.points.shape != (len(self.times), len(self.features)):
            raise DataError(f"action {self.name}: points {self.points.shape} do not match "
                            f"{len(self.times)} times x {len(self.features)} features")
        if len(self.times) < 2:
            raise DataError(f"action {self.name}: needs at least 2 interval points")
        rbf = RBFInterpolator(self.times[:, None], self.points, kernel=self.kernel,
                              epsilon=self.epsilon, degree=self.degree)
        object.__setattr__(self, "_rbf", rbf)

    @property
    def feature_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.features)

    def trajectory(self, t: np.ndarray) -> np.ndarray:
        """The generalized trajectory (len(t), M) at normalized times `t`."""
        t = np.asarray(t, dtype=float)
        return self._rbf(t.reshape(-1, 1))  # type: ignore[attr-defined]

    def sample(self, n: int) -> np.ndarray:
        """`n` samples evenly spread over [0, 1]."""
        return self.trajectory(np.linspace(0.0, 1.0, n))


@dataclass
class Generalizer:
    """Fits a `GeneralizedAction` to a demonstration set (thesis 5.1).

    The linear kernel with its default constant term passes straight lines through the
    points and stays flat beyond the first and last ones. `epsilon=None` picks scipy Rbf's
    default shape, 1 / (mean spacing of the points); `degree=None` RBFInterpolator's default.
    """

    period: float = 1.0
    interval_rule: IntervalRule | str = IntervalRule.THESIS
    kernel: str = "linear"
    epsilon: float | None = None
    degree: int | None = None

    def n_intervals(self, durations: np.ndarray) -> int:
        if IntervalRule(self.interval_rule) is IntervalRule.LAB:
            return int(np.mean(np.ceil(durations))) // int(self.period)
        return round(float(np.mean(durations)) / self.period)

    def fit(self, demos: DemonstrationSet, name: str = "action",
            provenance: Provenance | None = None) -> Generalizer:
        """Sets cloud_t_ / cloud_ (the time-rescaled point cloud), edges_, model_."""
        if not self.period > 0 or not math.isfinite(self.period):
            raise ValueError(f"period must be a positive number of seconds, got {self.period}")
        if self.kernel not in KERNELS:
            raise ValueError(f"unknown RBF kernel {self.kernel!r}; choose from {list(KERNELS)}")
        lab = IntervalRule(self.interval_rule) is IntervalRule.LAB
        if lab and not float(self.period).is_integer():
            raise ValueError(f"the lab interval rule needs a whole number of seconds, "
                             f"got {self.period}")
        demos.require(2, "generalization")
        n = self.n_intervals(demos.durations)
        if n < 2:
            raise DataError(f"{n} interval(s) from a mean duration of "
                            f"{demos.durations.mean():.2f} s with period {self.period} s; "
                            f"use a shorter period ({', '.join(demos.sources)})")
        self.cloud_t_ = np.concatenate([d.normalized_time() for d in demos])
        self.cloud_ = np.concatenate([d.values for d in demos])
        self.edges_ = np.linspace(0.0, 1.0, n + 1)
        index = np.minimum(np.floor(self.cloud_t_ * n).astype(int), n if lab else n - 1)
        times, points = [], []
        for i in range(n):
            inside = index == i
            if not inside.any():
                warnings.warn(f"action {name}: interval {i} [{self.edges_[i]:.3f}, "
                              f"{self.edges_[i + 1]:.3f}) has no samples; skipped",
                              DataWarning, stacklevel=2)
                continue
            times.append(self.cloud_t_[inside].mean())
            points.append(self.cloud_[inside].mean(axis=0))
        times_arr = np.array(times)
        points_arr = np.array(points)
        epsilon = (self.epsilon if self.epsilon is not None
                   else len(times_arr) / float(np.ptp(times_arr)))
        degree = KERNELS[self.kernel] if self.degree is None else self.degree
        base = provenance or Provenance(demos.sources, tuple(demos.durations.tolist()))
        params = {**base.parameters, "generalization": self.params()}
        self.model_ = GeneralizedAction(
            name, demos.features, times_arr, points_arr, float(demos.durations.mean()),
            self.kernel, float(epsilon), degree,
            replace(base, parameters=params))
        return self

    def params(self) -> dict[str, object]:
        return {"period": self.period, "interval_rule": str(self.interval_rule),
                "kernel": self.kernel, "epsilon": self.epsilon, "degree": self.degree}


def learn(demos: DemonstrationSet, name: str,
          demonstration_selector: DemonstrationSelector | None = None,
          feature_selector: FeatureSelector | None = None,
          generalizer: Generalizer | None = None) -> tuple[GeneralizedAction, Selection]:
    """DMF (the selectors given; None skips one, `dmf.select` skips one that cannot work on
    `demos`) then generalization, with full provenance."""
    selection = select(demos, demonstration_selector, feature_selector)
    used = selection.selected
    prov = Provenance(used.sources, tuple(used.durations.tolist()))
    params: dict[str, object] = {"demonstration_selection": None, "feature_selection": None}
    if selection.skipped:
        params["skipped"] = list(selection.skipped)
    if (ds := selection.demonstrations) is not None:
        prov = replace(prov,
                       discarded_demonstrations=tuple(
                           (demos.sources[i], float(ds.scores_[i])) for i in ds.discarded_),
                       demonstration_scores=tuple(float(ds.scores_[i]) for i in ds.kept_))
        params["demonstration_selection"] = ds.params()
    if (fs := selection.features) is not None:
        z = {n: float(s) for n, s in zip(fs.feature_names_, fs.scores_)}
        prov = replace(prov,
                       feature_scores=tuple((n, z[n]) for n in fs.kept_),
                       discarded_features=tuple((n, z[n]) for n in fs.discarded_))
        params["feature_selection"] = fs.params()
    prov = replace(prov, parameters=params)
    model = (generalizer or Generalizer()).fit(used, name, prov).model_
    return model, selection
