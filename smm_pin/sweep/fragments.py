"""Fragments of a 2-D sweep: grid components that belong to a nearby component.

Where a manifold runs along a joint limit, or a joint turns fast with the
grid coordinates, its in-limit part can be a strip narrower than a grid cell:
the grid samples it at isolated cells or short runs, and the grid graph makes
each piece a component of its own (a *fragment*) although the manifold joins
them off the grid. A fragment is not noise (it is a real, checked
configuration), so it is never dropped: every component with fewer than
``max_points`` points is joined to every other component that comes within
``radius`` of it (wrap-around Euclidean distance in joint space [rad]),
transitively (single linkage); otherwise it stays a component.

The bound this states: two components closer than ``radius`` where one of them
has fewer than ``max_points`` grid points are reported as one (with
``max_points`` ≥ all the points: any two components closer than ``radius``;
the cellular automaton's face graph had it at √(n+3)·h, before its link check).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ALL_COMPONENTS", "BALL_NEIGHBOURS", "absorb_fragments"]

#: ``max_points`` that makes every component a fragment (single linkage of all).
ALL_COMPONENTS = 1 << 62
#: A fragment asks one tree of all points when it has fewer than 1/this of them.
BALL_NEIGHBOURS = 32


def absorb_fragments(
    q: ArrayLike,
    labels: ArrayLike,
    periodic: ArrayLike,
    *,
    max_points: int,
    radius: float,
) -> tuple[NDArray[np.int64], int]:
    """Join each fragment to every component within ``radius``, transitively.

    Args:
        q: points, shape (P, n) [rad / m].
        labels: their component labels, shape (P,), −1 for noise (left alone).
        periodic: mask of shape (n,), True for coordinates on the circle.
        max_points: a component with fewer points is a fragment
            (:data:`ALL_COMPONENTS`: every component).
        radius: largest distance from a fragment to a component it joins [rad].

    Returns:
        New labels (sizes descending, as :func:`smm_pin.components.labels.relabel`) and the
        number of joins (components before less components after).
    """
    from scipy.sparse import coo_matrix  # SciPy loads only here (the paper sweep needs none)
    from scipy.sparse.csgraph import connected_components

    from ..components.labels import relabel
    from ..components.neighbors import WrappedKDTree

    q = np.asarray(q, dtype=float)
    labels = np.asarray(labels, dtype=np.int64).copy()
    ids, counts = np.unique(labels[labels >= 0], return_counts=True)
    small = ids[counts < max_points]
    if small.size == 0 or ids.size < 2:
        return labels, 0
    # a pair within the radius has a fragment in it: query only the fragments' points,
    # and when every component is one, all but the largest (the pair's other end asks)
    if small.size == ids.size:
        small = small[small != ids[np.argmax(counts)]]
    kept = np.flatnonzero(labels >= 0)
    tree = None
    pairs = []  # (fragment, component) label pairs within the radius
    for k in small:
        mine = labels[kept] == k
        rows = kept[mine]
        if rows.size * BALL_NEIGHBOURS < kept.size:  # few points: ask one tree of all
            if tree is None:
                tree = WrappedKDTree(q[kept], periodic)
            near = tree.query_ball_point(q[rows], radius)
            found = np.concatenate([np.asarray(v, dtype=np.int64) for v in near])
            found = labels[kept[found]]
        else:  # many points: a tree of them, asked by every other point
            others = kept[~mine]
            d, _ = WrappedKDTree(q[rows], periodic).query(q[others], distance_upper_bound=radius)
            found = labels[others[np.isfinite(d)]]
        pairs.append(np.stack([np.full(found.size, k), found], axis=1))
    a, b = np.concatenate(pairs).T
    sel = a != b
    k = int(ids.max()) + 1
    graph = coo_matrix((np.ones(int(sel.sum())), (a[sel], b[sel])), shape=(k, k))
    _, comp = connected_components(graph, directed=False)
    labels[kept] = comp[labels[kept]]
    joined = ids.size - int(np.unique(comp[ids]).size)
    return relabel(labels), joined
