"""Gaps of the analytic (ssik) sweep: branch ends between grid values, and links through limits.

Helpers of :class:`smm_pin.sweep.ssik.plugin.SsikPlugin`'s per-task plugin (passed
as ``plugin``):

- :func:`gap_points` (``refine=True``, pose task): points that close the gaps
  a q7 step leaves along a branch — near singularities, and at the ends of a
  branch's valid runs (joint limits, domain ends), found by bisection;
- :func:`fold_points`: the folds of a pose, where two branch slots meet;
- :func:`cut_limit_crossings`: grid links along which a bounded joint turns
  through its limits are cut (the caller drops both cells).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi

__all__ = [
    "BISECTIONS",
    "FOLD_TOL",
    "LINK_SAMPLES",
    "boundaries",
    "cut_limit_crossings",
    "eval_slots",
    "fold_points",
    "gap_points",
    "link_paths",
]

#: Bisection steps to a branch's end between two grid values (the gap shrinks by 2^-24).
BISECTIONS = 24
#: Samples checked along a grid link on which a bounded joint turns by more than π.
LINK_SAMPLES = 6
#: Rib points per gap end (and per fold side) at most.
MAX_RIB = 64
#: Branch slots (3 sign bits of a chart label).
N_SLOTS = 8
#: Two branch slots meet at a fold when their configurations there are this close [rad].
FOLD_TOL = 1e-3


def cut_limit_crossings(
    plugin, q: NDArray[np.float64], valid: NDArray[np.bool_], axes
) -> NDArray[np.bool_]:
    """The cells of the grid links along which a bounded joint leaves its limits.

    Two neighbouring cells can both be inside the limits while the branch
    between them is not: near a singularity a joint can turn by more than
    π in one grid step. Where a bounded joint (range < 2π) differs by more
    than π between two neighbouring valid cells of a slot, the link is
    checked at :data:`LINK_SAMPLES` values between them (all links at once,
    one ssik call per spin value): when a sample is missing or outside the
    limits, or still more than π from its neighbour, the cells must not be
    joined (they lie within one grid step of a limit crossing). Links between
    chunks of rows are not checked (one chunk holds ``chunk_cells`` cells).

    Returns:
        Shape of ``valid``: True at both cells (and the slot) of every cut link.
    """
    bounded = ~plugin.robot.periodic
    cut = np.zeros_like(valid)
    if not bounded.any():
        return cut
    links = []  # (cell index (r,), next cell index (r,), slot)
    for axis in range(valid.ndim - 1):
        n = valid.shape[axis]
        if n < 2:
            continue
        a = (slice(None),) * axis + (slice(0, n - 1),)
        b = (slice(None),) * axis + (slice(1, n),)
        jump = np.abs(q[a][..., bounded] - q[b][..., bounded]).max(axis=-1) > math.pi
        idx = np.argwhere(jump & valid[a] & valid[b])
        if idx.size:
            nxt = idx[:, :-1].copy()
            nxt[:, axis] += 1
            links.append(np.concatenate([idx[:, :-1], nxt, idx[:, -1:]], axis=1))
    if not links:
        return cut
    e = np.concatenate(links)
    r = valid.ndim - 1
    cell, nxt, slot = e[:, :r], e[:, r : 2 * r], e[:, -1]
    start = np.stack([np.asarray(ax)[cell[:, k]] for k, ax in enumerate(axes)], axis=1)
    end = np.stack([np.asarray(ax)[nxt[:, k]] for k, ax in enumerate(axes)], axis=1)
    u = np.linspace(0.0, 1.0, LINK_SAMPLES + 2)[1:-1]
    params = start[:, None, :] + u[None, :, None] * (end - start)[:, None, :]
    path = link_paths(plugin, params.reshape(-1, r), np.repeat(slot, u.size))
    path = np.concatenate(
        [
            q[(*cell.T, slot)][:, None, :],
            path.reshape(slot.size, u.size, -1),
            q[(*nxt.T, slot)][:, None, :],
        ],
        axis=1,
    )
    ok = plugin._accept(path.reshape(-1, 1, path.shape[-1]))[:, 0].reshape(slot.size, -1)
    ok = ok.all(axis=1) & (np.abs(np.diff(path[..., bounded], axis=1)).max(axis=(1, 2)) <= math.pi)
    bad = ~ok
    cut[(*cell[bad].T, slot[bad])] = True
    cut[(*nxt[bad].T, slot[bad])] = True
    plugin.cut_cells += int(cut.sum())
    return cut


def link_paths(plugin, params: NDArray[np.float64], slots: NDArray[np.intp]) -> NDArray[np.float64]:
    """Slot ``slots[i]`` at grid parameters ``params[i]`` ((t,) or (spin, t)): shape (M, 7).

    One ssik call per distinct spin value (the pose changes with it).
    """
    out = np.full((params.shape[0], 7), np.nan)
    spins = params[:, 0] if params.shape[1] == 2 else np.zeros(params.shape[0])
    for spin in np.unique(spins):
        rows = np.flatnonzero(spins == spin)
        manifold = plugin.arm.charts(plugin.pose(float(spin)))
        q = plugin._evaluate(manifold, params[rows, -1])
        out[rows] = q[np.arange(rows.size), slots[rows]]
    return out


def gap_points(plugin, grid, spacing: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Pose task: close the gaps the q7 grid leaves along each branch.

    Near a singularity (the Panda's q2 = 0, where q1 and q3 turn fast) one
    grid step of q7 moves the arm far, and where a branch leaves the joint
    box or its domain between two grid values the last grid point can be
    far from the boundary. Per branch slot: between consecutive valid grid
    values more than ``spacing`` apart, points evenly spaced in q7; at each
    end of a valid run, the boundary is found by bisection (all ends at
    once) and a rib ``t_b + (t_j − t_b) u²`` fills the gap. Points join
    their grid neighbour's component; nothing is added between two runs.
    """
    empty = np.zeros((0, 7)), np.zeros(0, dtype=np.int64)
    if plugin.task.kind != "pose" or grid.q.shape[0] == 0:
        return empty
    t = np.asarray(grid.axes[0], dtype=float)
    valid = grid.valid.reshape(t.size, N_SLOTS)
    per_cell = valid.sum(axis=1)
    start = np.cumsum(per_cell) - per_cell
    rank = np.cumsum(valid, axis=1) - valid  # valid slots before b in its cell
    manifold = plugin.arm.charts(plugin.pose())
    fill_slot, fill_t, fill_parent = [], [], []
    ends = []  # (slot, t inside, t outside, parent point)
    for slot in range(N_SLOTS):
        cells = np.flatnonzero(valid[:, slot])
        if cells.size == 0:
            continue
        index = start[cells] + rank[cells, slot]
        gaps = plugin.robot.distance(grid.q[index[1:]], grid.q[index[:-1]])
        for k in np.flatnonzero((np.diff(cells) == 1) & (gaps > spacing)):
            m = min(4 * MAX_RIB, math.ceil(gaps[k] / spacing))
            values = np.linspace(t[cells[k]], t[cells[k + 1]], m + 1)[1:-1]
            fill_slot.append(np.full(values.size, slot))
            fill_t.append(values)
            fill_parent.append(np.full(values.size, index[k]))
        for k, cell in enumerate(cells):
            for other in (cell - 1, cell + 1):
                if 0 <= other < t.size and not valid[other, slot]:
                    ends.append((slot, t[cell], t[other], index[k]))
    if ends:
        e = np.array(ends)
        slots, t_in, parent = e[:, 0].astype(int), e[:, 1], e[:, 3].astype(np.int64)
        edge = boundaries(plugin, manifold, slots, t_in, e[:, 2])
        q_edge = eval_slots(plugin, manifold, slots, edge)
        ok = plugin._accept(q_edge[:, None, :])[:, 0]
        gap = np.where(ok, plugin.robot.distance(grid.q[parent], q_edge), 0.0)
        count = np.clip(np.ceil(2 * gap / spacing).astype(int), 0, MAX_RIB)
        for i in np.flatnonzero(count > 1):
            u = np.linspace(0.0, 1.0, count[i] + 1)[:-1] ** 2
            fill_slot.append(np.full(u.size, slots[i]))
            fill_t.append(edge[i] + (t_in[i] - edge[i]) * u)
            fill_parent.append(np.full(u.size, parent[i]))
    if not fill_t:
        return empty
    slots = np.concatenate(fill_slot).astype(int)
    q = eval_slots(plugin, manifold, slots, np.concatenate(fill_t))
    ok = plugin._accept(q[:, None, :])[:, 0]
    return q[ok], np.concatenate(fill_parent).astype(np.int64)[ok]


