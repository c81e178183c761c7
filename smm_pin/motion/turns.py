"""Self-motions that make a full turn: the shortest graph loop that winds around a joint.

On a shortest-path tree from the start, every graph edge off the tree closes a
loop; its winding around joint j is the wrapped steps of its edges summed over
2π (integers when every edge is shorter than π in each periodic joint). The
shortest loop with a nonzero winding around the requested joint is densified
edge by edge like any route (failing edges are removed and the search redone),
and the densified frames' own winding is checked before it is returned. When no
loop of the component's graph winds around the joint, the component has no such
full turn (:func:`smm_pin.topology.component_topology` reports the same lattice
of turns from its cell complex).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter, PathNotFound
from ..kinematics.angles import wrapped_delta
from .graph import PathGraph

__all__ = ["turn_joint_choices", "turning_loop"]


def turn_joint_choices(robot, turn: int | str | None) -> list[int] | None:
    """The periodic joints a ``turn`` request may use (None: no turn requested).

    Args:
        robot: the robot (joint names, periodic flags).
        turn: None, ``"any"``, a joint name or a joint index.

    Raises:
        InvalidParameter: not ``any`` and not a periodic joint of the robot.
    """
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
    elif (
        isinstance(turn, int | np.integer) and not isinstance(turn, bool) and 0 <= turn < len(names)
    ):
        j = int(turn)
    else:
        raise InvalidParameter("turn", turn, valid)
    if j not in periodic:
        raise InvalidParameter("turn", names[j], valid)
    return [j]


def turning_loop(
    builder, graph: PathGraph, s: int, joints: list[int], component: int
) -> tuple[NDArray[np.float64], tuple[int, list[int]]]:
    """Frames of the shortest graph loop through ``s`` that turns one of ``joints``.

    Args:
        builder: the path builder of :func:`~smm_pin.motion.path.self_motion_path`
            (``node``, ``segment``, ``bad_nodes``, ``repairs``, ``max_repairs``, ``task``).
        graph: the component's neighbour graph.
        s: the start node.
        joints: candidate joints, in order of preference.
        component: the component label (for messages).

    Returns:
        The frames (F, n), first and last the start node, and ``(joint, winding)``:
        the joint turned and the loop's winding vector (integers, one per joint).

    Raises:
        PathNotFound: no loop of the graph winds around any of ``joints``, or the
            repair budget ran out.
    """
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
