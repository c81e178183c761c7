"""The q7 axis of the analytic (ssik) pose sweep: every in-limit piece, however narrow.

A uniform grid of the redundancy coordinate ``t`` misses an in-limit piece of
a branch narrower than one step, and links two grid values of a branch across
a stretch where a joint leaves its limits and comes back. :func:`pose_axis`
builds the axis of a pose sweep so that neither happens (up to the stated
resolution):

1. the uniform grid, every end of every chart domain (and the same ends
   nudged 1e-10 inward: folds, where two slots meet), and a value between
   each two consecutive domain ends (so no step spans a domain gap);
2. **refinement**: a step is halved while some slot's joints move more than
   ``max_step`` across it, or bend more than ``max_step`` away from the
   chord at its midpoint (both wrap-aware); so between two consecutive
   values every joint of every slot moves by at most ``max_step``;
3. **limit crossings**: wherever a bounded joint of a slot goes in or out of
   its limits between two values, the crossing is found by bisection
   (:data:`LIMIT_BISECTIONS` halvings, all crossings at once) and both sides
   of it become values of the axis.

So every maximal run of in-limit values of a slot is one in-limit piece of
its branch, with its two ends within ``max_step`` × 2^-18 of the exact limit crossings
(or at a fold / the q7 limits); two consecutive in-limit values of a slot
are joined on the manifold inside the limits; a piece is missed only when a
joint dips into its limits between two values by less than the chord
tolerance without any sample seeing it (a sliver shallower than ``max_step``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi
from .gaps import eval_slots

__all__ = [
    "LIMIT_BISECTIONS",
    "MAX_HALVINGS",
    "MIN_STEP",
    "PLACE_GAP",
    "in_joint_limits",
    "pose_axis",
]

#: Halvings of a bracket around a limit crossing: a step (joints move ≤ ``max_step``
#: across it) shrinks 2^18-fold, so an end lies ≤ 1e-7 rad (N = 150) from the crossing.
LIMIT_BISECTIONS = 18
#: Refinement stops halving a step after this many levels (steps of 2^-40 of the grid).
MAX_HALVINGS = 40
#: A step narrower than this is not halved again [rad of t]: a joint that still moves
#: more than ``max_step`` across it jumps there (an exact singularity, where the closed
#: form is noise; halving on would double the values per level). A near miss of the
#: shoulder singularity at |q2| = 0.002 needs steps of ≈ 3e-5.
MIN_STEP = 1e-9
#: Unresolved steps closer than this are one place on the axis [rad of t].
PLACE_GAP = 1e-6
#: Domain ends are sampled at the end and this far inside it [rad].
END_NUDGE = 1e-10


def in_joint_limits(robot, q: NDArray[np.float64], skip=()) -> NDArray[np.bool_]:
    """Per joint: inside its limits on some turn (``q``, ``q ± 2π``); NaN is outside.

    Args:
        robot: the robot (limits, periodic flags).
        q: configurations, shape (..., n) [rad].
        skip: joints treated as unlimited (as periodic joints are).

    Returns:
        Shape (..., n); periodic and skipped joints are always inside.
    """
    lo, hi = robot.lower, robot.upper
    ok = np.zeros(q.shape, dtype=bool)
    for shift in (0.0, 2.0 * math.pi, -2.0 * math.pi):
        v = q + shift
        ok |= (v >= lo - 1e-12) & (v <= hi + 1e-12)
    free = np.asarray(robot.periodic).copy()
    free[list(skip)] = True
    return ok | (free & ~np.isnan(q))


def _evaluate(plugin, manifold, t: NDArray[np.float64]) -> NDArray[np.float64]:
    return plugin._evaluate(manifold, np.asarray(t, dtype=float))


def _refine(plugin, manifold, t, q, max_step: float):
    """Halve steps until every slot's joints move ≤ ``max_step`` across each (and its chord)."""
    left, right = np.arange(t.size - 1), np.arange(1, t.size)
    lt, rt, lq, rq = t[left], t[right], q[left], q[right]
    new_t, new_q = [], []
    stuck = []  # midpoints of steps that need a split but may not have one
    for _ in range(MAX_HALVINGS):  # a cap: MIN_STEP stops halving first
        if lt.size == 0:
            break
        mt = 0.5 * (lt + rt)
        mq = _evaluate(plugin, manifold, mt)
        half = 0.5 * wrap_to_pi(rq - lq)
        move = np.nan_to_num(np.abs(2.0 * half), nan=0.0).max(axis=(1, 2))
        bend = np.nan_to_num(np.abs(wrap_to_pi(mq - (lq + half))), nan=0.0).max(axis=(1, 2))
        split = np.maximum(move, bend) > max_step
        narrow = split & ((rt - lt) < MIN_STEP)
        if narrow.any():  # a jump: no halving resolves it
            stuck.append(mt[narrow])
            split &= ~narrow
        if not split.any():
            break
        new_t.append(mt[split])
        new_q.append(mq[split])
        lt, rt = np.concatenate([lt[split], mt[split]]), np.concatenate([mt[split], rt[split]])
        lq, rq = np.concatenate([lq[split], mq[split]]), np.concatenate([mq[split], rq[split]])
    places = np.sort(np.concatenate([np.zeros(0), *stuck]))
    plugin.unresolved_jumps = int(places.size and 1 + np.count_nonzero(np.diff(places) > PLACE_GAP))
    if not new_t:
        return t, q
    t = np.concatenate([t, *new_t])
    q = np.concatenate([q, *new_q])
    order = np.argsort(t, kind="stable")
    return t[order], q[order]


