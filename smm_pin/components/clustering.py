"""Clustering point clouds into disjoint self-motion manifolds, with angle wrap-around.

Two ways, both giving labels 0, 1, … ordered by component size (largest
first; ties by first point), and −1 for noise:

- :class:`TorusDBSCAN`: scikit-learn's DBSCAN (as in the paper) on a sparse
  radius-neighbour graph built with :class:`~smm_pin.components.neighbors.WrappedKDTree`,
  so distances wrap on periodic coordinates (a manifold crossing ±π is one
  cluster). Quadratic-ish in density, for up to a few million points.
- :func:`grid_components` (defined in :mod:`smm_pin.components.grid_graph`, which does not
  import scikit-learn, re-exported here): the connectivity of the sweep's own grid. Each IK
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

import numpy as np
from numpy.typing import ArrayLike
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from sklearn.base import BaseEstimator, ClusterMixin

from ..exceptions import InvalidParameter
from ..kinematics.angles import wrapped_distance
from ..validation import check_memory
from .grid_graph import GridComponents, grid_components
from .labels import check_min_points, relabel
from .neighbors import WrappedKDTree

__all__ = ["GridComponents", "SKLEARN_MAX_PAIRS", "TorusDBSCAN", "grid_components", "relabel"]

#: ``TorusDBSCAN(algorithm="auto")`` uses scikit-learn up to this many neighbour pairs.
SKLEARN_MAX_PAIRS = 5_000_000


#: Memory per neighbour pair of scikit-learn's precomputed graph [bytes] (pair indices,
#: distances, both directions, CSR arrays) and of a block of the blocked algorithm.
_PAIR_BYTES, _BLOCK_PAIR_BYTES = 100, 48


def _check_pair_memory(tree: WrappedKDTree, mapped: np.ndarray, eps: float, algorithm: str):
    """Refuse an ``eps`` whose neighbour pairs would not fit the memory budget.

    The mean neighbour count is measured on up to 256 evenly spaced points (a
    radius as large as the data makes every pair a neighbour: P²/2 pairs).
    """
    p = mapped.shape[0]
    sample = mapped[:: max(1, p // 256)]
    mean = float(np.mean(tree.tree.query_ball_point(sample, eps, return_length=True)))
    pairs = mean * p / 2
    if algorithm == "sklearn" or (algorithm == "auto" and pairs <= SKLEARN_MAX_PAIRS):
        need = pairs * _PAIR_BYTES
    else:
        need = min(p, 20_000) * mean * _BLOCK_PAIR_BYTES
    what = f"DBSCAN with eps = {eps:g} (about {pairs:.3g} neighbour pairs)"
    check_memory(what, need, "use a smaller eps", "eps")


class TorusDBSCAN(ClusterMixin, BaseEstimator):
    """DBSCAN with wrap-around distances on periodic coordinates.

    Neighbourhoods come from :class:`~smm_pin.components.neighbors.WrappedKDTree`. Two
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
        min_samples = check_min_points(self.min_samples, "min_samples")
        min_points = check_min_points(self.min_points)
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
        _check_pair_memory(tree, mapped, eps, self.algorithm)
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
