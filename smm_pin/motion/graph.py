"""The graph a self-motion path runs on, and densification of its edges on the manifold.

:class:`PathGraph` is the neighbour graph over a result's points — the result's
own graph when it stores one (:func:`result_edges`: the atlas's chart adjacency,
the sweep's grid), otherwise k nearest neighbours with wrap-around distances —
with shortest routes by Dijkstra. :func:`densify` turns one edge into
configurations on the manifold at most ``step`` apart, by bisection and Newton
projection. :mod:`smm_pin.motion.path` builds paths and loops from both.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix, csr_matrix, diags
from scipy.sparse.csgraph import dijkstra

from ..atlas.collide import CollisionGuard
from ..components.neighbors import WrappedKDTree
from ..exceptions import InvalidParameter
from ..kinematics.angles import wrapped_delta
from ..kinematics.newton import project
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet

__all__ = [
    "DEFAULT_STEP",
    "EDGE_ARRAYS",
    "KNN_BYTES_PER_EDGE",
    "PathGraph",
    "densify",
    "result_edges",
]

#: Default bound on the joint-space distance between consecutive frames [rad].
DEFAULT_STEP = 0.05
#: Memory per edge of the k-nearest-neighbour graph [bytes] (query distances and
#: indices, both directions of the sparse matrix).
KNN_BYTES_PER_EDGE = 48

#: Names under which methods store a neighbour edge list (E, 2) of indices into ``q``.
EDGE_ARRAYS = ("edges", "chart_edges", "adjacency", "grid_edges")

_SHRINK = 0.75  # a bisection half must be shorter than this fraction of its parent


class PathGraph:
    """Undirected neighbour graph over configurations, weighted by joint-space distance.

    Args:
        points: configurations, shape (P, n) [rad / m].
        periodic: mask of shape (n,), True for coordinates on the circle.
        edges: index pairs (E, 2) into ``points``; None builds a k-NN graph.
        neighbors: k of the k-NN graph.
        max_edge: k-NN edges longer than this are dropped [rad]; None picks
            4 × the median distance to the k-th neighbour.

    Attributes:
        points: the configurations (P, n).
        matrix: symmetric CSR matrix of edge lengths [rad] (P, P).
        source: ``"knn"`` or ``"result"``.
    """

    def __init__(
        self,
        points: ArrayLike,
        periodic: ArrayLike,
        edges: ArrayLike | None = None,
        *,
        neighbors: int = 10,
        max_edge: float | None = None,
    ) -> None:
        self.points = np.asarray(points, dtype=float)
        self.periodic = np.asarray(periodic, dtype=bool)
        if self.points.ndim != 2 or self.points.shape[0] == 0:
            raise InvalidParameter("path graph points", self.points.shape, "a non-empty (P, n)")
        if isinstance(neighbors, bool) or not isinstance(neighbors, int) or neighbors < 1:
            raise InvalidParameter("neighbors", neighbors, "an integer ≥ 1")
        if max_edge is not None and not (math.isfinite(max_edge) and max_edge > 0):
            raise InvalidParameter("max_edge", max_edge, "a finite number > 0 [rad] or None")
        self.tree = WrappedKDTree(self.points, self.periodic)
        p = self.points.shape[0]
        if edges is None:
            self.source = "knn"
            i, j = self._knn_edges(neighbors, max_edge)
        else:
            self.source = "result"
            e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
            if e.size and (e.min() < 0 or e.max() >= p):
                raise InvalidParameter("graph edge index", int(e.max()), f"in [0, {p})")
            i, j = e[:, 0], e[:, 1]
            keep = i != j
            i, j = i[keep], j[keep]
        self.matrix = self._matrix(i, j)

    def _knn_edges(self, k: int, max_edge: float | None) -> tuple[NDArray, NDArray]:
        p = self.points.shape[0]
        k = min(k, p - 1)
        if k < 1:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        dist, idx = self.tree.query(self.points, k=k + 1)
        dist, idx = dist[:, 1:], idx[:, 1:]
        if max_edge is None:
            max_edge = 4.0 * float(np.median(dist[:, -1]))
        rows = np.repeat(np.arange(p), k)
        cols = idx.reshape(-1)
        keep = (dist.reshape(-1) <= max_edge) & (cols < p) & (cols != rows)
        return rows[keep], cols[keep]

    def _matrix(self, i: NDArray, j: NDArray) -> csr_matrix:
        p = self.points.shape[0]
        w = np.linalg.norm(wrapped_delta(self.points[i], self.points[j], self.periodic), axis=1)
        w = np.maximum(w, 1e-12)  # csgraph reads explicit zeros as "no edge"
        m = coo_matrix((w, (i, j)), shape=(p, p)).tocsr()
        m = m.maximum(m.T)
        m.eliminate_zeros()
        return m.tocsr()

    @property
    def n_edges(self) -> int:
        """Number of undirected edges."""
        return int(self.matrix.nnz // 2)

    def add_edges(self, other: PathGraph) -> None:
        """Merge the edges of another graph over the same points."""
        self.matrix = self.matrix.maximum(other.matrix).tocsr()
        self.source = f"{self.source}+{other.source}"

    def remove_edge(self, a: int, b: int) -> None:
        """Delete edge (a, b) in both directions."""
        m = self.matrix.tolil()
        m[a, b] = 0
        m[b, a] = 0
        self.matrix = m.tocsr()
        self.matrix.eliminate_zeros()

    def nearest(self, q: ArrayLike, k: int = 1) -> tuple[NDArray, NDArray]:
        """Distances and indices of the ``k`` nodes nearest to ``q`` (n,)."""
        d, i = self.tree.query(np.asarray(q, dtype=float)[None, :], k=min(k, len(self.points)))
        return np.atleast_1d(d[0]), np.atleast_1d(i[0])

    def distances(
        self, source: int, banned: NDArray[np.bool_] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
        """Graph distances [rad] and predecessors from ``source``, avoiding ``banned`` nodes."""
        m = self.matrix
        if banned is not None and banned.any():
            keep = (~banned).astype(float)
            keep[source] = 1.0
            d = diags(keep)
            m = (d @ m @ d).tocsr()
            m.eliminate_zeros()
        dist, pred = dijkstra(m, directed=False, indices=source, return_predecessors=True)
        return dist, pred

    def route(
        self, source: int, target: int, banned: NDArray[np.bool_] | None = None
    ) -> list[int] | None:
        """Shortest node sequence from ``source`` to ``target``, or None when unreachable."""
        if source == target:
            return [source]
        if banned is not None:
            banned = banned.copy()
            banned[[source, target]] = False
        dist, pred = self.distances(source, banned)
        if not np.isfinite(dist[target]):
            return None
        nodes = [target]
        while nodes[-1] != source:
            nodes.append(int(pred[nodes[-1]]))
        return nodes[::-1]


def densify(
    task: Task,
    a: ArrayLike,
    b: ArrayLike,
    *,
    step: float = DEFAULT_STEP,
    tol: float = 1e-12,
    blocked: list[NDArray[np.float64]] | None = None,
) -> NDArray[np.float64] | None:
    """Configurations on the manifold from ``a`` to ``b``, consecutive ones ≤ ``step`` apart.

    The segment is bisected: the wrap-around midpoint is projected onto the
    manifold (:func:`smm_pin.kinematics.newton.project`) and each half refined until it is
    at most ``step`` long. A half that does not shrink below 3/4 of its parent
    (the projection jumped elsewhere), a projection that fails, a
    configuration outside the joint limits, or one in collision (when the
    robot has a collision model) ends the attempt.

    Args:
        task: the task whose manifold ``a`` and ``b`` lie on.
        a: start configuration (n,), on the manifold.
        b: end configuration (n,), on the manifold.
        step: largest joint-space distance between consecutive frames [rad].
        tol: projection tolerance ‖f‖ [m / rad].
        blocked: a list that receives the frame in collision that ended the
            attempt (nothing is added for other failures).

    Returns:
        Frames (F, n) after ``a`` up to and including ``b``, or None on failure.
    """
    robot = task.robot
    guard = CollisionGuard(robot)
    out: list[NDArray[np.float64]] = []
    stack = [(np.asarray(a, dtype=float), np.asarray(b, dtype=float))]
    while stack:
        qa, qb = stack.pop()
        gap = float(robot.distance(qa, qb))
        if gap <= step:
            out.append(qb)
            continue
        mid = robot.wrap(qa + 0.5 * wrapped_delta(qb, qa, robot.periodic))
        p = project(task, mid, tol=tol, max_distance=gap)
        if not p.converged or not bool(robot.within_limits(p.q)):
            return None
        if robot.distance(qa, p.q) > _SHRINK * gap or robot.distance(p.q, qb) > _SHRINK * gap:
            return None
        if not guard.free(p.q):
            if blocked is not None:
                blocked.append(p.q)
            return None
        stack.append((p.q, qb))  # processed after the first half
        stack.append((qa, p.q))
    return np.array(out).reshape(-1, robot.nq)


def result_edges(result: ManifoldSet) -> NDArray[np.int64] | None:
    """The neighbour edge list (E, 2) a method stored with its result, if any."""
    for key in EDGE_ARRAYS:
        arr = result.arrays.get(key)
        if arr is not None and arr.ndim == 2 and arr.shape[1] == 2 and arr.dtype.kind in "iu":
            return np.asarray(arr, dtype=np.int64)
    return None
