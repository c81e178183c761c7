"""Traced self-motion arcs densified to the sweep's step and refined next to the limits.

:func:`~.trace.trace_loops` may step farther than the sweep's resolution where a
loop is straight (its time is set by its rounds, not by its points).
:func:`refine_arcs` then brings every step of every arc down to ``step`` (the
distance between consecutive points, so in every joint) and splits the steps
where a joint may cross a limit (:func:`~.near_limits.limit_steps`) down to
:data:`~.near_limits.LIMIT_STEP`, all arcs at once, one Newton projection per
level:

1. a step wider than ``step`` is cut into ``⌈L / (DENSIFY_FILL · step)⌉`` equal
   parts along its chord (L its length); a step next to a limit into
   :data:`~.near_limits.LIMIT_SPLIT` (the larger count when both hold);
2. the interior chord points are projected onto the task together
   (:func:`~smm_pin.kinematics.batch_task.newton_project`, least-norm
   corrections: on a chord this short they stay in order along the loop);
3. a projected point is kept when it converged (task error ≤ 1e-12, so within
   :data:`~.near_limits.ACCEPT_ERROR`), moved at most
   :data:`~.trace.MAX_CORRECTION` × ``step`` (a wide step) or the step's largest
   joint change (a step next to a limit) from its chord point, and lies within
   the step's length of both ends;
4. the new steps go to the next level, while any is wider than ``step`` (at most
   :data:`DENSIFY_LEVELS` levels for those) or next to a limit.

A step still wider than ``step`` after the last level is never left silently:
:class:`Densified` counts it (``wide``) with the widest step (``widest``), and
the sweep warns. :func:`densify_arcs` is the same without the limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi
from .near_limits import ACCEPT_ERROR, LIMIT_SPLIT, joint_margins, limit_levels, limit_steps
from .trace import MAX_CORRECTION

__all__ = [
    "DENSIFY_FILL",
    "DENSIFY_LEVELS",
    "Densified",
    "densify_arcs",
    "refine_arcs",
    "step_sizes",
]

#: A wide step is cut into parts of at most this fraction of ``step`` along its chord
#: (room for the bend of the loop between two chord points).
DENSIFY_FILL = 0.9
#: Levels that cut wide steps at most (each level projects every new point at once).
DENSIFY_LEVELS = 4


@dataclass
class Densified:
    """The arcs :func:`refine_arcs` returns.

    Attributes:
        arcs: each arc's points in order (L, n), unwrapped, the first and last
            points those of the input arc.
        wide: steps still longer than ``step`` (0 when the promise holds).
        widest: the longest step between consecutive points of an arc [rad].
        added: points inserted.
        levels: projection levels run.
    """

    arcs: list[NDArray[np.float64]]
    wide: int = 0
    widest: float = 0.0
    added: int = 0
    levels: int = 0


def step_sizes(arcs: list[NDArray[np.float64]]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each step of the concatenated arcs: its chord length and its largest joint change.

    Wrap-aware; the step from one arc's last point to the next arc's first is NaN.

    Returns:
        ``(chord, move)``, each (P − 1,) [rad].
    """
    pts = np.concatenate(arcs) if arcs else np.zeros((0, 1))
    if pts.shape[0] < 2:
        return np.zeros(0), np.zeros(0)
    d = wrap_to_pi(np.diff(pts, axis=0))
    chord, move = np.linalg.norm(d, axis=1), np.abs(d).max(axis=1)
    ends = np.cumsum([a.shape[0] for a in arcs])[:-1] - 1
    chord[ends] = move[ends] = np.nan
    return chord, move


def densify_arcs(btask, arcs: list[NDArray[np.float64]], step: float) -> Densified:
    """Cut the arcs' steps down to ``step`` (module docstring; no limit refinement).

    Args:
        btask: the batched task (:class:`~smm_pin.kinematics.batch_task.BatchTask`).
        arcs: each arc's points in order (L, n), unwrapped, on the task.
        step: the longest step allowed between consecutive points [rad].

    Returns:
        The :class:`Densified` arcs, with the steps left longer than ``step``.
    """
    return refine_arcs(btask, arcs, step, limits=False)


