"""Traced self-motion arcs refined next to the joint limits (the seeded ssik sweep).

:func:`refine_near_limits` splits the steps of traced arcs or loops where a joint
may cross a limit face, so each in-limit run is cut within :data:`LIMIT_STEP` of
the limit and a sliver inside the limits near a corner of two limits is sampled
(:class:`~smm_pin.sweep.ssik.seeded.SeededSweep`).

Which steps are split (per bounded joint j, signed distance ``m_j`` to its nearer
limit at the step's two ends, negative outside; L the step's chord length): a
step whose limit status can change, i.e. some joint's ``m_j`` changes sign or is
within :data:`BEND_MARGIN` × L of zero at an end, unless some joint stays beyond
its limit by more than that at both ends (the step is outside throughout). The
margin bounds how far a joint may leave its chord within the step (a chord of a
loop whose tangent turns by θ ≤ 0.3 rad lies within θ L / 4 of it), so a step
that is not split keeps one limit status over its whole length.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi

__all__ = ["ACCEPT_ERROR", "BEND_MARGIN", "LIMIT_SPLIT", "LIMIT_STEP", "refine_near_limits"]

#: Points whose task error exceeds this are dropped [m / rad].
ACCEPT_ERROR = 1e-10
#: Near a joint limit the loop is refined down to this step [rad] (:func:`refine_near_limits`).
LIMIT_STEP = 1e-3
#: Each refinement level splits a step near a limit into this many.
LIMIT_SPLIT = 4
#: A joint within this fraction of a step's chord length of its limit may cross it in
#: the step (module docstring).
BEND_MARGIN = 0.25


def _joint_margins(robot, q: NDArray[np.float64], joints: NDArray[np.intp]) -> NDArray[np.float64]:
    """Signed distance of each of ``joints`` to its nearer limit (P, J) [rad].

    Negative outside the limits; on the best turn (``q``, ``q ± 2π``).
    """
    v = wrap_to_pi(q[:, joints])
    lo, hi = robot.lower[joints], robot.upper[joints]
    best = np.full(v.shape, -np.inf)
    for shift in (0.0, 2.0 * math.pi, -2.0 * math.pi):
        best = np.maximum(best, np.minimum(v + shift - lo, hi - v - shift))
    return best


def _to_split(pts, margins, last) -> NDArray[np.intp]:
    """Steps (i, i + 1) of ``pts`` (P, n) to split; ``last`` marks each loop's last point."""
    d = wrap_to_pi(np.diff(pts, axis=0))
    bend = BEND_MARGIN * np.linalg.norm(d, axis=1)[:, None]
    ma, mb = margins[:-1], margins[1:]
    can_change = ((ma > 0) != (mb > 0)) | (np.minimum(np.abs(ma), np.abs(mb)) < bend)
    outside = (ma < -bend) & (mb < -bend)
    split = can_change.any(axis=1) & ~outside.any(axis=1)
    split &= np.abs(d).max(axis=1) > LIMIT_STEP
    split &= ~last[:-1]  # no step from one loop's last point to the next loop's first
    return np.flatnonzero(split)


def refine_near_limits(
    btask, loops: list[NDArray[np.float64]], step: float, skip=(), closed: bool = True
) -> list[NDArray[np.float64]]:
    """Split the loops' steps where a joint may cross a limit, down to :data:`LIMIT_STEP`.

    A step whose limit status can change (module docstring) is split into
    :data:`LIMIT_SPLIT` by Newton-projecting the chord's interior points onto the
    task (least-norm corrections: they stay in order on a chord this short); the
    new steps are tested again, until they are below :data:`LIMIT_STEP`. So every
    in-limit run ends within :data:`LIMIT_STEP` of the limit crossing, and a sliver
    of a loop inside the limits (two joints near their limits) is sampled unless it
    is narrower than :data:`LIMIT_STEP`. All loops are refined together (one
    projection per level).

    Args:
        btask: the batched pose task.
        loops: each loop's points in order (L, n), unwrapped, steps ≤ ``step``.
        step: the loops' step [rad].
        skip: joints whose limits do not count (the spun joint of a spin-free axis task).
        closed: each loop's last point steps back to its first (False: open arcs).

    Returns:
        The refined loops, unwrapped; points whose projection failed are left out.
    """
    from ...kinematics.batch_task import newton_project

    robot = btask.robot
    joints = np.flatnonzero(~np.asarray(robot.periodic))
    joints = np.setdiff1d(joints, np.asarray(list(skip), dtype=int))
    loops = [np.asarray(q, dtype=float) for q in loops]
    if not loops or joints.size == 0:
        return loops
    if closed:  # each loop closed back to its first point (dropped again at the end)
        loops = [np.concatenate([q, (q[-1] + wrap_to_pi(q[0] - q[-1]))[None]]) for q in loops]
    sizes = np.array([q.shape[0] for q in loops])
    pts = np.concatenate(loops)
    margins = _joint_margins(robot, pts, joints)
    u = np.arange(1, LIMIT_SPLIT) / LIMIT_SPLIT
    levels = max(1, math.ceil(math.log(max(step, LIMIT_STEP) / LIMIT_STEP, LIMIT_SPLIT)) + 1)
    for _ in range(levels):
        last = np.zeros(pts.shape[0], dtype=bool)
        last[np.cumsum(sizes) - 1] = True
        near = _to_split(pts, margins, last)
        if near.size == 0:
            break
        a = pts[near]
        d = wrap_to_pi(pts[near + 1] - a)
        move = np.abs(d).max(axis=1)
        mid = (a[:, None, :] + u[None, :, None] * d[:, None, :]).reshape(-1, pts.shape[1])
        reach = np.repeat(move, u.size)
        proj = newton_project(btask, mid, tol=1e-13, max_step=reach, max_distance=reach, clip=False)
        q = mid + wrap_to_pi(proj.q - mid)  # unwrapped like the loop
        good = proj.converged & (proj.error <= ACCEPT_ERROR)  # FK-checked again by the sweep
        step_of = np.repeat(near, u.size)[good]
        key = np.concatenate(
            [np.arange(pts.shape[0], dtype=float), step_of + np.tile(u, near.size)[good]]
        )
        order = np.argsort(key, kind="stable")
        pts = np.concatenate([pts, q[good]])[order]
        margins = np.concatenate([margins, _joint_margins(robot, q[good], joints)])[order]
        loop_of = np.searchsorted(np.cumsum(sizes), step_of, side="right")
        sizes = sizes + np.bincount(loop_of, minlength=sizes.size)
    out = np.split(pts, np.cumsum(sizes)[:-1])
    return [q[:-1] for q in out] if closed else out
