"""Self-motion paths: continuous motions on one component of a manifold set.

A path follows neighbours on one component of a :class:`~smm_pin.manifold.ManifoldSet`
— the result's own graph when it stores one (the atlas's chart adjacency, the
sweep's grid), otherwise a k-nearest-neighbour graph built with
:class:`~smm_pin.components.neighbors.WrappedKDTree` — along the shortest route in joint
space (Dijkstra, wrap-around distances), then densified: every edge is split
by bisection, each new configuration re-projected onto the manifold with
:func:`smm_pin.kinematics.newton.project`, until consecutive configurations are at most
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

from ..atlas.collide import CollisionGuard
from ..collision.record import record_collisions
from ..components.neighbors import WrappedKDTree
from ..exceptions import InvalidParameter, PathNotFound
from ..kinematics.newton import project
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from ..validation import check_int, check_memory
from .graph import DEFAULT_STEP, KNN_BYTES_PER_EDGE, PathGraph, densify, result_edges
from .turns import turn_joint_choices, turning_loop

__all__ = ["DEFAULT_STEP", "MAX_FRAMES", "MIN_NEIGHBORS", "SNAP_DISTANCE", "self_motion_path"]

#: Most frames a path may have (each is a Newton projection, ≈ 50 µs: about a minute).
MAX_FRAMES = 1_000_000
#: A start or goal must project onto the manifold within this distance [rad].
SNAP_DISTANCE = 0.5
#: Fewest neighbours of the k-NN graph: a 1-NN graph has no cycle, so no loop.
MIN_NEIGHBORS = 2


class _Builder:
    """Routes on a graph, densified edge by edge; failing edges are removed."""

    def __init__(self, task: Task, graph: PathGraph, step: float, tol: float, max_repairs: int):
        self.task = task
        self.graph = graph
        self.step = step
        self.tol = tol
        self.max_repairs = max_repairs
        self.max_frames = MAX_FRAMES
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
        """Refuse a route that would take more than ``max_frames`` frames at ``step``."""
        pts = self.graph.points[nodes]
        length = float(np.sum(self.task.robot.distance(pts[1:], pts[:-1])))
        most = self.max_frames
        if length / self.step > most:
            raise InvalidParameter(
                "step",
                self.step,
                f"≥ {length / most:.3g} [rad] for this route of {length:.3g} rad "
                f"(at most {most:,} frames, each projected onto the manifold)",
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
    max_frames: int = MAX_FRAMES,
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
        max_frames: refuse a route of more frames than this at ``step`` (default
            :data:`MAX_FRAMES`; ``smm animate`` passes its page budget).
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
    # a 1-NN graph has no cycles: every "loop" on it is an edge walked there and back
    neighbors = check_int("neighbors", neighbors, low=MIN_NEIGHBORS)
    for name, v in (
        ("max_points", max_points),
        ("max_repairs", max_repairs),
        ("max_frames", max_frames),
    ):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise InvalidParameter(name, v, "an integer ≥ 1")
    if result.n_components == 0:
        raise InvalidParameter("result", result.method, "a result with at least one component")
    task = task if task is not None else result.load_task()
    robot = task.robot
    turn_joints = turn_joint_choices(robot, turn)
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
        "use fewer neighbors",
        "neighbors",
    )
    if own is not None:
        local = np.full(result.points, -1, dtype=np.int64)
        local[index] = np.arange(index.size)
        e = local[own]
        own = e[(e >= 0).all(axis=1)]
    graph = PathGraph(points, robot.periodic, own, neighbors=neighbors)
    builder = _Builder(task, graph, step, tol, max_repairs)
    builder.max_frames = max_frames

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
            frames, turned = turning_loop(builder, graph, s, turn_joints, component)
            loop_kind = f"full turn of {robot.joint_names[turned[0]]}"
        if head is not None:  # start → s, the loop, s → start
            frames = np.vstack([q_start[None, :], head[:-1], frames, head[-2::-1], q_start[None]])
    frames = robot.wrap(frames)
    gaps = robot.distance(frames[1:], frames[:-1]) if len(frames) > 1 else np.zeros(0)
    errors = task.errors(frames)
    if np.any(errors > 10 * tol) or np.any(gaps > step * (1 + 1e-9)):
        raise PathNotFound("a densified frame broke the tolerance")  # pragma: no cover
    arc = np.concatenate([[0.0], np.cumsum(gaps)])
    if q_goal is None and not arc[-1] > 0:  # a loop that goes nowhere is no self-motion
        raise PathNotFound(
            f"the loop found has length 0 over {len(frames)} frames (duplicate points); "
            "use more neighbors or another component"
        )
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
