"""Component labels: stable ordering by size and the noise rule.

Every clustering in smm_pin gives labels 0, 1, … ordered by component size
(largest first; ties by first point) and −1 for noise: a component with fewer
than ``min_points`` points.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter

__all__ = ["check_min_points", "order_by_size", "relabel"]


def order_by_size(
    sizes: NDArray[np.int64], first: NDArray[np.int64], min_points: int
) -> NDArray[np.int64]:
    """Map raw component ids to final labels: by size descending, ties by ``first``."""
    keep = np.flatnonzero(sizes >= min_points)
    order = keep[np.lexsort((first[keep], -sizes[keep]))]
    mapping = np.full(sizes.size, -1, dtype=np.int64)
    mapping[order] = np.arange(order.size)
    return mapping


def relabel(labels: ArrayLike, min_points: int = 1) -> NDArray[np.int64]:
    """Stable component labels: 0 = largest, …; components below ``min_points`` → −1.

    Args:
        labels: raw labels, shape (P,), −1 for noise, other ids arbitrary.
        min_points: the noise rule: a component with fewer points becomes noise.

    Returns:
        New labels, shape (P,): sizes descending, ties broken by the index of
        each component's first point; −1 for noise.
    """
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    if labels.size == 0:
        return labels.copy()
    ids, inverse, counts = np.unique(labels, return_inverse=True, return_counts=True)
    first = np.full(ids.size, labels.size, dtype=np.int64)
    np.minimum.at(first, inverse, np.arange(labels.size))
    counts = np.where(ids < 0, 0, counts)  # noise stays noise
    mapping = order_by_size(counts, first, max(int(min_points), 1))
    return mapping[inverse]


def check_min_points(value: object, name: str = "min_points") -> int:
    """Validate a noise-rule threshold: an integer ≥ 1."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameter(name, value, "an integer >= 1")
    return int(value)
