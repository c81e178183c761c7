"""Clustering point clouds into disjoint self-motion manifolds, with angle wrap-around.

Two ways, both giving labels 0, 1, … ordered by component size (largest
first; ties by first point), and −1 for noise:

- :class:`TorusDBSCAN`: scikit-learn's DBSCAN (as in the paper) on a sparse
  radius-neighbour graph built with :class:`~smm_pin.neighbors.WrappedKDTree`,
  so distances wrap on periodic coordinates (a manifold crossing ±π is one
  cluster). Quadratic-ish in density, for up to a few million points.
- :func:`grid_components`: the connectivity of the sweep's own grid. Each IK
  branch b over the grid of swept joints is a set of valid cells; its
  face-connected regions ("sheets") are nodes of a small graph. Sheets are
  joined (i) across the seam of a periodic swept joint, where the first and
  last grid index are the same angle, and (ii) across a fold: in a cell whose
  neighbour violates fold margin k, the branch pairs that meet on fold k are
  joined. Linear in the number of cells, usable at N = 6000.

Noise rule (both): a component with fewer than ``min_points`` points is
labelled −1 (noise) instead of being merged into another or kept as a
manifold. The sweep sets ``min_points`` from ``noise_fraction`` × the
number of points (see :func:`smm_pin.sweep.sweep`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage, sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, ClusterMixin

from .angles import wrapped_distance
from .exceptions import InvalidParameter
from .neighbors import WrappedKDTree

__all__ = ["GridComponents", "SKLEARN_MAX_PAIRS", "TorusDBSCAN", "grid_components", "relabel"]

#: ``TorusDBSCAN(algorithm="auto")`` uses scikit-learn up to this many neighbour pairs.
SKLEARN_MAX_PAIRS = 5_000_000


def _order_by_size(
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
    mapping = _order_by_size(counts, first, max(int(min_points), 1))
    return mapping[inverse]


def _check_min_points(value: object, name: str = "min_points") -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidParameter(name, value, "an integer >= 1")
    return int(value)


class TorusDBSCAN(ClusterMixin, BaseEstimator):
    """DBSCAN with wrap-around distances on periodic coordinates.

    Neighbourhoods come from :class:`~smm_pin.neighbors.WrappedKDTree`. Two
    exact implementations of the same definition (core points have at least
    ``min_samples`` points, themselves included, within ``eps``; clusters are
    the core points connected by steps ≤ ``eps``, plus the border points within
    ``eps`` of one):

    - ``sklearn``: scikit-learn's ``DBSCAN`` (as in the paper) on the sparse
      wrap-around radius graph; memory grows with the number of neighbour pairs;
    - ``blocked``: core points and their links computed block by block with a
      union of components, memory O(P + block); a border point joins the
      cluster of its lowest-index core neighbour;
    - ``auto`` (default): ``sklearn`` up to :data:`SKLEARN_MAX_PAIRS` pairs,
      else ``blocked``.

    Args:
        eps: neighbourhood radius [rad / m] (Euclidean on the product of
            circles and lines).
        min_samples: neighbours (the point included) that make a core point.
        periodic: mask of periodic coordinates, shape (n,); None means all.
        min_points: noise rule: clusters with fewer points are labelled −1.
        algorithm: ``auto``, ``sklearn`` or ``blocked``.

    Attributes:
        labels_: cluster per point, shape (P,), 0 = largest, −1 = noise.
        core_sample_indices_: indices of the core points.
        n_clusters_: number of clusters (noise excluded).
        cluster_sizes_: points per cluster, label order.
        n_pairs_: neighbour pairs closer than ``eps`` (each pair once).
        algorithm_: the implementation used.
    """

    def __init__(
        self,
        eps: float = 0.1,
        min_samples: int = 4,
        periodic: ArrayLike | None = None,
        min_points: int = 1,
        algorithm: str = "auto",
    ) -> None:
        self.eps = eps
        self.min_samples = min_samples
        self.periodic = periodic
        self.min_points = min_points
        self.algorithm = algorithm

    def fit(self, X: ArrayLike, y: object = None) -> TorusDBSCAN:
        """Cluster the points ``X`` (P, n)."""
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or not np.all(np.isfinite(X)):
            raise InvalidParameter("X", f"array of shape {X.shape}", "finite points (P, n)")
        try:
            eps = float(self.eps)
        except (TypeError, ValueError) as err:
            raise InvalidParameter("eps", self.eps, "a finite number > 0") from err
        if not (np.isfinite(eps) and eps > 0):
            raise InvalidParameter("eps", self.eps, "a finite number > 0")
        min_samples = _check_min_points(self.min_samples, "min_samples")
        min_points = _check_min_points(self.min_points)
        if self.algorithm not in ("auto", "sklearn", "blocked"):
            raise InvalidParameter("algorithm", self.algorithm, "auto, sklearn or blocked")
        n = X.shape[1]
        periodic = np.ones(n, bool) if self.periodic is None else np.asarray(self.periodic, bool)
        if periodic.shape != (n,):
            raise InvalidParameter("periodic", self.periodic, f"a mask of {n} booleans")
        p = X.shape[0]
        self.algorithm_ = self.algorithm
        if p == 0:
            self.labels_ = np.zeros(0, dtype=np.int64)
            self.core_sample_indices_ = np.zeros(0, dtype=np.intp)
            self.n_clusters_, self.cluster_sizes_, self.n_pairs_ = 0, [], 0
            return self
        tree = WrappedKDTree(X, periodic)
        mapped = tree._queries(X)
        counts = np.asarray(tree.tree.query_ball_point(mapped, eps, return_length=True))
        self.n_pairs_ = int((counts.sum() - p) // 2)
        if self.algorithm == "auto":
            self.algorithm_ = "sklearn" if self.n_pairs_ <= SKLEARN_MAX_PAIRS else "blocked"
        if self.algorithm_ == "sklearn":
            raw, core = self._sklearn(X, tree, eps, min_samples, periodic)
        else:
            raw, core = self._blocked(tree, mapped, counts >= min_samples, eps)
        self.labels_ = relabel(raw, min_points)
        self.core_sample_indices_ = core
        keep = self.labels_[self.labels_ >= 0]
        self.cluster_sizes_ = [int(c) for c in np.bincount(keep)] if keep.size else []
        self.n_clusters_ = len(self.cluster_sizes_)
        return self

    @staticmethod
    def _sklearn(X, tree, eps, min_samples, periodic):
        p = X.shape[0]
        pairs = tree.query_pairs(eps)
        d = wrapped_distance(X[pairs[:, 0]], X[pairs[:, 1]], periodic) if pairs.size else []
        d = np.maximum(np.asarray(d, dtype=float), np.finfo(float).tiny)  # keep duplicates
        i = np.concatenate([pairs[:, 0], pairs[:, 1]])
        j = np.concatenate([pairs[:, 1], pairs[:, 0]])
        graph = sparse.csr_matrix((np.concatenate([d, d]), (i, j)), shape=(p, p))
        from sklearn.cluster import DBSCAN

        db = DBSCAN(eps=eps, min_samples=min_samples, metric="precomputed").fit(graph)
        return db.labels_, np.asarray(db.core_sample_indices_)

    @staticmethod
    def _blocked(tree, mapped, core, eps, block: int = 20_000):
        p = mapped.shape[0]

        def links(idx):
            """Neighbour pairs (point of idx, any point) within eps, as two index arrays."""
            sub = cKDTree(mapped[idx], boxsize=tree.tree.boxsize)
            pairs = sub.sparse_distance_matrix(tree.tree, eps, output_type="ndarray")
            return idx[pairs["i"]], pairs["j"].astype(np.int64)

        comp = np.arange(p)
        core_idx = np.flatnonzero(core)
        for b0 in range(0, core_idx.size, block):
            i, j = links(core_idx[b0 : b0 + block])
            sel = core[j]
            a, b = comp[i[sel]], comp[j[sel]]
            graph = sparse.coo_matrix((np.ones(a.size, np.int8), (a, b)), shape=(p, p))
            _, merged = connected_components(graph, directed=False)
            comp = merged[comp]
        labels = np.where(core, comp, -1)
        border = np.flatnonzero(~core)
        for b0 in range(0, border.size, block):
            i, j = links(border[b0 : b0 + block])
            sel = core[j]
            i, j = i[sel], j[sel]
            if i.size:  # each border point joins its lowest-index core neighbour
                order = np.lexsort((j, i))
                i, j = i[order], j[order]
                first = np.r_[True, i[1:] != i[:-1]]
                labels[i[first]] = comp[j[first]]
        return labels, core_idx


@dataclass
class GridComponents:
    """Result of :func:`grid_components`.

    Attributes:
        labels: component per valid (cell, branch), C order over cells then
            branches (the sweep's point order), shape (P,), −1 for noise.
        sizes: points per component, label order.
        sheets: face-connected regions of valid cells, summed over branches.
        seam_joins: sheet pairs joined across periodic seams.
        fold_joins: sheet pairs joined across folds.
        junction_joins: sheet pairs joined at junctions.
        noise_components: components dropped by the noise rule.
        noise_points: points in them.
    """

    labels: NDArray[np.int64]
    sizes: list[int]
    sheets: int
    seam_joins: int
    fold_joins: int
    junction_joins: int
    noise_components: int
    noise_points: int

    @property
    def n_components(self) -> int:
        """Number of components (noise excluded)."""
        return len(self.sizes)


def _next_to_violation(ok: NDArray[np.bool_], closed: Sequence[bool]) -> NDArray[np.bool_]:
    """Cells where ``ok`` holds and a face neighbour (seams wrapped) violates it."""
    bad = ~ok
    near = np.zeros_like(ok)
    full = (slice(None),) * ok.ndim
    for axis, is_closed in enumerate(closed):
        n = ok.shape[axis]
        if n < 2:
            continue

        def at(sl, axis=axis):
            return (*full[:axis], sl, *full[axis + 1 :])

        near[at(slice(1, None))] |= bad[at(slice(None, -1))]
        near[at(slice(None, -1))] |= bad[at(slice(1, None))]
        if is_closed and n > 2:  # index n-1 is index 0: neighbours of 0 are 1 and n-2
            near[at(0)] |= bad[at(n - 2)]
            near[at(n - 1)] |= bad[at(1)]
    near &= ok
    return near


def _cells_near(
    location: NDArray[np.float64], shape: tuple[int, ...], closed: Sequence[bool], radius: float
) -> tuple[NDArray[np.intp], ...]:
    """Grid cells within ``radius`` (index units) of a fractional index location."""
    per_axis = []
    for c, n, is_closed in zip(location, shape, closed, strict=True):
        offs = np.arange(math.floor(c - radius), math.ceil(c + radius) + 1)
        if is_closed and n > 1:
            idx = np.mod(offs, n - 1)
            # index 0 is also index n-1 (the same angle)
            offs = np.concatenate([offs, offs[idx == 0]])
            idx = np.concatenate([idx, np.full(int(np.sum(idx == 0)), n - 1)])
        else:
            keep = (offs >= 0) & (offs < n)
            offs, idx = offs[keep], offs[keep]
        per_axis.append((offs.astype(float) - c, idx))
    mesh_d = np.meshgrid(*[d for d, _ in per_axis], indexing="ij")
    mesh_i = np.meshgrid(*[i for _, i in per_axis], indexing="ij")
    near = sum(d * d for d in mesh_d) <= radius * radius
    return tuple(m[near] for m in mesh_i)


def grid_components(
    valid: ArrayLike,
    fold_ok: ArrayLike | None = None,
    fold_pairs: Sequence[Sequence[tuple[int, int]]] = (),
    closed: Sequence[bool] | None = None,
    *,
    junctions: Sequence[tuple[ArrayLike, Sequence[Sequence[int]]]] = (),
    junction_radius: float = 3.0,
    min_points: int = 1,
    chunk_cells: int = 1 << 20,
) -> GridComponents:
    """Components of the sweep's grid graph: sheets joined across seams and folds.

    Args:
        valid: shape (*grid, B): True where branch b has a solution in the cell.
        fold_ok: shape (*grid, K): True where fold margin k is ≥ 0 (None: no folds).
        fold_pairs: per fold k, the branch pairs that coincide on it.
        closed: per grid axis, True when the axis spans a full turn with both
            ends included (index N−1 is the same angle as index 0).
        junctions: points of the grid where the swept joints stop parametrising
            the manifold and branches meet (dh5: a' = 0, where a circle of q3
            sits over one cell): ``(location, groups)`` with the location in
            fractional grid indices, shape (r,), and groups of branches; every
            sheet of a group's branches with a valid cell within
            ``junction_radius`` cells of the location is joined.
        junction_radius: radius around a junction [grid cells].
        min_points: the noise rule: components with fewer points become −1.
        chunk_cells: cells per block when writing the point labels.

    Returns:
        Labels in the sweep's point order and the graph's figures.
    """
    valid = np.asarray(valid, dtype=bool)
    if valid.ndim < 2:
        raise InvalidParameter("valid", valid.shape, "shape (*grid, branches)")
    shape, nb = valid.shape[:-1], valid.shape[-1]
    closed = tuple(closed) if closed is not None else (False,) * len(shape)
    if len(closed) != len(shape):
        raise InvalidParameter("closed", closed, f"one flag per grid axis ({len(shape)})")
    min_points = _check_min_points(min_points)
    structure = ndimage.generate_binary_structure(len(shape), 1)

    # Sheets: face-connected valid cells of each branch (branches with equal masks share work).
    flat = valid.reshape(-1, nb)
    # a broadcast view (stride 0 over branches) is shared by construction
    shared = nb == 1 or valid.strides[-1] == 0 or bool(np.all(flat == flat[:, :1]))
    masks: list[NDArray[np.bool_]] = []
    labels_of: list[NDArray[np.int32]] = []
    counts_of: list[NDArray[np.int64]] = []
    which: list[int] = []  # label array of each branch
    base = np.zeros(nb + 1, dtype=np.int64)
    for b in range(nb):
        if shared and masks:
            same = 0
        else:
            mask = np.ascontiguousarray(valid[..., b])
            same = next((d for d, m in enumerate(masks) if np.array_equal(m, mask)), None)
        if same is None:
            lab = np.zeros(shape, dtype=np.int32)
            count = ndimage.label(mask, structure=structure, output=lab)
            masks.append(mask)
            labels_of.append(lab)
            counts_of.append(np.bincount(lab.reshape(-1), minlength=count + 1)[1:])
            same = len(masks) - 1
        which.append(same)
        base[b + 1] = base[b] + counts_of[same].size
    n_nodes = int(base[-1])
    node_size = np.concatenate([counts_of[which[b]] for b in range(nb)]) if nb else np.zeros(0)

    def node(b: int, lab: NDArray[np.int32]) -> NDArray[np.int64]:
        return base[b] + lab.astype(np.int64) - 1

    edges: list[NDArray[np.int64]] = []
    seam_joins = 0
    for axis, is_closed in enumerate(closed):
        if not is_closed:
            continue
        for b in range(nb):
            lab = labels_of[which[b]]
            l0, l1 = lab.take(0, axis=axis), lab.take(-1, axis=axis)
            sel = (l0 > 0) & (l1 > 0)
            e = np.unique(np.stack([node(b, l0[sel]), node(b, l1[sel])], axis=1), axis=0)
            seam_joins += int(np.sum(e[:, 0] != e[:, 1]))
            edges.append(e)
    fold_joins = 0
    if fold_ok is not None and len(fold_pairs):
        fold_ok = np.asarray(fold_ok, dtype=bool)
        if fold_ok.shape[:-1] != shape or fold_ok.shape[-1] != len(fold_pairs):
            raise InvalidParameter(
                "fold_ok", fold_ok.shape, f"shape {(*shape, len(fold_pairs))} matching fold_pairs"
            )
        for k, pairs in enumerate(fold_pairs):
            edge_cells = _next_to_violation(np.ascontiguousarray(fold_ok[..., k]), closed)
            shared_labels: dict[int, NDArray[np.int32]] = {}
            for b0, b1 in pairs:
                if which[b0] == which[b1]:  # same mask and labels: join sheet l of b0 to l of b1
                    d = which[b0]
                    if d not in shared_labels:
                        shared_labels[d] = np.unique(labels_of[d][edge_cells & masks[d]])
                    l0 = l1 = shared_labels[d]
                else:
                    sel = edge_cells & masks[which[b0]] & masks[which[b1]]
                    l0, l1 = labels_of[which[b0]][sel], labels_of[which[b1]][sel]
                e = np.unique(np.stack([node(b0, l0), node(b1, l1)], axis=1), axis=0)
                fold_joins += int(e.shape[0])
                edges.append(e)
    junction_joins = 0
    for location, groups in junctions:
        cells = _cells_near(np.asarray(location, dtype=float), shape, closed, junction_radius)
        for group in groups:
            nodes = np.unique(
                np.concatenate(
                    [node(b, labels_of[which[b]][cells][masks[which[b]][cells]]) for b in group]
                )
            )
            if nodes.size > 1:
                edges.append(np.stack([nodes[:-1], nodes[1:]], axis=1))
                junction_joins += nodes.size - 1
    e = np.concatenate(edges) if edges else np.zeros((0, 2), dtype=np.int64)
    adj = sparse.coo_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n_nodes, n_nodes))
    _, comp = connected_components(adj, directed=False)
    n_comp = int(comp.max()) + 1 if n_nodes else 0
    sizes = np.bincount(comp, weights=node_size, minlength=n_comp).astype(np.int64)
    first = np.full(n_comp, n_nodes, dtype=np.int64)
    np.minimum.at(first, comp, np.arange(n_nodes))
    final = _order_by_size(sizes, first, min_points)[comp] if n_nodes else comp

    # Point labels in the sweep's order (cells in C order, branches within a cell).
    flat_labels = [lab.reshape(-1) for lab in labels_of]
    cells = flat.shape[0]
    total = int(sum(int(counts_of[which[b]].sum()) for b in range(nb)))
    out = np.empty(total, dtype=np.int64)
    p = 0
    if shared:  # one mask: labels of a cell's branches are a row of a small table
        table = final.reshape(nb, -1).T.copy() if n_nodes else np.zeros((0, nb), np.int64)
        mask_flat = masks[0].reshape(-1)
        for c0 in range(0, cells, chunk_cells):
            lv = flat_labels[0][c0 : c0 + chunk_cells][mask_flat[c0 : c0 + chunk_cells]]
            k = lv.size * nb
            out[p : p + k] = table[lv - 1].reshape(-1)
            p += k
    else:
        maps = [np.concatenate([[-1], final[base[b] : base[b + 1]]]) for b in range(nb)]
        for c0 in range(0, cells, chunk_cells):
            c1 = min(c0 + chunk_cells, cells)
            v = flat[c0:c1]
            block = np.stack([maps[b][flat_labels[which[b]][c0:c1]] for b in range(nb)], axis=1)
            k = int(v.sum())
            out[p : p + k] = block[v]
            p += k
    kept = sizes >= min_points
    return GridComponents(
        labels=out,
        sizes=sorted((int(s) for s in sizes[kept]), reverse=True),
        sheets=n_nodes,
        seam_joins=seam_joins,
        fold_joins=fold_joins,
        junction_joins=junction_joins,
        noise_components=int(np.sum(~kept)),
        noise_points=int(sizes[~kept].sum()),
    )
