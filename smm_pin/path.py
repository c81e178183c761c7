"""Self-motion paths: continuous motions on one component of a manifold set.

A path follows neighbours on one component of a :class:`~smm_pin.manifold.ManifoldSet`
— the result's own graph when it stores one (the atlas's chart adjacency, the
sweep's grid), otherwise a k-nearest-neighbour graph built with
:class:`~smm_pin.neighbors.WrappedKDTree` — along the shortest route in joint
space (Dijkstra, wrap-around distances), then densified: every edge is split
by bisection, each new configuration re-projected onto the manifold with
:func:`smm_pin.newton.project`, until consecutive configurations are at most
``step`` apart (wrap-around Euclidean distance in joint space [rad]). An edge
that cannot be densified (a projection fails, leaves the joint limits, or
lands on another sheet, so that bisection stops shrinking the gaps) is removed
from the graph and the route recomputed; when no route survives,
:class:`~smm_pin.exceptions.PathNotFound` is raised. A path therefore never
contains an off-manifold configuration: every frame satisfies the task to the
projection tolerance (``task.error(q) ≤ 1e-11`` with the default ``tol``).

With a collision model on the robot (``robot.collisions``, e.g. reloaded from
the result file), every graph node and every densified frame — consecutive
frames at most ``step`` apart — must be collision-free too: an edge with a
colliding frame is removed like one that leaves the manifold, a start or goal
in collision is refused (:class:`~smm_pin.exceptions.InvalidParameter`, naming
the closest pair), and when every route crosses a collision
:class:`~smm_pin.exceptions.PathNotFound` says so. The frames' clearance and
closest pair are recorded in the result (``arrays["clearance"]``,
``arrays["closest_pair"]``).

Two kinds of path:

- **between** two configurations (``start`` and ``goal``): each is projected
  onto the manifold and joined to its nearest graph node;
- **loop**: a closed motion through ``start`` (or the component's first point):
  out to the farthest node along one route and back along another one that
  keeps away from the first; when no second route exists (an open arc) the
  loop goes out and back along the same route;
- **full turn** (``turn``): a closed motion through ``start`` (or the
  component's first point) along which a periodic joint makes a full turn: on a
  shortest-path tree from the start, every graph edge off the tree closes a loop
  whose winding around joint j is its edges' wrapped steps summed over 2π; the
  shortest loop with a nonzero winding around the joint is densified (failing
  edges removed, as for routes), and the frames' own winding is checked. When no
  loop of the component's graph winds around the joint (the component has no
  such full turn, see :func:`smm_pin.topology.component_topology`),
  :class:`~smm_pin.exceptions.PathNotFound` says so.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix, csr_matrix, diags
from scipy.sparse.csgraph import dijkstra

from .angles import wrapped_delta
from .atlas.collide import CollisionGuard
from .collision.record import record_collisions
from .exceptions import InvalidParameter, PathNotFound
from .manifold import ManifoldSet
from .neighbors import WrappedKDTree
from .newton import project
from .tasks import Task
from .validation import check_int, check_memory

__all__ = [
    "DEFAULT_STEP",
    "KNN_BYTES_PER_EDGE",
    "MAX_FRAMES",
    "PathGraph",
    "SNAP_DISTANCE",
    "densify",
    "result_edges",
    "self_motion_path",
]

#: Default bound on the joint-space distance between consecutive frames [rad].
DEFAULT_STEP = 0.05
#: Most frames a path may have (each is a Newton projection, ≈ 50 µs: about a minute).
MAX_FRAMES = 1_000_000
#: Memory per edge of the k-nearest-neighbour graph [bytes] (query distances and
#: indices, both directions of the sparse matrix).
KNN_BYTES_PER_EDGE = 48

#: Names under which methods store a neighbour edge list (E, 2) of indices into ``q``.
EDGE_ARRAYS = ("edges", "chart_edges", "adjacency", "grid_edges")

#: A start or goal must project onto the manifold within this distance [rad].
SNAP_DISTANCE = 0.5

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
    manifold (:func:`smm_pin.newton.project`) and each half refined until it is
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


class _Builder:
    """Routes on a graph, densified edge by edge; failing edges are removed."""

    def __init__(self, task: Task, graph: PathGraph, step: float, tol: float, max_repairs: int):
        self.task = task
        self.graph = graph
        self.step = step
        self.tol = tol
        self.max_repairs = max_repairs
        self.repairs = 0
        self.nodes: dict[int, NDArray[np.float64]] = {}
        self.segments: dict[tuple[int, int], NDArray[np.float64]] = {}
        self.bad_nodes = np.zeros(len(graph.points), dtype=bool)
        self.guard = CollisionGuard(task.robot)
        self.blocked: list[NDArray[np.float64]] = []  # frames and nodes found in collision

    def node(self, i: int) -> NDArray[np.float64] | None:
        if i not in self.nodes:
            p = project(self.task, self.graph.points[i], tol=self.tol, max_distance=self.step)
            ok = p.converged and bool(self.task.robot.within_limits(p.q))
            if ok and not self.guard.free(p.q):
                ok = False
                self.blocked.append(p.q)
            self.nodes[i] = p.q if ok else None
            self.bad_nodes[i] = not ok
        return self.nodes[i]

    def segment(self, a: int, b: int) -> NDArray[np.float64] | None:
        if (b, a) in self.segments:
            rev = self.segments[(b, a)]
            if rev is None:
                return None
            # rev runs from b (exclusive) to a (inclusive); a → b is its reverse, then b
            return np.vstack([rev[-2::-1], self.nodes[b][None, :]])
        if (a, b) not in self.segments:
            qa, qb = self.node(a), self.node(b)
            seg = None
            if qa is not None and qb is not None:
                seg = densify(self.task, qa, qb, step=self.step, tol=self.tol, blocked=self.blocked)
            self.segments[(a, b)] = seg
        return self.segments[(a, b)]

    def route(
        self, s: int, t: int, banned: NDArray[np.bool_] | None = None
    ) -> tuple[list[int], NDArray[np.float64]] | None:
        """Node route and its frames (from s inclusive to t inclusive), or None."""
        while True:
            ban = self.bad_nodes.copy() if banned is None else (banned | self.bad_nodes)
            nodes = self.graph.route(s, t, ban)
            if nodes is None or self.node(s) is None or self.node(t) is None:
                return None
            self._check_frames(nodes)
            frames = [self.nodes[s][None, :]]
            failed = None
            for a, b in itertools.pairwise(nodes):
                seg = self.segment(a, b)
                if seg is None:
                    failed = (a, b)
                    break
                frames.append(seg)
            if failed is None:
                return nodes, np.vstack(frames)
            self.repairs += 1
            if self.repairs > self.max_repairs:
                raise PathNotFound(
                    f"{self.max_repairs} graph edges failed to densify on the manifold "
                    f"(last between nodes {failed[0]} and {failed[1]}){self.collision_note()}"
                )
            if self.bad_nodes[failed[0]] or self.bad_nodes[failed[1]]:
                continue
            self.graph.remove_edge(*failed)

    def collision_note(self) -> str:
        """``; N frames … in collision (closest pair a–b)`` when collisions blocked the path."""
        if not self.blocked:
            return ""
        pair, dist = self.guard.closest(self.blocked[-1])
        return (
            f"; {len(self.blocked)} nodes or frames at {self.step:g} rad steps were in "
            f"collision (last: closest pair {pair[0]}–{pair[1]}, distance {dist:.3g} m)"
        )

    def _check_frames(self, nodes: list[int]) -> None:
        """Refuse a route that would take more than :data:`MAX_FRAMES` frames at ``step``."""
        pts = self.graph.points[nodes]
        length = float(np.sum(self.task.robot.distance(pts[1:], pts[:-1])))
        if length / self.step > MAX_FRAMES:
            raise InvalidParameter(
                "step",
                self.step,
                f"≥ {length / MAX_FRAMES:.3g} [rad] for this route of {length:.3g} rad "
                f"(at most {MAX_FRAMES:,} frames, each projected onto the manifold)",
            )


def _as_config(value: ArrayLike | None, n: int, name: str) -> NDArray[np.float64] | None:
    if value is None:
        return None
    try:
        q = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidParameter(name, value, f"{n} joint values [rad / m]") from err
    if q.shape != (n,) or not np.all(np.isfinite(q)):
        raise InvalidParameter(name, _plain(value), f"{n} finite joint values [rad / m]")
    return q


def _plain(value: object) -> object:
    try:
        return [float(v) for v in np.asarray(value, dtype=float).reshape(-1)]
    except (TypeError, ValueError):
        return value


def _on_manifold(task: Task, q: NDArray[np.float64], name: str, tol: float) -> NDArray:
    p = project(task, q, tol=tol, max_iter=100, max_step=0.25, max_distance=SNAP_DISTANCE)
    if not p.converged or not bool(task.robot.within_limits(p.q)):
        raise InvalidParameter(
            name,
            [round(float(v), 6) for v in q],
            f"a configuration within {SNAP_DISTANCE} rad of the manifold (Newton projection "
            f"failed: task error {p.error:.3g} after moving {p.distance:.3g} rad)",
        )
    guard = CollisionGuard(task.robot)
    if not guard.free(p.q):
        raise InvalidParameter(
            name,
            [round(float(v), 6) for v in q],
            f"a collision-free configuration (its projection onto the manifold is "
            f"{guard.describe(p.q)})",
        )
    return p.q


def _nearest_label(result: ManifoldSet, periodic: NDArray, q: NDArray) -> int:
    labelled = result.component >= 0
    tree = WrappedKDTree(result.q[labelled], periodic)
    _, i = tree.query(q[None, :])
    return int(result.component[labelled][int(i[0])])


def self_motion_path(
    result: ManifoldSet,
    *,
    component: int | None = None,
    start: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    step: float = DEFAULT_STEP,
    neighbors: int = 10,
    max_points: int = 200_000,
    max_repairs: int = 200,
    tol: float = 1e-12,
    task: Task | None = None,
    seed: int = 0,
    turn: int | str | None = None,
) -> ManifoldSet:
    """A continuous self-motion on one component of a manifold set.

    With ``start`` and ``goal``: the shortest path between them. Otherwise a
    closed loop through ``start`` (or the component's first point).

    Args:
        result: the manifold set (any method's result).
        component: component label; None takes the component nearest ``start``
            when given, else the largest component.
        start: start configuration (n,) [rad / m]; projected onto the manifold
            (it must lie within :data:`SNAP_DISTANCE` of it).
        goal: goal configuration (n,); needs ``start``.
        step: largest joint-space distance between consecutive frames [rad].
        neighbors: k of the k-NN graph (used when the result stores no graph).
        max_points: components with more points are subsampled (seeded) to this
            many graph nodes.
        max_repairs: how many failing graph edges may be removed before giving up.
        tol: Newton projection tolerance ‖f‖ [m / rad].
        task: the task (rebuilt from ``result`` when None).
        seed: seed of the subsampling.
        turn: a closed loop along which this periodic joint (index or name) turns
            a full circle; ``"any"``: the first periodic joint that some loop of the
            component winds around. Not with ``goal``.

    Returns:
        A :class:`ManifoldSet` with ``method="path"``: ``q`` the frames (F, n) in
        order, ``component`` the source component label, ``params`` the inputs,
        ``info`` the figures (frames, length [rad], largest step, graph kind,
        repairs; with ``turn``: ``info["turn"]``, the joint and the loop's winding
        vector in turns), ``arrays["arc_length"]`` the cumulative length per frame [rad].

    Raises:
        InvalidParameter: bad parameters, an unknown component, or start/goal
            configurations that are off the manifold or on another component.
        PathNotFound: no densifiable route on the component; with ``turn``, no
            loop of the component winds around the joint.
    """
    t0 = time.perf_counter()
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise InvalidParameter("step", step, "a finite number > 0 [rad]")
    neighbors = check_int("neighbors", neighbors)
    for name, v in (("max_points", max_points), ("max_repairs", max_repairs)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InvalidParameter(name, v, "an integer ≥ 1")
    if result.n_components == 0:
        raise InvalidParameter("result", result.method, "a result with at least one component")
    task = task if task is not None else result.load_task()
    robot = task.robot
    turn_joints = _turn_joints(robot, turn)
    if turn is not None and goal is not None:
        raise InvalidParameter("turn", turn, "a loop: not given together with a goal")
    q_start = _as_config(start, robot.nq, "start")
    q_goal = _as_config(goal, robot.nq, "goal")
    if q_goal is not None and q_start is None:
        raise InvalidParameter("goal", _plain(goal), "given together with a start")
    if q_start is not None:
        q_start = _on_manifold(task, q_start, "start", tol)
    if q_goal is not None:
        q_goal = _on_manifold(task, q_goal, "goal", tol)
    if component is None:
        if q_start is not None:
            component = _nearest_label(result, robot.periodic, q_start)
        else:
            component = result.labels[int(np.argmax(result.component_sizes))]
    if component not in result.labels:
        raise InvalidParameter("component", component, f"one of {result.labels}")
    for name, q in (("start", q_start), ("goal", q_goal)):
        if q is not None and (k := _nearest_label(result, robot.periodic, q)) != component:
            raise InvalidParameter(
                name,
                [round(float(v), 6) for v in q],
                f"a configuration on component {component} (it is nearest component {k})",
            )

    index = np.flatnonzero(result.component == component)
    subsampled = index.size > max_points
    own = None if subsampled else result_edges(result)
    if subsampled:
        rng = np.random.default_rng(seed)
        index = np.sort(rng.choice(index, size=max_points, replace=False))
    points = result.q[index]
    k = min(neighbors, max(points.shape[0] - 1, 1))  # the k-NN graph: query and sparse matrix
    check_memory(
        f"a {neighbors}-nearest-neighbour graph of {points.shape[0]:,} points",
        points.shape[0] * k * KNN_BYTES_PER_EDGE,
        "use fewer --neighbors",
    )
    if own is not None:
        local = np.full(result.points, -1, dtype=np.int64)
        local[index] = np.arange(index.size)
        e = local[own]
        own = e[(e >= 0).all(axis=1)]
    graph = PathGraph(points, robot.periodic, own, neighbors=neighbors)
    builder = _Builder(task, graph, step, tol, max_repairs)

    def attach(q: NDArray[np.float64], reverse: bool) -> tuple[int, NDArray[np.float64]]:
        """Nearest node whose segment to/from ``q`` densifies."""
        _, cand = graph.nearest(q, k=8)
        for i in cand:
            qi = builder.node(int(i))
            if qi is None:
                continue
            ends = (qi, q) if reverse else (q, qi)
            seg = densify(task, *ends, step=step, tol=tol, blocked=builder.blocked)
            if seg is not None:
                return int(i), seg
        raise PathNotFound(
            "the configuration cannot be joined to a neighbouring point" + builder.collision_note()
        )

    def with_fallback(s: int, t: int, banned=None):
        r = builder.route(s, t, banned)
        if r is None and graph.source == "result":
            graph.add_edges(PathGraph(points, robot.periodic, neighbors=neighbors))
            r = builder.route(s, t, banned)
        return r

    kind = "between" if q_goal is not None else "loop"
    loop_kind = None
    turned = None
    if kind == "between":
        s, head = attach(q_start, reverse=False)
        g, tail = attach(q_goal, reverse=True)
        r = with_fallback(s, g)
        if r is None:
            raise PathNotFound(
                f"start and goal are not connected on component {component}"
                + (" without a collision" if builder.blocked else "")
                + builder.collision_note()
            )
        frames = np.vstack([q_start[None, :], head[:-1], r[1], tail])
    else:
        if q_start is not None:
            s, head = attach(q_start, reverse=False)
        else:
            s, head = 0, None
            while builder.node(s) is None:
                s += 1
                if s >= len(points):
                    raise PathNotFound(f"no point of component {component} projects back")
        dist, _ = graph.distances(s, builder.bad_nodes)
        reach = np.isfinite(dist)
        if reach.sum() < 2 and graph.source == "result":
            graph.add_edges(PathGraph(points, robot.periodic, neighbors=neighbors))
            dist, _ = graph.distances(s, builder.bad_nodes)
            reach = np.isfinite(dist)
        if turn_joints is None:
            out, back, loop_kind = _loop(builder, graph, s, np.where(reach, dist, -1.0))
            frames = np.vstack([out, back[1:]])
        else:
            frames, turned = _turning(builder, graph, s, turn_joints, component)
            loop_kind = f"full turn of {robot.joint_names[turned[0]]}"
        if head is not None:  # start → s, the loop, s → start
            frames = np.vstack([q_start[None, :], head[:-1], frames, head[-2::-1], q_start[None]])
    frames = robot.wrap(frames)
    gaps = robot.distance(frames[1:], frames[:-1]) if len(frames) > 1 else np.zeros(0)
    errors = task.errors(frames)
    if np.any(errors > 10 * tol) or np.any(gaps > step * (1 + 1e-9)):
        raise PathNotFound("a densified frame broke the tolerance")  # pragma: no cover
    arc = np.concatenate([[0.0], np.cumsum(gaps)])
    path = ManifoldSet(
        q=frames,
        component=np.full(len(frames), component, dtype=np.int64),
        method="path",
        robot=result.robot,
        task=result.task,
        joint_names=list(result.joint_names),
        params={
            "source_method": result.method,
            "component": int(component),
            "start": None if start is None else [float(v) for v in q_start],
            "goal": None if goal is None else [float(v) for v in q_goal],
            "step": float(step),
            "neighbors": int(neighbors),
        },
        seconds=time.perf_counter() - t0,
        max_residual=float(errors.max()),
        locked_joints=list(result.locked_joints),
        info={
            "kind": kind if loop_kind is None else f"loop ({loop_kind})",
            "frames": len(frames),
            "closed": bool(kind == "loop"),
            "length_rad": float(arc[-1]),
            "max_step_rad": float(gaps.max()) if gaps.size else 0.0,
            "graph": graph.source,
            "graph_nodes": len(points),
            "graph_edges": graph.n_edges,
            "subsampled": bool(subsampled),
            "repairs": int(builder.repairs),
            **(
                {}
                if turned is None
                else {"turn": {"joint": robot.joint_names[turned[0]], "winding": turned[1]}}
            ),
        },
        arrays={"arc_length": arc},
    )
    if builder.guard.active:
        record_collisions(path, robot)
        if np.any(path.arrays["clearance"] <= builder.guard.model.clearance):
            raise PathNotFound("a densified frame is in collision")  # pragma: no cover
    return path


def _turn_joints(robot, turn: int | str | None) -> list[int] | None:
    """The periodic joints a ``turn`` request may use (None: no turn requested)."""
    if turn is None:
        return None
    periodic = [int(j) for j in np.flatnonzero(robot.periodic)]
    names = list(robot.joint_names)
    valid = f"'any' or a periodic joint: {', '.join(names[j] for j in periodic) or 'none'}"
    if turn == "any":
        if not periodic:
            raise InvalidParameter("turn", turn, f"{valid} (this robot has no periodic joint)")
        return periodic
    if isinstance(turn, str) and turn in names:
        j = names.index(turn)
    elif isinstance(turn, int | np.integer) and not isinstance(turn, bool) and 0 <= turn < len(names):
        j = int(turn)
    else:
        raise InvalidParameter("turn", turn, valid)
    if j not in periodic:
        raise InvalidParameter("turn", names[j], valid)
    return [j]


def _turning(
    builder: _Builder, graph: PathGraph, s: int, joints: list[int], component: int
) -> tuple[NDArray, tuple[int, list[int]]]:
    """Frames of the shortest graph loop through ``s`` that turns one of ``joints``."""
    names = builder.task.robot.joint_names
    periodic = graph.periodic
    while True:
        dist, pred = graph.distances(s, builder.bad_nodes)
        reach = np.isfinite(dist)
        parent = np.where(pred >= 0, pred, np.arange(len(pred))).astype(np.int64)
        step = wrapped_delta(graph.points, graph.points[parent], periodic)
        up = parent.copy()
        while np.any(up != up[up]):  # unwrapped coordinates along the tree (pointer doubling)
            step = step + step[up]
            up = up[up]
        unwrapped = graph.points[up] + step
        m = graph.matrix.tocoo()
        a, b = m.row.astype(np.int64), m.col.astype(np.int64)
        off = (a < b) & reach[a] & reach[b] & (parent[a] != b) & (parent[b] != a)
        a, b, length = a[off], b[off], m.data[off]
        d = wrapped_delta(graph.points[b], graph.points[a], periodic)
        w = np.rint((unwrapped[a] + d - unwrapped[b]) / (2 * math.pi)).astype(np.int64)
        for j in joints:
            cand = np.flatnonzero(w[:, j] != 0)
            if cand.size:
                break
        else:
            turnable = ", ".join(names[j] for j in joints)
            raise PathNotFound(
                f"component {component} has no full turn of {turnable}: no loop of its graph "
                "winds around it (every closed self-motion on it returns without a turn)"
            )
        best = cand[np.argmin(dist[a[cand]] + length[cand] + dist[b[cand]])]
        ea, eb = int(a[best]), int(b[best])
        to_a, to_b = [ea], [eb]
        while to_a[-1] != s:
            to_a.append(int(pred[to_a[-1]]))
        while to_b[-1] != s:
            to_b.append(int(pred[to_b[-1]]))
        nodes = to_a[::-1] + to_b
        frames = [builder.node(s)[None, :]] if builder.node(s) is not None else None
        failed = None
        for u, v in itertools.pairwise(nodes):
            seg = builder.segment(u, v) if frames is not None else None
            if seg is None:
                failed = (u, v)
                break
            frames.append(seg)
        if failed is None:
            out = np.vstack(frames)
            total = np.sum(wrapped_delta(out[1:], out[:-1], periodic), axis=0) / (2 * math.pi)
            winding = [int(v) for v in np.rint(total)]
            if np.abs(total - np.rint(total)).max() < 1e-6 and winding[j] != 0:
                return out, (j, winding)
            failed = (ea, eb)  # the densified loop did not keep the turn: drop its closing edge
        builder.repairs += 1
        if builder.repairs > builder.max_repairs:
            raise PathNotFound(
                f"{builder.max_repairs} graph edges failed while closing a full turn of "
                f"{names[j]} on component {component}{builder.collision_note()}"
            )
        if not (builder.bad_nodes[failed[0]] or builder.bad_nodes[failed[1]]):
            graph.remove_edge(*failed)


def _loop(
    builder: _Builder, graph: PathGraph, s: int, dist: NDArray[np.float64]
) -> tuple[NDArray, NDArray, str]:
    """Frames out to the farthest reachable node and back by a second route."""
    order = np.argsort(-dist)
    for f in order[: min(20, len(order))]:
        if dist[f] <= 0:
            break
        r = builder.route(s, int(f))
        if r is None:
            continue
        nodes, out = r
        pts = graph.points[nodes]
        length = float(np.sum(graph.matrix[nodes[:-1], nodes[1:]]))
        for rho in (0.3 * length, 0.1 * length, 0.03 * length):
            banned = _tube(graph, pts, rho)
            back = builder.route(int(f), s, banned)
            if back is not None:
                return out, back[1], "cycle"
        return out, out[::-1], "out-and-back"
    raise PathNotFound("the component has a single usable point")


def _tube(graph: PathGraph, pts: NDArray, rho: float) -> NDArray[np.bool_]:
    """Nodes within ``rho`` of the route's interior, except near its two ends."""
    ends = graph.tree.query_ball_point(pts[[0, -1]], rho)
    near_ends = np.zeros(len(graph.points), dtype=bool)
    for lst in ends:
        near_ends[lst] = True
    banned = np.zeros(len(graph.points), dtype=bool)
    for lst in graph.tree.query_ball_point(pts[1:-1], rho) if len(pts) > 2 else []:
        banned[lst] = True
    return banned & ~near_ends
