"""Where a traced self-motion arc may cross a joint limit (the seeded ssik sweep).

:func:`limit_steps` names the steps of traced arcs to split next to a limit face,
so each in-limit run is cut within :data:`LIMIT_STEP` of the limit and a sliver
inside the limits near a corner of two limits is sampled; the splitting itself is
:func:`~.densify.refine_arcs` (:class:`~smm_pin.sweep.ssik.seeded.SeededSweep`).

Which steps are split (per bounded joint j, signed distance ``m_j`` to its nearer
limit at the step's two ends, negative outside; L the step's chord length): a
step whose limit status can change, i.e. some joint's ``m_j`` changes sign or is
within :data:`BEND_MARGIN` × L of zero at an end, unless some joint stays beyond
its limit by more than that at both ends (the step is outside throughout), and
only while the step moves some joint by more than :data:`LIMIT_STEP`. The margin
bounds how far a joint may leave its chord within the step (a chord of a loop
whose tangent turns by θ ≤ 0.3 rad lies within θ L / 4 of it), so a step that is
not split keeps one limit status over its whole length.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi

__all__ = [
    "ACCEPT_ERROR",
    "BEND_MARGIN",
    "LIMIT_SPLIT",
    "LIMIT_STEP",
    "joint_margins",
    "limit_levels",
    "limit_steps",
]

#: Points whose task error exceeds this are dropped [m / rad].
ACCEPT_ERROR = 1e-10
#: Near a joint limit the arcs are refined down to this step [rad].
LIMIT_STEP = 1e-3
#: Each refinement level splits a step near a limit into this many.
LIMIT_SPLIT = 4
#: A joint within this fraction of a step's chord length of its limit may cross it in
#: the step (module docstring).
BEND_MARGIN = 0.25


def joint_margins(robot, q: NDArray[np.float64], joints: NDArray[np.intp]) -> NDArray[np.float64]:
    """Signed distance of each of ``joints`` to its nearer limit (P, J) [rad].

    Negative outside the limits; on the best turn (``q``, ``q ± 2π``).
    """
    v = wrap_to_pi(q[:, joints])
    lo, hi = robot.lower[joints], robot.upper[joints]
    best = np.full(v.shape, -np.inf)
    for shift in (0.0, 2.0 * math.pi, -2.0 * math.pi):
        best = np.maximum(best, np.minimum(v + shift - lo, hi - v - shift))
    return best


def limit_steps(d: NDArray[np.float64], ma: NDArray[np.float64], mb: NDArray[np.float64]):
    """Which steps to split next to a limit (module docstring).

    Args:
        d: each step's joint change (S, n), wrapped [rad].
        ma: :func:`joint_margins` at each step's start (S, J) [rad].
        mb: ... and at its end (S, J).

    Returns:
        (S,) True where the step's limit status can change and it moves a joint by
        more than :data:`LIMIT_STEP`.
    """
    bend = BEND_MARGIN * np.linalg.norm(d, axis=1)[:, None]
    can_change = ((ma > 0) != (mb > 0)) | (np.minimum(np.abs(ma), np.abs(mb)) < bend)
    outside = (ma < -bend) & (mb < -bend)
    split = can_change.any(axis=1) & ~outside.any(axis=1)
    return split & (np.abs(d).max(axis=1) > LIMIT_STEP)


def limit_levels(step: float) -> int:
    """Levels of :data:`LIMIT_SPLIT`-fold splits that bring ``step`` below :data:`LIMIT_STEP`."""
    return max(1, math.ceil(math.log(max(step, LIMIT_STEP) / LIMIT_STEP, LIMIT_SPLIT)) + 1)
