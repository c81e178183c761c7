"""Newton projection onto a self-motion manifold (paper eq. 14).

Each step is ``q ← q − J(q)⁺ f(q)``, the least-norm correction, until
‖f(q)‖ ≤ ``tol``. Every method uses this one routine: atlas charts, seeds
from random starts, cellular-automata cell tests and path re-projection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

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
    q = q_start
    singular = False
    it = 0
    err = None
    residual_and_jacobian = task.residual_and_jacobian  # hot loop: bind once
    for it in range(1, max_iter + 1):
        f, jac = residual_and_jacobian(q)
        if math.sqrt(f @ f) <= tol:
            err = task.error_given_residual(q, f)
            it -= 1
            break
        dq, lost_rank = _least_norm_step(jac, f)
        singular |= lost_rank
        if dq is None:
            break
        if max_step is not None:
            norm = math.sqrt(dq @ dq)
            if norm > max_step:
                dq *= max_step / norm
        if not math.isfinite(dq @ dq):
            break
        q = q + dq
        if max_distance is not None and float(robot.distance(q, q_start)) > max_distance:
            break
    if err is None:  # budget or distance exhausted: measure where we stopped
        err = task.error(q)
    q = robot.wrap(q)
    d = robot.delta(q, q_start)
    return Projection(
        q=q,
        converged=bool(err <= 10.0 * tol),
        iterations=it,
        error=err,
        distance=math.sqrt(d @ d),  # robot.distance(q, q_start), without its overhead
        singular=singular,
    )


#: Cholesky pivots of J Jᵀ at least this fraction of sqrt(trace J Jᵀ) guarantee
#: s_min ≥ RANK_RTOL · s_max for m ≤ 6 (Π L_ii = Π s_i, L_ii ≤ s_max ≤ sqrt(trace)),
#: so the cheap normal-equation step is only taken where the SVD would keep full rank.
_PIVOT_FRACTION = RANK_RTOL ** (1.0 / 6.0)


def _least_norm_step(
    jac: NDArray[np.float64], f: NDArray[np.float64]
) -> tuple[NDArray[np.float64] | None, bool]:
    """The Newton step −J⁺f and whether J lost rank (None when J is zero).

    Well-conditioned J (the usual case) takes the normal equations
    −Jᵀ (J Jᵀ)⁻¹ f through one LAPACK Cholesky solve; otherwise the SVD gives
    the least-norm step in the directions of singular values above
    ``RANK_RTOL`` × the largest.
    """
    jjt = jac @ jac.T
    chol, y, info = lapack.dposv(jjt, f)
    # min() and sum() over lists of m ≤ 6 floats: cheaper than ndarray reductions
    if info == 0 and min(chol.diagonal().tolist()) >= _PIVOT_FRACTION * math.sqrt(
        sum(jjt.diagonal().tolist())
    ):
        return -(jac.T @ y), False
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > RANK_RTOL * max(s[0], 1e-300)
    if not keep.any():
        return None, True
    lost = bool(keep.sum() < jac.shape[0])
    return -(vt[keep].T @ ((u[:, keep].T @ f) / s[keep])), lost
