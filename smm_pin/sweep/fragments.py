"""Fragments of a 2-D sweep: tiny grid components that belong to a nearby component.

Where a manifold runs along a joint limit, its in-limit part can be a sliver
narrower than a grid cell: the grid then samples it at isolated cells, and the
grid graph makes each one a component of its own (a *fragment*) although the
manifold joins it to a nearby large component off the grid. A fragment is not
noise (it is a real, checked configuration), so it is never dropped: a
component with fewer than ``max_points`` points whose nearest point of a
larger component is within ``radius`` (wrap-around Euclidean distance in joint
space [rad]) joins that component; otherwise it stays a component.

The bound this states: two components closer than ``radius`` where one of them
has fewer than ``max_points`` grid points are reported as one (the cellular
automaton has the same limitation at √(n+3)·h).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..labels import relabel
from ..neighbors import WrappedKDTree

__all__ = ["absorb_fragments"]


def absorb_fragments(
    q: ArrayLike,
    labels: ArrayLike,
    periodic: ArrayLike,
    *,
    max_points: int,
    radius: float,
) -> tuple[NDArray[np.int64], int]:
    """Join each fragment to the nearest larger component within ``radius``.

    Args:
        q: points, shape (P, n) [rad / m].
        labels: their component labels, shape (P,), −1 for noise (left alone).
        periodic: mask of shape (n,), True for coordinates on the circle.
        max_points: a component with fewer points is a fragment.
        radius: largest distance from a fragment to the component it joins [rad].

    Returns:
        New labels (sizes descending, as :func:`smm_pin.labels.relabel`) and the
        number of fragments joined to another component.
    """
    q = np.asarray(q, dtype=float)
    labels = np.asarray(labels, dtype=np.int64).copy()
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    small = ids[counts < max_points]
    if small.size == 0 or small.size == ids.size:
        return labels, 0
    is_small = np.isin(labels, small)
    large = np.flatnonzero((labels >= 0) & ~is_small)
    tree = WrappedKDTree(q[large], periodic)
    d, nearest = tree.query(q[is_small])
    d, nearest = np.asarray(d, dtype=float), np.asarray(nearest, dtype=np.int64)
    rows = np.flatnonzero(is_small)
    joined = 0
    for k in small:
        mine = labels[rows] == k
        best = int(np.argmin(np.where(mine, d, np.inf)))
        if d[best] <= radius:
            labels[rows[mine]] = labels[large[nearest[best]]]
            joined += 1
    return relabel(labels), joined
