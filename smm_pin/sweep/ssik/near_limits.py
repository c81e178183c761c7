"""Traced self-motion arcs refined next to the joint limits (the seeded ssik sweep).

:func:`refine_near_limits` splits the steps of traced arcs or loops that come
close to a limit face, so a sliver inside the limits near a corner of two limits
is sampled (:class:`~smm_pin.sweep.ssik.seeded.SeededSweep`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi

__all__ = ["ACCEPT_ERROR", "LIMIT_SPLIT", "LIMIT_STEP", "refine_near_limits"]

#: Points whose task error exceeds this are dropped [m / rad].
ACCEPT_ERROR = 1e-10
#: Near a joint limit the loop is refined down to this step [rad] (:func:`refine_near_limits`).
LIMIT_STEP = 1e-3
#: Each refinement level splits a step near a limit into this many.
LIMIT_SPLIT = 4


def _margins(robot, q: NDArray[np.float64], skip=()) -> NDArray[np.float64]:
    """Per point, the smallest distance of a bounded joint to its nearer limit (P,) [rad].

    Signed: negative outside the limits; on the best turn (``q``, ``q ± 2π``);
    +inf when every joint is periodic (or in ``skip``).
    """
    bounded = ~np.asarray(robot.periodic)
    bounded[list(skip)] = False
    if not bounded.any():
        return np.full(q.shape[0], np.inf)
    v = wrap_to_pi(q[:, bounded])
    lo, hi = robot.lower[bounded], robot.upper[bounded]
    best = np.full(v.shape, -np.inf)
    for shift in (0.0, 2.0 * math.pi, -2.0 * math.pi):
        best = np.maximum(best, np.minimum(v + shift - lo, hi - v - shift))
    return best.min(axis=1)


def refine_near_limits(
    btask, loops: list[NDArray[np.float64]], step: float, skip=(), closed: bool = True
) -> list[NDArray[np.float64]]:
    """Split the loops' steps next to a joint limit down to :data:`LIMIT_STEP`.

    A step whose end lies closer to a limit face (or beyond it) than the step
    itself is split into :data:`LIMIT_SPLIT` by Newton-projecting the chord's
    interior points onto the task (least-norm corrections: they stay in order on
    a chord this short); the new steps next to a limit are split again, until
    steps are below :data:`LIMIT_STEP`. So a sliver of a loop inside the limits
    (two joints near their limits) is sampled unless it is narrower than
    :data:`LIMIT_STEP`. All loops are refined together (one projection per level).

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
    loops = list(loops)
    h = step
    u = np.arange(1, LIMIT_SPLIT) / LIMIT_SPLIT
    while h > LIMIT_STEP and loops:
        # each loop closed back to its first point; pairs (i, i + 1) inside one loop
        closed_loops = (
            [np.concatenate([q, (q[-1] + wrap_to_pi(q[0] - q[-1]))[None]]) for q in loops]
            if closed
            else loops
        )
        sizes = np.array([c.shape[0] for c in closed_loops])
        pts = np.concatenate(closed_loops)
        margin = np.abs(_margins(robot, pts, skip))
        pair_ok = np.ones(pts.shape[0] - 1, dtype=bool)
        pair_ok[np.cumsum(sizes)[:-1] - 1] = False  # from one loop's last point to the next
        near = np.flatnonzero(pair_ok & (np.minimum(margin[:-1], margin[1:]) < h))
        if near.size == 0:
            break
        a = pts[near]
        d = wrap_to_pi(pts[near + 1] - a)
        mid = (a[:, None, :] + u[None, :, None] * d[:, None, :]).reshape(-1, pts.shape[1])
        proj = newton_project(btask, mid, tol=1e-13, max_step=h, max_distance=h, clip=False)
        good = proj.converged & (btask.errors(proj.q) <= ACCEPT_ERROR)
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        loop_of = np.repeat(np.arange(len(loops)), sizes)
        out = []
        for k, q in enumerate(loops):
            lo = offsets[k]
            mine = (loop_of[near] == k)[:, None] & good.reshape(near.size, -1)
            rows, cols = np.nonzero(mine)
            key = np.concatenate([np.arange(q.shape[0], dtype=float), near[rows] - lo + u[cols]])
            both = np.concatenate([q, proj.q.reshape(near.size, -1, q.shape[1])[rows, cols]])
            out.append(both[np.argsort(key, kind="stable")])
        loops = out
        h /= LIMIT_SPLIT
    return loops
