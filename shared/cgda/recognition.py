"""Recognition (thesis 5.2): which generalized action does a query demonstration match?

The query is rescaled to t in [0, 1] and the generalized trajectory is sampled at the same
normalized times. DTW cost: normalized 1-D DTW path cost per feature, summed over features
(eq. 5.5). Euclidean cost: J = ‖X − Y‖ over all samples and features (eq. 5.6), stricter
because it does not forgive reordering in time. The smallest cost is the match.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from .data import DataError, Demonstration
from .dtw import dtw_independent
from .generalization import GeneralizedAction

__all__ = ["Metric", "cost", "Ranked", "rank", "cost_matrix"]


class Metric(StrEnum):
    DTW = "dtw"              # eq. 5.5
    EUCLIDEAN = "euclidean"  # eq. 5.6


def _paired(query: Demonstration, model: GeneralizedAction) -> tuple[np.ndarray, np.ndarray]:
    missing = [n for n in model.feature_names if n not in query.feature_names]
    if missing:
        raise DataError(f"{query.source}: lacks feature(s) {missing} of action {model.name} "
                        f"(query has {list(query.feature_names)})")
    x = query.select(model.feature_names).values
    return x, model.trajectory(query.normalized_time())


def cost(query: Demonstration, model: GeneralizedAction, metric: Metric | str = Metric.DTW
         ) -> float:
    """Discrepancy between a query demonstration and a generalized action."""
    x, y = _paired(query, model)
    if Metric(metric) is Metric.DTW:
        return dtw_independent(x, y)
    return float(np.linalg.norm(x - y))


@dataclass(frozen=True)
class Ranked:
    action: str
    cost: float


def rank(query: Demonstration, models: Sequence[GeneralizedAction],
         metric: Metric | str = Metric.DTW) -> list[Ranked]:
    """Actions from best (cheapest) to worst match."""
    if not models:
        raise DataError(f"{query.source}: no actions to compare against")
    return sorted((Ranked(m.name, cost(query, m, metric)) for m in models), key=lambda r: r.cost)


def cost_matrix(queries: Mapping[str, Demonstration] | Sequence[Demonstration],
                models: Sequence[GeneralizedAction], metric: Metric | str = Metric.DTW
                ) -> np.ndarray:
    """Queries x actions costs (the form of Table 7.2)."""
    items = list(queries.values()) if isinstance(queries, Mapping) else list(queries)
    return np.array([[cost(q, m, metric) for m in models] for q in items])