def _crossings(plugin, manifold, t, q) -> NDArray[np.float64]:
    """Both sides of every limit crossing between consecutive values, by bisection."""
    robot = plugin.robot
    skip = plugin.free_joints
    inside = in_joint_limits(robot, q, skip)  # (M, 8, n)
    finite = ~np.isnan(q).any(axis=2)
    change = (inside[:-1] != inside[1:]) & (finite[:-1] & finite[1:])[..., None]
    k, slot, joint = np.nonzero(change)
    if k.size == 0:
        return np.zeros(0)
    start_in = inside[k, slot, joint]
    t_in = np.where(start_in, t[k], t[k + 1])
    t_out = np.where(start_in, t[k + 1], t[k])
    for _ in range(LIMIT_BISECTIONS):
        mid = 0.5 * (t_in + t_out)
        qm = eval_slots(plugin, manifold, slot, mid)
        ok = in_joint_limits(robot, qm, skip)[np.arange(mid.size), joint]
        ok &= ~np.isnan(qm).any(axis=1)
        t_in = np.where(ok, mid, t_in)
        t_out = np.where(ok, t_out, mid)
    return np.concatenate([t_in, t_out])


def pose_axis(
    plugin, manifold, grid: NDArray[np.float64], *, max_step: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The q7 axis of a pose sweep and every slot on it.

    Args:
        plugin: the bound ssik plugin (its ``_evaluate``, ``robot`` and
            ``free_joints``, the joints whose limits do not apply); sets its
            ``unresolved_jumps``: the places (steps within :data:`PLACE_GAP` are
            one) where some joint still moves more than ``max_step`` across a
            step narrower than :data:`MIN_STEP` (a jump: an exact singularity
            such as the shoulder's q2 = 0), 0 normally.
        manifold: ssik's charts of the pose.
        grid: the uniform grid of the redundancy coordinate, increasing (N,) [rad].
        max_step: largest joint move between consecutive values [rad].

    Returns:
        ``t`` (M,) increasing, and the slots there, shape (M, 8, 7), raw (not
        wrapped, not checked; NaN where a slot has no point).
    """
    lo, hi = float(grid[0]), float(grid[-1])
    ends = sorted(
        {
            float(v)
            for label in manifold.labels()
            for ab in manifold.by_label(label).domain
            for v in ab
            if lo < v < hi
        }
    )
    e = np.asarray(ends)
    extra = [e, e + END_NUDGE, e - END_NUDGE]
    if e.size:
        cuts = np.concatenate([[lo], e, [hi]])
        extra.append(0.5 * (cuts[:-1] + cuts[1:]))
    t = np.unique(np.clip(np.concatenate([grid, *extra]), lo, hi))
    q = _evaluate(plugin, manifold, t)
    t, q = _refine(plugin, manifold, t, q, max_step)
    cross = _crossings(plugin, manifold, t, q)
    if cross.size:
        t_all = np.concatenate([t, cross])
        q_all = np.concatenate([q, _evaluate(plugin, manifold, cross)])
        t, first = np.unique(t_all, return_index=True)
        q = q_all[first]
    return t, q
