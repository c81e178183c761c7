"""Newton projection onto a self-motion manifold (paper eq. 14).

Each step is ``q ← q − J(q)⁺ f(q)``, the least-norm correction, until
‖f(q)‖ ≤ ``tol``. Every method uses this one routine: atlas charts, seeds
from random starts, cellular-automata cell tests and path re-projection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .tasks import RANK_RTOL, Task

__all__ = ["Projection", "project"]


@dataclass(frozen=True)
class Projection:
    """Outcome of :func:`project`.

    Attributes:
        q: the last iterate, periodic coordinates wrapped, shape (n,).
        converged: True when ``task.error(q) <= 10 * tol`` (the factor allows
            for :meth:`Task.error` measuring slightly more than ‖f‖, as the
            axis task does; it also rejects an axis reversed against the target).
        iterations: Newton steps taken.
        error: ``task.error(q)`` at the last iterate.
        distance: joint-space distance (wrap-around) from the start [rad].
        singular: True when the Jacobian lost rank on the way.
    """

    q: NDArray[np.float64]
    converged: bool
    iterations: int
    error: float
    distance: float
    singular: bool


def project(
    task: Task,
    q0: ArrayLike,
    *,
    tol: float = 1e-12,
    max_iter: int = 30,
    max_step: float | None = None,
    max_distance: float | None = None,
) -> Projection:
    """Project a configuration onto the task's manifold with pseudo-inverse Newton steps.

    Args:
        task: the task whose zero set is the manifold.
        q0: start configuration, shape (n,).
        tol: stop when ‖f(q)‖ ≤ tol [m / rad].
        max_iter: step budget.
        max_step: when set, each step's norm is capped to this [rad] (a damped
            start from far away).
        max_distance: when set, give up as soon as the iterate is farther than
            this from ``q0`` [rad] (keeps a projection local, e.g. to a cell).

    Returns:
        The :class:`Projection`; ``converged`` is False on a budget, distance
        or rank failure, never a NaN.
    """
    robot = task.robot
    q_start = np.asarray(q0, dtype=float)
    q = q_start.copy()
    singular = False
    it = 0
    for it in range(1, max_iter + 1):
        f, jac = task.residual_and_jacobian(q)
        if float(np.linalg.norm(f)) <= tol:
            it -= 1
            break
        u, s, vt = np.linalg.svd(jac, full_matrices=False)
        keep = s > RANK_RTOL * max(s[0], 1e-300)
        if int(keep.sum()) < task.dim:
            singular = True
        if not keep.any():
            break
        dq = -(vt[keep].T @ ((u[:, keep].T @ f) / s[keep]))
        if max_step is not None:
            norm = float(np.linalg.norm(dq))
            if norm > max_step:
                dq *= max_step / norm
        q = q + dq
        if not np.all(np.isfinite(q)):
            q = q_start.copy()
            break
        if max_distance is not None and float(robot.distance(q, q_start)) > max_distance:
            break
    q = robot.wrap(q)
    err = task.error(q)
    return Projection(
        q=q,
        converged=bool(err <= 10.0 * tol),
        iterations=it,
        error=err,
        distance=float(robot.distance(q, q_start)),
        singular=singular,
    )
