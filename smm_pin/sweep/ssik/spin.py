"""Axis tasks that the last joint does not move: the ssik sweep's product grid.

When the last joint's axis is the tool axis line (the tool point on it, the
tool axis along it: the Panda's ``panda_hand_tcp`` z axis is joint 7's axis),
turning that joint only spins the tool about its axis, and an axis task (tool
point and tool axis, m = 5) does not depend on it. Its manifold is then a
product: the curve set of joints 1–6 — every solution of one spun pose, the
last joint running over its whole circle and standing for the spin — times
the last joint's range. :func:`spins_tool` recognises the case; the sweep
(:class:`smm_pin.sweep.ssik.plugin.SsikPlugin`) then takes the pose task's
exact axis of ``t`` over the full circle, at spin 0, with the last joint's
limits not applied to ``t``, and :func:`spin_free_grid` lays each in-limit
slot at each ``t`` into N columns of last-joint values inside its limits.

A (spin, q7) grid would sample that curve set only along its diagonal, ``t``
being q7 minus the spin: near the shoulder singularity q1 and q3 turn by π
over ≈ 1e-3 rad of it, too fast for a uniform grid.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..plugin import GridSolutions

if TYPE_CHECKING:  # pragma: no cover
    from ...kinematics.tasks import Task

__all__ = [
    "SPIN_JOINT_CHECKS",
    "SPIN_JOINT_TOL",
    "axis_rotation",
    "spin_free_grid",
    "spins_tool",
]

#: The last joint only spins the tool when its column of the task Jacobian stays
#: below this at seeded random configurations (exactly 0 up to rounding) [m / rad].
SPIN_JOINT_TOL = 1e-12
#: Configurations :func:`spins_tool` checks.
SPIN_JOINT_CHECKS = 4


def axis_rotation(direction: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    """A rotation whose column ``axis`` (0, 1, 2: x, y, z) is ``direction`` (unit, (3,)).

    The spin-0 pose of an axis task: its tool axis along the target direction.
    """
    helper = np.eye(3)[int(np.argmin(np.abs(direction)))]
    e1 = np.cross(direction, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(direction, e1)
    cols = [e1, e2, direction]  # right-handed (e1, e2, d)
    order = {2: (0, 1, 2), 0: (2, 0, 1), 1: (1, 2, 0)}[axis]  # cyclic: keeps det = +1
    return np.stack([cols[order[i]] for i in range(3)], axis=1)


def spins_tool(task: Task) -> bool:
    """True when an axis task does not depend on the robot's last joint.

    That is so when the last joint's axis is the tool axis line (the tool
    point on it, the tool axis along it): turning the joint only spins the
    tool about its axis. Checked on the task Jacobian's last column at
    :data:`SPIN_JOINT_CHECKS` seeded random in-limit configurations.

    Args:
        task: an axis task.

    Returns:
        Whether every checked column is below :data:`SPIN_JOINT_TOL`.
    """
    robot = task.robot
    lo = np.maximum(robot.lower, -math.pi)
    hi = np.minimum(robot.upper, math.pi)
    rng = np.random.default_rng(0)
    for q in rng.uniform(lo, hi, size=(SPIN_JOINT_CHECKS, robot.nq)):
        if np.abs(task.jacobian(q)[:, -1]).max() > SPIN_JOINT_TOL:
            return False
    return True


def spin_free_grid(plugin, axes, tol: float) -> GridSolutions:
    """(t values) × (last-joint values): joints 1–6 of each slot at t, the last from its column.

    The slots are computed and checked once per ``t`` (at the last joint = t,
    spin 0: the plugin's ``_accept``); every column holds the same joints 1–6,
    because the task does not depend on the last joint (:func:`spins_tool`).
    The first and last columns are checked by FK too (and, should one fail
    there, every column).

    Args:
        plugin: the bound ssik plugin (``_on_axis``, ``_evaluate``, ``_accept``,
            ``btask``, ``joint``, ``n_branches``).
        axes: a chunk of the t axis (M,) and the last joint's values (K,) [rad].
        tol: largest task error a point keeps [m / rad].

    Returns:
        The block's :class:`~smm_pin.sweep.plugin.GridSolutions`, cells (M, K).
    """
    u, last = (np.asarray(a, dtype=float) for a in axes)
    base = plugin._on_axis(u)
    if base is None:
        base = plugin._evaluate(plugin._u_charts, u)
    ok = plugin._accept(base)  # (M, B): wrapped, inside joints 1-6's limits, FK-checked
    rows = np.flatnonzero(ok.any(axis=1))
    q = np.repeat(base[rows, None], last.size, axis=1)  # (R, K, B, n)
    q[..., plugin.joint] = last[None, :, None]
    valid = np.repeat(ok[rows, None], last.size, axis=1)
    ends = [0, last.size - 1]
    before = int(valid[:, ends].sum())
    _drop_failing(plugin.btask, q, valid, ends, tol)
    if int(valid[:, ends].sum()) < before:  # not expected: then check every column
        _drop_failing(plugin.btask, q, valid, list(range(last.size)), tol)
    cells = (rows[:, None] * last.size + np.arange(last.size)).ravel()
    nb, n = q.shape[2], q.shape[3]
    return GridSolutions(
        (u.size, last.size),
        np.zeros((0, u.size * last.size), bool),
        cells,
        q.reshape(-1, nb, n),
        valid.reshape(-1, nb),
    )


def _drop_failing(btask, q, valid, columns: list[int], tol: float) -> None:
    """Invalidate the points of ``q[:, columns]`` whose task error exceeds ``tol``.

    Args:
        btask: the batched task (:class:`~smm_pin.kinematics.batch_task.BatchTask`).
        q: shape (R, K, B, n), a block (rows × columns × slots).
        valid: shape (R, K, B), updated in place.
        columns: the columns checked by FK.
        tol: largest task error kept [m / rad].
    """
    sub = valid[:, columns]
    idx = np.nonzero(sub)
    sub[idx] = btask.errors(q[:, columns][idx]) <= tol
    valid[:, columns] = sub
