"""Charts: local parametrisations of a self-motion manifold (paper §4, eqs. 15–18).

A chart C_c has a centre q_c on the manifold, an orthonormal tangent basis
Φ_c (n × r: the last r right-singular vectors of the task Jacobian), and a
domain P_c (:mod:`smm_pin.atlas.polytope`) in its tangent coordinates.

- φ_c(r) (:func:`chart_point`): the Newton projection
  (:func:`smm_pin.kinematics.newton.project`, pseudo-inverse steps, eq. 14) of
  q̂ = q_c + Φ_c r;
- φ_c⁻¹(q) (:func:`chart_coordinates`): Φ_cᵀ (q ⊖ q_c), the difference taken
  with wrap-around on periodic joints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack

from ..kinematics.angles import wrapped_delta
from ..kinematics.newton import Projection, project
from ..kinematics.tasks import Task
from .polytope import ChartDomain

__all__ = [
    "Chart",
    "MemoTask",
    "TangentSpace",
    "chart_coordinates",
    "chart_point",
    "principal_cosine",
    "tangent_space",
]

#: A configuration whose smallest task singular value is below this fraction of
#: the largest is singular: no chart is created there.
SINGULAR_RTOL = 1e-6


@dataclass
class Chart:
    """One chart of an atlas.

    Attributes:
        centre: q_c, shape (n,) [rad / m], on the manifold.
        basis: Φ_c, shape (n, r), orthonormal columns tangent at q_c.
        domain: P_c in tangent coordinates.
        boundary: True when the domain was cut by a boundary (joint limit,
            singularity, or a direction where no valid chart could be made).
    """

    centre: NDArray[np.float64]
    basis: NDArray[np.float64]
    domain: ChartDomain
    boundary: bool = False


class MemoTask:
    """A task proxy that remembers the last residual and Jacobian it computed.

    :func:`smm_pin.kinematics.newton.project` ends on a kinematics pass at the converged
    point, then asks for ``error`` there; the atlas then needs the Jacobian at
    the same point for the new tangent basis. The proxy answers both from that
    last pass (when the configuration is bit-for-bit the same), saving two
    Pinocchio passes per chart. ``error`` is reused only for tasks whose error
    is ‖f‖ (position, pose); others (the axis task) compute theirs.

    Args:
        task: the task to wrap.
    """

    def __init__(self, task: Task) -> None:
        self.task = task
        self.robot = task.robot
        self.dim = task.dim
        self.kind = task.kind
        self._plain_error = type(task).error is Task.error
        self._q: NDArray[np.float64] | None = None
        self._f: NDArray[np.float64] | None = None
        self._jac: NDArray[np.float64] | None = None

    def residual_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """As :meth:`Task.residual_and_jacobian`, remembered."""
        f, jac = self.task.residual_and_jacobian(q)
        self._q, self._f, self._jac = np.asarray(q), f, jac
        return f, jac

    def _same(self, q: ArrayLike) -> bool:
        # project() wraps its last iterate, which may change it by a rounding error
        # (x + π) − π ≠ x: equal within 1e-13 rad counts as the same configuration.
        if self._q is None:
            return False
        d = np.subtract(q, self._q, dtype=float).tolist()  # n floats: plain Python is cheaper
        return max(map(abs, d)) <= 1e-13

    def error_given_residual(self, q: ArrayLike, f: NDArray[np.float64]) -> float:
        """As :meth:`Task.error_given_residual` (delegated without ``__getattr__``)."""
        return self.task.error_given_residual(q, f)

    def error(self, q: ArrayLike) -> float:
        """As :meth:`Task.error`, from the last pass when q is the same."""
        if self._plain_error and self._same(q):
            return math.sqrt(float(self._f @ self._f))
        return self.task.error(q)

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """As :meth:`Task.jacobian`, from the last pass when q is the same."""
        if self._same(q):
            return self._jac
        return self.residual_and_jacobian(q)[1]

    def __getattr__(self, name: str):
        return getattr(self.task, name)


@dataclass(frozen=True)
class TangentSpace:
    """The tangent space of the manifold at a configuration.

    Attributes:
        basis: Φ, shape (n, r) with r = n − m, or None when singular.
        rank: numerical rank of J: singular values above ``rtol`` × the largest.
        conditioning: smallest / largest singular value of J.
        rtol: the relative threshold behind ``rank`` and the singular test.
    """

    basis: NDArray[np.float64] | None
    rank: int
    conditioning: float
    rtol: float = SINGULAR_RTOL

    @property
    def singular(self) -> bool:
        """True when J lost rank (no chart may be centred here)."""
        return self.basis is None


def tangent_space(
    task: Task | MemoTask, q: ArrayLike, *, singular_rtol: float = SINGULAR_RTOL
) -> TangentSpace:
    """Orthonormal tangent basis at q from the SVD of the task Jacobian (eq. 13).

    Args:
        task: the task.
        q: configuration (n,).
        singular_rtol: singular when σ_min < singular_rtol · σ_max.

    Returns:
        The :class:`TangentSpace`; ``basis`` is None when singular.
    """
    jac = task.jacobian(q)
    return tangent_from_jacobian(jac, singular_rtol=singular_rtol)


def tangent_from_jacobian(
    jac: NDArray[np.float64], *, singular_rtol: float = SINGULAR_RTOL
) -> TangentSpace:
    """:func:`tangent_space` from a Jacobian already computed (m, n)."""
    m = jac.shape[0]
    # LAPACK gesdd directly (what np.linalg.svd calls, without its per-call overhead)
    _, s, vt, info = lapack.dgesdd(jac)
    if info != 0:
        _, s, vt = np.linalg.svd(jac)
    sv = s.tolist()  # a handful of floats: plain Python from here
    top = sv[0] if sv and sv[0] > 0 else 0.0
    cond = sv[m - 1] / top if top > 0 and len(sv) >= m else 0.0
    # the rank with the same threshold as the singular test: singular ⇔ rank < m
    rank = sum(1 for v in sv[:m] if v >= singular_rtol * top) if top > 0 else 0
    if not math.isfinite(cond) or cond < singular_rtol:
        return TangentSpace(
            None, min(rank, m - 1), cond if math.isfinite(cond) else 0.0, singular_rtol
        )
    return TangentSpace(np.ascontiguousarray(vt[m:].T), rank, cond, singular_rtol)


def principal_cosine(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Cosine of the largest principal angle between span(a) and span(b), both (n, r).

    The smallest singular value of aᵀb (condition C2 of the paper, as corrected
    in docs/methods/atlas.md); closed forms for r ≤ 2.
    """
    m = a.T @ b
    r = m.shape[0]
    if r == 1:
        return abs(float(m[0, 0]))
    if r == 2:
        (p, q), (s, t) = m.tolist()
        fro = p * p + q * q + s * s + t * t
        det = p * t - q * s
        disc = max(fro * fro - 4.0 * det * det, 0.0)
        return math.sqrt(max(0.5 * (fro - math.sqrt(disc)), 0.0))
    return float(np.linalg.svd(m, compute_uv=False)[-1])


