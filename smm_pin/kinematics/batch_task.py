"""Batched tasks and Newton projection: residuals, Jacobians and projections of B configurations.

The task-level half of the batched kinematics (:mod:`smm_pin.kinematics.batch`
computes the placements and frame Jacobians):

- :class:`BatchTask` ``(task)`` (or :func:`batch_task`): the batched twin of a
  :class:`~smm_pin.kinematics.tasks.Task` (position, pose, axis):
  ``residual(Q) -> (B, m)``, ``residual_and_jacobian(Q) -> ((B, m), (B, m, n))``,
  ``errors(Q) -> (B,)`` equal to :meth:`Task.error` row by row (the axis task's
  error rejects a reversed axis).
- :func:`newton_project` ``(btask, Q0, ...) -> BatchProjection``: the batched
  twin of :func:`smm_pin.kinematics.newton.project` (pseudo-inverse steps, eq. 14), with a
  per-row step bound, a per-row distance budget, coordinates held fixed per row
  (projection onto M ∩ {q_i = const}), and clipping to the joint box.
  ``BatchProjection`` has ``q``, ``converged``, ``iterations``, ``error`` and
  ``distance``, one row per start; like :func:`~smm_pin.kinematics.newton.project`, a row
  is converged when its error is ≤ 10 · tol.
- :func:`batch_log3`: rotation vectors of (B, 3, 3) rotations (``pinocchio.log3``).

``Q`` is always (B, n), joint coordinates [rad / m]. A Newton step with the solve
costs about 1.5 µs per configuration (dh5, 2-core Xeon). :func:`newton_project`
splits more than :data:`BLOCK_ROWS` rows into equal blocks; below that, one block
per call is cheapest (each iteration of a block costs ~0.25 ms of interpreter
overhead however few rows are left in it).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter
from .angles import wrap_to_pi, wrapped_delta
from .batch import BatchKinematics
from .tasks import AxisTask, PoseTask, PositionTask, Task

__all__ = [
    "BLOCK_ROWS",
    "BatchProjection",
    "BatchTask",
    "batch_log3",
    "batch_task",
    "newton_project",
]

_AXES = {"x": 0, "y": 1, "z": 2}
#: Rows of one vectorised Newton block at most: larger blocks are split into equal parts,
#: which bounds the temporaries (a few MB). Up to this size, bigger blocks are cheaper:
#: the rows that do not converge iterate to the budget, and every iteration of a block
#: costs ~0.25 ms of interpreter overhead however few rows are left (on a 2-core Xeon,
#: the CA of ``ca-panda-axis`` spends ~20 % less in Newton with 4096–8192 than 1024).
BLOCK_ROWS = 8192


def _log3_soa(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors (3, B) of rotations (3, 3, B); see :func:`batch_log3`."""
    s = 0.5 * np.stack([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    c = np.clip(0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0), -1.0, 1.0)
    sn = np.sqrt(np.sum(s * s, axis=0))
    theta = np.arctan2(sn, c)
    t2 = theta * theta
    small = theta < 1e-4
    ratio = np.where(small, 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0, theta / np.where(small, 1, sn))
    w = ratio * s
    near_pi = np.nonzero(theta > np.pi - 1e-2)[0]
    if near_pi.size:
        rp, cp = r[:, :, near_pi], c[near_pi]
        sym = 0.5 * (rp + np.transpose(rp, (1, 0, 2))) - cp * np.eye(3)[:, :, None]
        k = np.argmax(np.stack([sym[0, 0], sym[1, 1], sym[2, 2]]), axis=0)
        cols = np.arange(near_pi.size)
        rows = sym[k, :, cols].T  # (3, P): (1 − c) n_k n
        n = rows / np.sqrt(np.maximum(rows[k, cols], 1e-300))
        n /= np.sqrt(np.sum(n * n, axis=0))
        sign = np.where(np.sum(n * s[:, near_pi], axis=0) < 0, -1.0, 1.0)
        w[:, near_pi] = sign * theta[near_pi] * n
    return w


def batch_log3(rot: ArrayLike) -> NDArray[np.float64]:
    """Rotation vectors of rotation matrices (batched ``pinocchio.log3``).

    Accurate at small angles (series) and near π (axis from the symmetric part).

    Args:
        rot: rotation matrices, shape (B, 3, 3).

    Returns:
        Rotation vectors θ·n, shape (B, 3), θ ∈ [0, π].
    """
    r = np.asarray(rot, dtype=float)
    return _log3_soa(np.moveaxis(r, 0, 2)).T.copy()


def _jlog3_soa(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Batched ``pinocchio.Jlog3`` from rotation vectors (3, B): (3, 3, B)."""
    theta = np.sqrt(np.sum(w * w, axis=0))
    small = theta < 1e-4
    ts = np.where(small, 1.0, theta)
    coef = np.where(
        small,
        1.0 / 12.0 + theta**2 / 720.0,
        1.0 / ts**2 - (1.0 + np.cos(ts)) / (2.0 * ts * np.sin(ts)),
    )
    z = np.zeros_like(theta)
    sk = np.array([[z, -w[2], w[1]], [w[2], z, -w[0]], [-w[1], w[0], z]])
    sk2 = np.einsum("ikb,kjb->ijb", sk, sk)
    return np.eye(3)[:, :, None] + 0.5 * sk + coef * sk2


class BatchTask:
    """Batched residual, Jacobian and error of a position, pose or axis task.

    Args:
        task: a :class:`~smm_pin.kinematics.tasks.PositionTask`,
            :class:`~smm_pin.kinematics.tasks.PoseTask` or
            :class:`~smm_pin.kinematics.tasks.AxisTask`.

    Attributes:
        task: the task; ``dim`` its dimension m; ``robot`` its robot;
        kinematics: the :class:`BatchKinematics` of the task frame.
    """

    def __init__(self, task: Task) -> None:
        if not isinstance(task, (PositionTask, PoseTask, AxisTask)):
            raise InvalidParameter(
                "task type", type(task).__name__, "PositionTask, PoseTask or AxisTask"
            )
        self.task = task
        self.robot = task.robot
        self.dim = task.dim
        self.kinematics = BatchKinematics(task.robot, task.frame)

    def _soa(
        self, qt: NDArray[np.float64], jacobian: bool = True
    ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
        """Residual (m, B) and Jacobian (m, n, B) of q (n, B)."""
        rot, pos, jac = self.kinematics._soa(qt, jacobian)
        t = self.task
        if isinstance(t, PositionTask):
            return pos - t.position[:, None], None if jac is None else jac[:3]
        if isinstance(t, PoseTask):
            r_err = np.einsum("li,ljb->ijb", t.placement.rotation, rot)
            w = _log3_soa(r_err)
            f = np.concatenate([pos - t.placement.translation[:, None], w])
            if jac is None:
                return f, None
            # Jlog3 · Rᵀ · J_ω
            rt_jw = np.einsum("lib,lnb->inb", rot, jac[3:])
            j_rot = np.einsum("ijb,jnb->inb", _jlog3_soa(w), rt_jw)
            return f, np.concatenate([jac[:3], j_rot])
        u = rot[:, _AXES[t.tool_axis]]  # (3, B)
        f = np.concatenate([pos - t.position[:, None], t._perp @ u])
        if jac is None:
            return f, None
        out = np.empty((5, jac.shape[1], jac.shape[2]))
        out[:3] = jac[:3]
        c = np.empty((3, u.shape[1]))
        for row, e in zip((3, 4), t._perp, strict=True):  # d(e·u)/dt = (u × e) · ω
            np.subtract(u[1] * e[2], u[2] * e[1], out=c[0])
            np.subtract(u[2] * e[0], u[0] * e[2], out=c[1])
            np.subtract(u[0] * e[1], u[1] * e[0], out=c[2])
            np.einsum("lb,lnb->nb", c, jac[3:], out=out[row])
        return f, out

    def _errors_soa(self, qt: NDArray[np.float64]) -> NDArray[np.float64]:
        t = self.task
        if isinstance(t, AxisTask):
            rot, pos, _ = self.kinematics._soa(qt, False)
            u = rot[:, _AXES[t.tool_axis]]
            return np.sqrt(
                np.sum((pos - t.position[:, None]) ** 2, axis=0)
                + np.sum((u - t.direction[:, None]) ** 2, axis=0)
            )
        f, _ = self._soa(qt, False)
        return np.sqrt(np.sum(f * f, axis=0))

    def _qt(self, q: ArrayLike) -> NDArray[np.float64]:
        return np.ascontiguousarray(self.kinematics._check(q).T)

    def residual_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Residuals (B, m) and Jacobians (B, m, n), as :meth:`Task.residual_and_jacobian`."""
        f, jac = self._soa(self._qt(q))
        return f.T.copy(), np.moveaxis(jac, 2, 0)

    def residual(self, q: ArrayLike) -> NDArray[np.float64]:
        """Residuals f(q), shape (B, m)."""
        return self._soa(self._qt(q), False)[0].T.copy()

    def errors(self, q: ArrayLike) -> NDArray[np.float64]:
        """:meth:`Task.error` of each row, shape (B,) (rejects a reversed axis)."""
        return self._errors_soa(self._qt(q))


def batch_task(task: Task) -> BatchTask:
    """The batched twin of ``task`` (see :class:`BatchTask`)."""
    return BatchTask(task)


@dataclass(frozen=True)
class BatchProjection:
    """Outcome of :func:`newton_project`, one row per start.

    Attributes:
        q: last iterates, periodic coordinates wrapped, shape (B, n).
        converged: True where ``error <= 10 * tol`` and no budget was exceeded, (B,).
        iterations: Newton steps taken per row, (B,).
        error: :meth:`Task.error` at the last iterate (‖f‖ there for an axis task's
            rows that did not converge, a lower bound), (B,).
        distance: wrap-around distance from the start [rad], (B,).
    """

    q: NDArray[np.float64]
    converged: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    error: NDArray[np.float64]
    distance: NDArray[np.float64]

    @classmethod
    def concatenate(cls, parts: list[BatchProjection]) -> BatchProjection:
        """One projection of consecutive blocks' projections (rows in order)."""
        return cls(
            q=np.concatenate([p.q for p in parts]),
            converged=np.concatenate([p.converged for p in parts]),
            iterations=np.concatenate([p.iterations for p in parts]),
            error=np.concatenate([p.error for p in parts]),
            distance=np.concatenate([p.distance for p in parts]),
        )


def _min_norm_steps(f: NDArray[np.float64], jac: NDArray[np.float64]) -> NDArray[np.float64]:
    """Newton steps −J⁺f, f (m, B), J (m, n, B) → (n, B), for full-row-rank J.

    Computes −Jᵀ (J Jᵀ + εI)⁻¹ f with a vectorised Cholesky factorisation
    (m ≤ 6, so loops over m are short and each operation spans the whole block);
    ε = 1e-14 · tr(J Jᵀ)/m only guards an exactly singular J (then the step is
    large and the caller's step bound and convergence test reject the row).
    """
    m = f.shape[0]
    a = np.empty((m, m, f.shape[1]))  # J Jᵀ: only the lower triangle is used
    for i in range(m):
        np.einsum("nb,jnb->jb", jac[i], jac[: i + 1], out=a[i, : i + 1])
    eps = 1e-14 * np.einsum("iib->b", a) / m + 1e-300
    low = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            acc = a[i, j] - _sum_products(low[i][:j], low[j][:j]) if j else a[i, j]
            if i == j:
                low[i][i] = np.sqrt(np.maximum(acc + eps, 1e-300))
            else:
                low[i][j] = acc / low[j][j]
    z = [None] * m
    for i in range(m):  # L z = f
        z[i] = ((f[i] - _sum_products(low[i][:i], z[:i])) if i else f[i]) / low[i][i]
    y = [None] * m
    for i in reversed(range(m)):  # Lᵀ y = z
        col = [low[k][i] for k in range(i + 1, m)]
        y[i] = ((z[i] - _sum_products(col, y[i + 1 :])) if i < m - 1 else z[i]) / low[i][i]
    return -np.einsum("inb,ib->nb", jac, np.stack(y))


def _sum_products(a: list[NDArray], b: list[NDArray]) -> NDArray:
    """Σ_k a_k b_k over two non-empty lists of equal-shape arrays, left to right."""
    out = a[0] * b[0]
    for x, y in zip(a[1:], b[1:], strict=True):
        out += x * y
    return out


def newton_project(
    btask: BatchTask,
    q0: ArrayLike,
    *,
    tol: float = 1e-12,
    max_iter: int = 30,
    max_step: float | ArrayLike | None = None,
    max_distance: float | ArrayLike | None = None,
    fixed: ArrayLike | None = None,
    clip: bool = True,
) -> BatchProjection:
    """Project B configurations onto the manifold at once (pseudo-inverse Newton, eq. 14).

    Each row iterates ``q ← q − J(q)⁺ f(q)`` (the least-norm correction; the
    pseudo-inverse is Jᵀ(JJᵀ)⁻¹ for a full-rank J) until ‖f(q)‖ ≤ ``tol``;
    finished rows drop out of the block. Rows that exceed their distance budget
    or produce a non-finite iterate stop and are reported not converged.

    Args:
        btask: the batched task.
        q0: starts, shape (B, n).
        tol: stop when ‖f(q)‖ ≤ tol [m / rad].
        max_iter: step budget per row.
        max_step: cap on each step's norm [rad], scalar or per row (B,).
        max_distance: give up when farther than this from the start [rad], scalar or
            (B,) (measured along the unwrapped iterates, so never shorter than the
            wrap-around distance).
        fixed: coordinates held at their start values: a per-row index (B,)
            (−1: none), or a boolean mask (B, n); the row then converges onto
            M ∩ {q_i = q0_i for the fixed i}.
        clip: clip bounded (non-periodic) coordinates to the joint limits after
            each step, so iterates never leave the joint box.

    Returns:
        The :class:`BatchProjection`.
    """
    if not (tol > 0) or max_iter < 1:
        raise InvalidParameter("tol / max_iter", (tol, max_iter), "tol > 0 and max_iter >= 1")
    robot = btask.robot
    q_start = np.array(q0, dtype=float, ndmin=2)
    b, n = q_start.shape
    if n != robot.nq:
        raise InvalidParameter("configuration block shape", q_start.shape, f"(B, {robot.nq})")

    def per_row(v: float | ArrayLike | None) -> NDArray[np.float64] | None:
        return None if v is None else np.broadcast_to(np.asarray(v, dtype=float), (b,))

    step_cap, dist_cap = per_row(max_step), per_row(max_distance)
    fx = None if fixed is None else np.asarray(fixed)
    if fx is not None:
        if fx.ndim == 2:
            if fx.shape != (b, n):
                raise InvalidParameter("fixed mask shape", fx.shape, f"({b}, {n})")
        else:
            fx = np.broadcast_to(fx.astype(int), (b,))
    if b > BLOCK_ROWS:  # rows are independent: equal blocks of at most BLOCK_ROWS

        def rows_of(v: NDArray | None, lo: int, hi: int) -> NDArray | None:
            return None if v is None else v[lo:hi]

        cuts = np.linspace(0, b, -(-b // BLOCK_ROWS) + 1).astype(int)
        return BatchProjection.concatenate(
            [
                newton_project(
                    btask,
                    q_start[lo:hi],
                    tol=tol,
                    max_iter=max_iter,
                    max_step=rows_of(step_cap, lo, hi),
                    max_distance=rows_of(dist_cap, lo, hi),
                    fixed=rows_of(fx, lo, hi),
                    clip=clip,
                )
                for lo, hi in pairwise(cuts.tolist())
            ]
        )
    col_mask = None
    if fx is not None:
        if fx.ndim == 2:
            col_mask = np.where(fx.T.astype(bool), 0.0, 1.0)
        else:
            rows = np.nonzero(fx >= 0)[0]
            col_mask = np.ones((n, b))
            col_mask[fx[rows], rows] = 0.0
    periodic = robot.periodic
    bounded = np.nonzero(~periodic)[0]
    every = slice(None) if bounded.size == n else bounded  # a view when all are bounded
    lo, hi = robot.lower[bounded, None], robot.upper[bounded, None]
    start_t = np.ascontiguousarray(q_start.T)
    qt = start_t.copy()  # each row's current iterate, written back when it leaves the block
    iters = np.zeros(b, dtype=np.int64)
    failed = np.zeros(b, dtype=bool)
    sq_norm = np.full(b, np.inf)  # ‖f‖² at each row's current iterate
    # the rows still iterating, and their iterates, start values and budgets, compacted
    active, qa = np.arange(b), qt.copy()
    start_a, cap_a = start_t, None if step_cap is None else step_cap.copy()
    dist2_a = None if dist_cap is None else dist_cap**2
    mask_a = col_mask

    def retain(sel: NDArray[np.bool_]) -> None:
        nonlocal active, qa, start_a, cap_a, dist2_a, mask_a
        active, qa = active[sel], qa[:, sel]
        if dist2_a is not None:
            start_a, dist2_a = start_a[:, sel], dist2_a[sel]
        if cap_a is not None:
            cap_a = cap_a[sel]
        if mask_a is not None:
            mask_a = mask_a[:, sel]

    for it in range(max_iter + 1):
        if active.size == 0:
            break
        f, jac = btask._soa(qa)
        sq = np.einsum("ib,ib->b", f, f)
        sq_norm[active] = sq
        keep = sq > tol * tol
        if not keep.all():
            qt[:, active[~keep]] = qa[:, ~keep]
            f, jac = f[:, keep], jac[:, :, keep]
            retain(keep)
        if active.size == 0 or it == max_iter:
            break
        if mask_a is not None:
            jac *= mask_a  # a fresh array: fixed coordinates get no step
        dq = _min_norm_steps(f, jac)
        if cap_a is not None:
            norm = np.sqrt(np.einsum("ib,ib->b", dq, dq))
            dq *= np.where(norm > cap_a, cap_a / np.maximum(norm, 1e-300), 1.0)
        q_new = qa + dq
        if clip and bounded.size:
            q_new[every] = np.clip(q_new[every], lo, hi)
        bad = ~np.all(np.isfinite(q_new), axis=0)
        if dist2_a is not None:  # iterates are not wrapped in the loop: plain differences
            d = q_new - start_a
            bad |= np.einsum("ib,ib->b", d, d) > dist2_a
        iters[active] += 1
        if bad.any():
            failed[active[bad]] = True  # their iterate stays the last finite one, qa
            qt[:, active[bad]] = qa[:, bad]
            q_new = q_new[:, ~bad]
            retain(~bad)
        qa = q_new
    qt[:, active] = qa
    q = qt.T.copy()
    q[:, periodic] = wrap_to_pi(q[:, periodic])
    err = np.sqrt(sq_norm)
    if isinstance(btask.task, AxisTask):  # ‖f‖ does not see a reversed axis: the true error
        near = np.nonzero(err <= 10.0 * tol)[0]
        err[near] = btask._errors_soa(np.ascontiguousarray(q[near].T))
    dist = np.linalg.norm(wrapped_delta(q, q_start, periodic), axis=1)
    converged = (err <= 10.0 * tol) & ~failed
    return BatchProjection(q=q, converged=converged, iterations=iters, error=err, distance=dist)
