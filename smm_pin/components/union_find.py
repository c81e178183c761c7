"""Connected components in NumPy alone: face-connected regions of a grid, components of a graph.

The sweep's grid clustering (:mod:`smm_pin.components.grid_graph`) needs two things:
the face-connected regions of a boolean grid (``scipy.ndimage.label`` with the
cross-shaped structure) and the components of a small graph
(``scipy.sparse.csgraph.connected_components``). Importing those SciPy modules
costs about 0.3 s of CPU, longer than the paper's case computes (≈ 10 ms), so
for grids up to :data:`SMALL_GRID_CELLS` cells :mod:`smm_pin.components.grid_graph` uses
the functions here instead, and the same labels come out (tested against SciPy).

Method: runs of true cells along the last axis are the first regions; runs
that touch across another axis are joined by a vectorised union-find (hooking
to the smaller root, then pointer jumping until every edge has one root).
Labels are numbered as SciPy numbers them: in order of each region's first
cell (C order) for grids, of each component's smallest node for graphs.

:func:`unique_values` and :func:`unique_rows` are ``np.unique`` (and
``np.unique(axis=0)``) by sorting: NumPy ≥ 2.3's ``np.unique`` imports
``numpy.ma`` on its first call, ≈ 40 ms of the paper's ≈ 0.3 s ``smm sweep``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["SMALL_GRID_CELLS", "graph_components", "label_grid", "unique_rows", "unique_values"]

#: Grids up to this many cells are labelled here; larger ones by ``scipy.ndimage``
#: (faster per cell, and its import cost no longer matters).
SMALL_GRID_CELLS = 1 << 22


def graph_components(edges: ArrayLike, n_nodes: int) -> NDArray[np.int64]:
    """Component label of each node of an undirected graph.

    Args:
        edges: node pairs, shape (E, 2), integers in [0, n_nodes).
        n_nodes: number of nodes.

    Returns:
        Labels (n_nodes,), 0 for the component of node 0, then in order of each
        component's smallest node (as ``scipy.sparse.csgraph.connected_components``).
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    parent = np.arange(n_nodes, dtype=np.int64)
    u, v = e[:, 0], e[:, 1]
    while u.size:
        pu, pv = parent[u], parent[v]
        differ = pu != pv
        if not differ.any():
            break
        u, v, pu, pv = u[differ], v[differ], pu[differ], pv[differ]
        # hook every larger root under the smallest root it meets
        np.minimum.at(parent, np.maximum(pu, pv), np.minimum(pu, pv))
        while True:  # pointer jumping: every node points at its root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    # roots are the smallest node of their component: number them in that order
    roots = np.flatnonzero(parent == np.arange(n_nodes))
    rank = np.zeros(n_nodes, dtype=np.int64)
    rank[roots] = np.arange(roots.size)
    return rank[parent]


def label_grid(mask: ArrayLike) -> tuple[NDArray[np.int32], int]:
    """Face-connected regions of a boolean grid (no wrap-around).

    Args:
        mask: shape (N1, …, Nd), d ≥ 1.

    Returns:
        Labels of the same shape (int32; 0 outside the mask, 1 … count inside,
        numbered in order of each region's first cell in C order, as
        ``scipy.ndimage.label`` with ``generate_binary_structure(d, 1)``) and the count.
    """
    m = np.ascontiguousarray(mask, dtype=bool)
    shape = m.shape
    if m.ndim == 0:
        m = m.reshape(1)
    rows = m.reshape(-1, m.shape[-1])
    # a run starts at a true cell whose predecessor in its row is false
    starts = rows.copy()
    starts[:, 1:] &= ~rows[:, :-1]
    run = np.cumsum(starts.reshape(-1), dtype=np.int64).reshape(m.shape) - 1
    n_runs = int(run.reshape(-1)[-1] + 1) if m.size else 0
    edges = []
    for axis in range(m.ndim - 1):
        lo = [slice(None)] * m.ndim
        hi = [slice(None)] * m.ndim
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        both = m[tuple(lo)] & m[tuple(hi)]
        a, b = run[tuple(lo)][both], run[tuple(hi)][both]
        if a.size:  # consecutive equal pairs are the same edge: keep one of each
            keep = np.ones(a.size, dtype=bool)
            keep[1:] = (a[1:] != a[:-1]) | (b[1:] != b[:-1])
            edges.append(np.stack([a[keep], b[keep]], axis=1))
    e = np.concatenate(edges) if edges else np.zeros((0, 2), dtype=np.int64)
    # runs are numbered in C order of their first cell, so the smallest run of a
    # region holds its first cell and graph_components' numbering is SciPy's
    comp = graph_components(e, n_runs)
    labels = np.zeros(m.shape, dtype=np.int32)
    labels[m] = comp[run[m]] + 1
    count = int(comp.max()) + 1 if n_runs else 0
    return labels.reshape(shape), count


def unique_values(values: ArrayLike) -> NDArray:
    """Sorted distinct values of an array (flattened), as ``np.unique(values)``."""
    v = np.sort(np.asarray(values).reshape(-1))
    keep = np.ones(v.size, dtype=bool)
    keep[1:] = v[1:] != v[:-1]
    return v[keep]


def unique_rows(rows: ArrayLike) -> NDArray:
    """Sorted distinct rows of a 2-D array, as ``np.unique(rows, axis=0)``."""
    r = np.asarray(rows)
    r = r[np.lexsort(r.T[::-1])] if r.shape[0] else r.copy()
    keep = np.ones(r.shape[0], dtype=bool)
    keep[1:] = np.any(r[1:] != r[:-1], axis=1)
    return r[keep]