def refine_arcs(
    btask, arcs: list[NDArray[np.float64]], step: float, skip=(), *, limits: bool = True
) -> Densified:
    """Cut the arcs' steps down to ``step`` and split them next to the limits (module docstring).

    Args:
        btask: the batched task (:class:`~smm_pin.kinematics.batch_task.BatchTask`).
        arcs: each arc's points in order (L, n), unwrapped, on the task.
        step: the longest step allowed between consecutive points [rad].
        skip: joints whose limits do not count (the spun joint of a spin-free axis task).
        limits: refine next to the limits (False: only cut the wide steps).

    Returns:
        The :class:`Densified` arcs, with the steps left longer than ``step``.
    """
    from ...kinematics.batch_task import newton_project

    robot = btask.robot
    arcs = [np.asarray(a, dtype=float) for a in arcs]
    out = Densified(arcs)
    if not arcs:
        return out
    joints = np.setdiff1d(np.flatnonzero(~np.asarray(robot.periodic)), np.asarray(skip, dtype=int))
    limits = limits and joints.size > 0
    bound = step * (1.0 + 1e-9)
    sizes = np.array([a.shape[0] for a in arcs])
    pts = np.concatenate(arcs)
    margins = joint_margins(robot, pts, joints) if limits else None
    for level in range(max(DENSIFY_LEVELS, limit_levels(step) if limits else 0)):
        d = wrap_to_pi(np.diff(pts, axis=0))
        chord = np.linalg.norm(d, axis=1)
        inner = np.ones(chord.size, dtype=bool)  # not from an arc's last point to the next's first
        inner[np.cumsum(sizes)[:-1] - 1] = False
        wide = inner & (chord > bound) & (level < DENSIFY_LEVELS)
        parts = np.where(wide, np.ceil(chord / (DENSIFY_FILL * step)), 1).astype(int)
        if limits:
            near = inner & limit_steps(d, margins[:-1], margins[1:])
            parts = np.where(near, np.maximum(parts, LIMIT_SPLIT), parts)
        cut = np.flatnonzero(parts > 1)
        if cut.size == 0:
            break
        out.levels += 1
        # the interior chord points of each cut step: fractions j / parts, 0 < j < parts
        n_in = parts[cut] - 1
        which = np.repeat(cut, n_in)
        first = np.repeat(np.cumsum(n_in) - n_in, n_in)
        frac = (np.arange(which.size) - first + 1) / parts[which]
        a = pts[which]
        mid = a + frac[:, None] * d[which]
        move = np.abs(d[which]).max(axis=1)
        reach = np.where(wide[which], MAX_CORRECTION * step, move)
        cap = np.where(wide[which], step, move)
        proj = newton_project(btask, mid, tol=1e-13, max_step=cap, max_distance=reach, clip=False)
        q = mid + wrap_to_pi(proj.q - mid)  # unwrapped like the arc
        lim = chord[which] * (1.0 + 1e-9)
        good = proj.converged & (proj.error <= ACCEPT_ERROR)  # FK-checked again by the sweep
        good &= np.linalg.norm(q - a, axis=1) <= lim
        good &= np.linalg.norm(q - a - d[which], axis=1) <= lim
        # insert the kept points after their step's start (stable: in chord order)
        key = np.concatenate([np.arange(pts.shape[0], dtype=float), which[good] + frac[good]])
        order = np.argsort(key, kind="stable")
        pts = np.concatenate([pts, q[good]])[order]
        if limits:
            margins = np.concatenate([margins, joint_margins(robot, q[good], joints)])[order]
        arc_of = np.searchsorted(np.cumsum(sizes), which[good], side="right")
        sizes = sizes + np.bincount(arc_of, minlength=sizes.size)
        out.added += int(good.sum())
    out.arcs = np.split(pts, np.cumsum(sizes)[:-1])
    chord = step_sizes(out.arcs)[0]
    out.wide = int(np.count_nonzero(chord > bound))
    out.widest = float(np.nanmax(chord)) if np.isfinite(chord).any() else 0.0
    return out
