"""The rotational symmetry of position maps: compute a half-plane, rotate.

When the first joint of an arm turns the whole arm about the base z axis,
without limits, the self-motion manifold at the target ``Rz(δ) p`` is the
one at ``p`` with q1 shifted by δ (exactly: every configuration maps to one,
and components to components). A position map then depends only on the
radius ρ = √(x² + y²) and the height z: each distinct (ρ, z) is computed once,
at (ρ, 0, z) on the half-plane y = 0, x ≥ 0, and its row is copied to every
target on that circle.

It does not apply to pose or axis tasks (a fixed orientation or direction does
not turn with the arm), to a first joint with limits (turning q1 by δ may
leave its range), or to an arm whose first joint is not the base z axis
through the origin; :func:`symmetry_reason` says which.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kinematics.robot import Robot

__all__ = ["HALF_PLANE_TOL", "half_plane", "symmetry_reason"]

#: Radii and heights closer than this [m] are the same circle.
HALF_PLANE_TOL = 1e-9
#: Largest disagreement [m] between p(q + δ e1) and Rz(±δ) p(q) for the check to pass.
_FK_TOL = 1e-9


def _rz(angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def symmetry_reason(
    robot: Robot, task_kind: str, frame: str | None = None, *, samples: int = 8, seed: int = 0
) -> str | None:
    """Why the half-plane shortcut does not apply, or None when it does.

    Applies when the task is a position task, joint 1 is periodic (no limits or
    a full turn), and turning joint 1 by δ turns the tool position about the
    base z axis by ±δ, checked by forward kinematics at ``samples`` seeded random
    configurations and angles (to 1e-9 m).

    Args:
        robot: the robot.
        task_kind: ``position``, ``pose`` or ``axis``.
        frame: the task frame (the robot's default when None).
        samples: configurations checked.
        seed: random seed of the check.

    Returns:
        None, or one sentence naming the condition that fails.
    """
    if task_kind != "position":
        return (
            f"the task is {task_kind!r}: its fixed orientation/direction does not turn with "
            "joint 1 (only position maps are symmetric)"
        )
    name = robot.joint_names[0]
    if not robot.periodic[0]:
        lo, hi = float(robot.lower[0]), float(robot.upper[0])
        return f"joint 1 ({name}) has limits [{lo:.4g}, {hi:.4g}] (it must turn freely)"
    rng = np.random.default_rng(seed)
    qs = robot.random_configurations(samples, rng)
    deltas = rng.uniform(-math.pi, math.pi, samples)
    worst = {1.0: 0.0, -1.0: 0.0}
    for q, d in zip(qs, deltas, strict=True):
        p = robot.frame_position(q, frame)
        q2 = q.copy()
        q2[0] += d
        p2 = robot.frame_position(q2, frame)
        for sign in worst:
            worst[sign] = max(worst[sign], float(np.linalg.norm(p2 - _rz(sign * d) @ p)))
    if min(worst.values()) > _FK_TOL:
        return (
            f"joint 1 ({name}) is not a rotation about the base z axis through the origin "
            f"(turning it moves the tool {min(worst.values()):.2e} m off the rotated position)"
        )
    return None


def half_plane(
    points: ArrayLike, tol: float = HALF_PLANE_TOL
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Group targets by (ρ, z): one representative on the half-plane per group.

    Args:
        points: target positions, shape (T, 3) [m].
        tol: radii and heights are compared after rounding to this [m].

    Returns:
        ``(group, reps)``: ``group`` (T,) the representative of each target,
        ``reps`` (K, 3) the representatives (ρ, 0, z) [m], K ≤ T.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    rho = np.hypot(p[:, 0], p[:, 1])
    keys = np.stack([np.round(rho / tol), np.round(p[:, 2] / tol)], axis=1).astype(np.int64)
    _, first, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    reps = np.stack([rho[first], np.zeros(first.size), p[first, 2]], axis=1)
    return group.reshape(-1), reps
