"""Traced self-motion arcs densified to the sweep's step (the seeded ssik sweep).

:func:`~.trace.trace_loops` may step farther than the sweep's resolution where a
loop is straight (its time is set by its rounds, not by its points);
:func:`densify_arcs` then brings every step of every arc down to ``step`` in
every joint, all arcs at once, one Newton projection per level:

1. every step wider than ``step`` (largest joint change) is cut into
   ``⌈move / (DENSIFY_FILL · step)⌉`` equal parts along its chord;
2. the interior chord points are projected onto the task together
   (:func:`~smm_pin.kinematics.batch_task.newton_project`, least-norm
   corrections: on a chord this short they stay in order along the loop);
3. a projected point is kept when it converged, holds the task to
   :data:`~.near_limits.ACCEPT_ERROR`, moved at most
   :data:`~.trace.MAX_CORRECTION` × ``step`` from its chord point, and lies
   within the step's own bound of both ends (no joint farther from either end
   than the step's largest joint change);
4. the steps still wider than ``step`` (a rejected point, or a bend that made a
   part longer than its chord share) go to the next level, at most
   :data:`DENSIFY_LEVELS` levels.

A step still wider than ``step`` after the last level is never left silently:
:class:`Densified` counts it (``wide``) with the widest step (``widest``), and
the sweep warns.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi
from .near_limits import ACCEPT_ERROR
from .trace import MAX_CORRECTION

__all__ = ["DENSIFY_FILL", "DENSIFY_LEVELS", "Densified", "densify_arcs", "step_sizes"]

#: A wide step is cut into parts of at most this fraction of ``step`` along its chord
#: (room for the bend of the loop between two chord points).
DENSIFY_FILL = 0.9
#: Levels of cutting at most (each level projects the points of every wide step at once).
DENSIFY_LEVELS = 4


@dataclass
class Densified:
    """The arcs :func:`densify_arcs` returns.

    Attributes:
        arcs: each arc's points in order (L, n), unwrapped, the first and last
            points those of the input arc.
        wide: steps still wider than ``step`` in some joint (0 when the promise holds).
        widest: the largest joint change between consecutive points of an arc [rad].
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
    """Cut the arcs' steps down to ``step`` in every joint (module docstring).

    Args:
        btask: the batched task (:class:`~smm_pin.kinematics.batch_task.BatchTask`).
        arcs: each arc's points in order (L, n), unwrapped, on the task.
        step: the largest joint change allowed between consecutive points [rad].

    Returns:
        The :class:`Densified` arcs, with the steps left wider than ``step``.
    """
    from ...kinematics.batch_task import newton_project

    arcs = [np.asarray(a, dtype=float) for a in arcs]
    out = Densified(arcs)
    if not arcs:
        return out
    bound = step * (1.0 + 1e-9)
    for _ in range(DENSIFY_LEVELS):
        chord = step_sizes(arcs)[0]
        wide = np.flatnonzero(chord > bound)  # NaN (between arcs) compares False
        if wide.size == 0:
            break
        out.levels += 1
        pts = np.concatenate(arcs)
        parts = np.ceil(chord[wide] / (DENSIFY_FILL * step)).astype(int)
        # the interior chord points of each wide step: fractions j / parts, 0 < j < parts
        which = np.repeat(np.arange(wide.size), parts - 1)
        first = np.concatenate([[0], np.cumsum(parts - 1)[:-1]])
        frac = (np.arange(which.size) - first[which] + 1) / parts[which]
        a = pts[wide[which]]
        span = wrap_to_pi(pts[wide[which] + 1] - a)
        mid = a + frac[:, None] * span
        proj = newton_project(
            btask, mid, tol=1e-13, max_step=step, max_distance=MAX_CORRECTION * step, clip=False
        )
        q = mid + wrap_to_pi(proj.q - mid)  # unwrapped like the arc
        lim = chord[wide[which]] * (1.0 + 1e-9)
        good = proj.converged & (proj.error <= ACCEPT_ERROR)  # FK-checked again by the sweep
        good &= np.linalg.norm(q - a, axis=1) <= lim
        good &= np.linalg.norm(q - a - span, axis=1) <= lim
        # insert the kept points after their step's start (stable: in chord order)
        key = np.concatenate([np.arange(pts.shape[0], dtype=float), wide[which[good]] + frac[good]])
        order = np.argsort(key, kind="stable")
        both = np.concatenate([pts, q[good]])[order]
        sizes = np.array([arc.shape[0] for arc in arcs])
        arc_of = np.searchsorted(np.cumsum(sizes), wide[which[good]], side="right")
        sizes += np.bincount(arc_of, minlength=sizes.size)
        arcs = np.split(both, np.cumsum(sizes)[:-1])
        out.added += int(good.sum())
    chord = step_sizes(arcs)[0]
    out.arcs = arcs
    out.wide = int(np.count_nonzero(chord > bound))
    out.widest = float(np.nanmax(chord)) if np.isfinite(chord).any() else 0.0
    return out