def chart_point(
    task: Task | MemoTask,
    centre: NDArray[np.float64],
    basis: NDArray[np.float64],
    coords: ArrayLike,
    *,
    tol: float = 1e-12,
    max_iter: int = 20,
    max_distance: float | None = None,
) -> Projection:
    """φ_c(r): project q_c + Φ_c r onto the manifold (eqs. 15–16).

    Args:
        task: the task.
        centre: q_c (n,).
        basis: Φ_c (n, r).
        coords: r, shape (r,) [rad].
        tol: Newton tolerance on ‖f‖ [m / rad].
        max_iter: Newton step budget.
        max_distance: give up when an iterate strays farther than this from
            q_c + Φ_c r [rad] (condition C1 would reject it anyway).

    Returns:
        The :class:`~smm_pin.kinematics.newton.Projection`; its ``distance`` is
        ‖q_i ⊖ (q_c + Φ_c r)‖, the quantity of condition C1.
    """
    q_hat = centre + basis @ np.asarray(coords, dtype=float)
    return project(task, q_hat, tol=tol, max_iter=max_iter, max_distance=max_distance)


def chart_coordinates(
    periodic: NDArray[np.bool_],
    centre: NDArray[np.float64],
    basis: NDArray[np.float64],
    q: ArrayLike,
) -> NDArray[np.float64]:
    """φ_c⁻¹(q) = Φ_cᵀ (q ⊖ q_c), wrap-around on periodic joints (eq. 18), shape (r,)."""
    return basis.T @ wrapped_delta(q, centre, periodic)