def eval_slots(plugin, manifold, slots, t) -> NDArray[np.float64]:
    """Slot ``slots[i]`` at ``t[i]``: shape (M, 7), NaN where it has no point."""
    q = np.full((t.size, 7), np.nan)
    for label in manifold.labels():
        rows = np.flatnonzero((slots == plugin._slot(label)) & np.isnan(q[:, 0]))
        if rows.size:
            q[rows] = np.asarray(manifold.by_label(label).q(t[rows]), float).reshape(-1, 7)
    return q


def boundaries(plugin, manifold, slots, inside, outside) -> NDArray[np.float64]:
    """Per row, the last t from ``inside`` towards ``outside`` where the slot is valid."""
    lo, hi = inside.astype(float), outside.astype(float)
    for _ in range(BISECTIONS):  # validity here: a point exists and is inside the limits
        mid = 0.5 * (lo + hi)
        q = eval_slots(plugin, manifold, slots, mid)
        ok = ~np.isnan(q).any(axis=1)
        if plugin.within is not None and ok.any():
            sub = wrap_to_pi(q[ok])
            ok[np.flatnonzero(ok)] = plugin.within(sub)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return lo


def fold_points(plugin, manifold, row: tuple[float, ...]) -> list:
    """Fold points of one pose: ``(params, ((b, c),))`` where slots b and c meet.

    Args:
        plugin: the bound ssik plugin.
        manifold: ssik's charts at the pose.
        row: the spin value of the pose (axis task), or ``()``.
    """
    t, closed = plugin.t_axis(2)
    lo, hi = float(t[0]), float(t[-1])
    ends: dict[float, dict[int, NDArray[np.float64]]] = {}
    exact: dict[float, float] = {}
    for label in manifold.labels():
        chart = manifold.by_label(label)
        e = np.array([v for ab in chart.domain for v in ab], dtype=float)
        inward = np.tile([1.0, -1.0], e.size // 2)
        keep = (e > lo + 1e-9) & (e < hi - 1e-9)
        if closed:  # a full circle of t: ±π is no end
            keep &= np.abs(np.abs(e) - math.pi) > 1e-9
        e, inward = e[keep], inward[keep]
        if e.size == 0:
            continue
        q = np.full((e.size, 7), np.nan)
        for delta in (0.0, 1e-12, 1e-10):  # the end itself may evaluate NaN
            todo = np.flatnonzero(np.isnan(q[:, 0]))
            if todo.size == 0:
                break
            v = np.asarray(chart.q(e[todo] + inward[todo] * delta), dtype=float)
            q[todo] = v.reshape(todo.size, 7)
        slot = plugin._slot(label)
        for ei, qi in zip(e, q, strict=True):
            if not np.isnan(qi).any():
                ends.setdefault(round(float(ei), 8), {})[slot] = qi
                exact.setdefault(round(float(ei), 8), float(ei))  # on the pose axis
    out = []
    for e, found in sorted(ends.items()):
        if len(found) < 2:
            continue
        qe = np.full((N_SLOTS, 7), np.nan)
        for slot, q in found.items():
            qe[slot] = q
        have = ~np.isnan(qe).any(axis=1)
        qe[have] = wrap_to_pi(qe[have])
        inside = have.copy()
        if plugin.within is not None:
            sub = qe[have]
            inside[have] = plugin.within(sub)
            qe[have] = sub
        slots = sorted(s for s in found if inside[s])
        groups = tuple(
            (b, c)
            for i, b in enumerate(slots)
            for c in slots[i + 1 :]
            if np.abs(wrap_to_pi(qe[b] - qe[c])).max() < FOLD_TOL
        )
        if groups:
            out.append((np.array([*row, exact[e]]), groups))
    return out
