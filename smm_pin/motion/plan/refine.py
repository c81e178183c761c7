"""Continuous refinement of the grid optimum on the manifolds.

The dynamic program's route hops between samples, so its length overestimates the
continuous optimum by up to about the resolution per step. Refinement minimises the
length L(q) = Σ_k ‖diag(w) · wrap(q_{k+1} − q_k)‖₂ (with the closing step on a cyclic
path) over configurations that stay on their waypoints' manifolds, starting from
the grid route, by iteratively reweighted least squares (IRLS, Weiszfeld's
scheme for sums of norms) in the manifolds' tangent spaces:

- at each q_k a tangent basis Φ_k (the null space of the task Jacobian, SVD);
- the weights ω_k = 1 / ‖diag(w) Δ_k‖ turn L into a quadratic
  Σ ω_k ‖diag(w) (Δ_k + Φ_{k+1} y_{k+1} − Φ_k y_k)‖², minimised over all y at once
  (one linear least-squares solve, dense up to :data:`DENSE_UNKNOWNS` unknowns, sparse
  normal equations beyond; a fixed start keeps y_0 = 0);
- the step q_k + α Φ_k y_k is projected back onto waypoint k's task by Newton
  (:func:`smm_pin.newton.project`), and accepted only when every bound still holds
  (task ≤ tol, joint limits, every step ≤ ``max_step``, collision-free segments when
  the robot has a collision model) and the length decreased; α halves otherwise.

When the whole-path step is refused (a step bound is active), one sweep of
single-waypoint moves (even waypoints, then odd ones, each against its fixed
neighbours, with the same acceptance rule) is taken instead. Every accepted
move decreases L, so the iteration is monotone and stops when an iteration
gains less than ``rtol`` · L (converged) or after ``max_iter`` iterations. It
finds a local optimum near the grid route; the grid route's choice among
components and homotopy classes is the dynamic program's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...kinematics.newton import project
from ...kinematics.tasks import Task

__all__ = ["DENSE_UNKNOWNS", "Refinement", "path_cost", "refine_path"]


@dataclass
class Refinement:
    """Outcome of :func:`refine_path`.

    Attributes:
        q: the refined configurations (K, n).
        cost: their length.
        start_cost: the length before refinement.
        iterations: iterations taken.
        converged: the last iteration gained less than ``rtol`` · cost.
        global_steps: iterations whose whole-path step was accepted.
        local_sweeps: iterations that fell back to single-waypoint moves.
    """

    q: NDArray[np.float64]
    cost: float
    start_cost: float
    iterations: int
    converged: bool
    global_steps: int
    local_sweeps: int


def path_cost(
    robot: object, q: NDArray[np.float64], weights: NDArray[np.float64], cyclic: bool
) -> float:
    """Σ ‖diag(w) · wrap(q[k+1] − q[k])‖₂ over the path (and the closing step when cyclic)."""
    nxt = np.roll(q, -1, axis=0) if cyclic else q[1:]
    d = robot.delta(nxt, q if cyclic else q[:-1])  # type: ignore[attr-defined]
    return float(np.linalg.norm(d * weights, axis=1).sum())


def _null_basis(task: Task, q: NDArray[np.float64]) -> NDArray[np.float64]:
    jac = task.jacobian(q)
    _, s, vt = np.linalg.svd(jac)
    rank = int(np.sum(s > 1e-8 * max(s[0], 1e-300)))
    return vt[rank:].T  # (n, r)


class _Path:
    """The path being refined, with the checks every move must pass."""

    def __init__(
        self,
        tasks: list[Task],
        q: NDArray[np.float64],
        max_step: float,
        weights: NDArray[np.float64],
        cyclic: bool,
        tol: float,
        segment_free: Callable[[NDArray, NDArray], bool] | None,
    ) -> None:
        self.tasks, self.q = tasks, q.copy()
        self.robot = tasks[0].robot
        self.max_step, self.weights, self.cyclic, self.tol = max_step, weights, cyclic, tol
        self.segment_free = segment_free
        self.k = q.shape[0]

    def steps(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Δ_k = wrap(q_{k+1} − q_k), (K − 1 or K, n)."""
        nxt = np.roll(q, -1, axis=0) if self.cyclic else q[1:]
        return self.robot.delta(nxt, q if self.cyclic else q[:-1])

    def cost(self, q: NDArray[np.float64]) -> float:
        return float(np.linalg.norm(self.steps(q) * self.weights, axis=1).sum())

    def neighbours(self, k: int) -> list[int]:
        out = []
        if k > 0 or self.cyclic:
            out.append((k - 1) % self.k)
        if k < self.k - 1 or self.cyclic:
            out.append((k + 1) % self.k)
        return out

    def moved(self, k: int, q_new: NDArray[np.float64], q: NDArray[np.float64]) -> bool:
        """True when q_new may replace q[k]: on the task, in limits, steps and segments ok."""
        if not bool(self.robot.within_limits(q_new)):
            return False
        near = self.neighbours(k)
        if any(np.abs(self.robot.delta(q_new, q[j])).max() > self.max_step for j in near):
            return False
        if self.robot.collisions is not None and not bool(self.robot.feasible(q_new)):
            return False
        if self.segment_free is not None:
            return all(self.segment_free(q[j], q_new) for j in near)
        return True

    def project(self, k: int, q0: NDArray[np.float64]) -> NDArray[np.float64] | None:
        proj = project(self.tasks[k], q0, tol=self.tol * 1e-3, max_iter=20)
        return proj.q if proj.converged and proj.error <= self.tol else None


def _global_step(path: _Path, fixed_first: bool) -> bool:
    """One whole-path IRLS step with backtracking; True when accepted."""
    q = path.q
    bases = [_null_basis(t, qk) for t, qk in zip(path.tasks, q, strict=True)]
    free = list(range(1 if fixed_first else 0, path.k))
    cols = {}
    total = 0
    for k in free:
        cols[k] = (total, total + bases[k].shape[1])
        total += bases[k].shape[1]
    if total == 0:
        return False
    y = _tangent_step(path, bases, cols, total)
    base_cost = path.cost(q)
    alpha = 1.0
    for _ in range(4):
        cand = q.copy()
        ok = True
        for k in free:
            lo, hi = cols[k]
            if hi == lo:
                continue
            p = path.project(k, q[k] + alpha * bases[k] @ y[lo:hi])
            if p is None:
                ok = False
                break
            cand[k] = p
        if ok and path.cost(cand) < base_cost and _valid(path, cand):
            path.q = cand
            return True
        alpha *= 0.5
    return False


#: Tangent unknowns up to which the whole-path step is a dense least-squares solve (the
#: minimum-norm solution); beyond, sparse normal equations with a tiny damping (long paths).
DENSE_UNKNOWNS = 400


def _tangent_step(
    path: _Path, bases: list[NDArray[np.float64]], cols: dict, total: int
) -> NDArray[np.float64]:
    """The IRLS step y (tangent coordinates of every free waypoint), one linear solve."""
    steps = path.steps(path.q)
    n = path.q.shape[1]
    w = path.weights
    rows_i, cols_i, vals, b = [], [], [], np.zeros(steps.shape[0] * n)
    for s in range(steps.shape[0]):
        omega = 1.0 / max(float(np.linalg.norm(steps[s] * w)), 1e-9)
        sw = np.sqrt(omega) * w
        b[s * n : (s + 1) * n] = -sw * steps[s]
        for k, sign in (((s + 1) % path.k, 1.0), (s, -1.0)):
            if k in cols:
                lo, hi = cols[k]
                block = sign * sw[:, None] * bases[k]
                rr, cc = np.meshgrid(
                    np.arange(s * n, (s + 1) * n), np.arange(lo, hi), indexing="ij"
                )
                rows_i.append(rr.ravel())
                cols_i.append(cc.ravel())
                vals.append(block.ravel())
    rows_a, cols_a, vals_a = (np.concatenate(x) for x in (rows_i, cols_i, vals))
    if total <= DENSE_UNKNOWNS:
        a = np.zeros((b.size, total))
        np.add.at(a, (rows_a, cols_a), vals_a)
        return np.linalg.lstsq(a, b, rcond=None)[0]
    from scipy.sparse import coo_matrix, identity
    from scipy.sparse.linalg import spsolve

    a = coo_matrix((vals_a, (rows_a, cols_a)), shape=(b.size, total)).tocsr()
    normal = (a.T @ a).tocsc()
    damping = 1e-12 * max(float(normal.diagonal().mean()), 1e-300)
    return np.asarray(spsolve(normal + damping * identity(total, format="csc"), a.T @ b))


def _valid(path: _Path, q: NDArray[np.float64]) -> bool:
    if not np.all(path.robot.within_limits(q)):
        return False
    if np.abs(path.steps(q)).max() > path.max_step:
        return False
    if path.robot.collisions is not None:
        if not np.all(path.robot.feasible(q)):
            return False
        if path.segment_free is not None:
            nxt = np.roll(q, -1, axis=0) if path.cyclic else q[1:]
            for qa, qb in zip(q if path.cyclic else q[:-1], nxt, strict=True):
                if not path.segment_free(qa, qb):
                    return False
    return True


def _local_sweep(path: _Path, fixed_first: bool) -> None:
    """Single-waypoint IRLS moves: even waypoints, then odd ones (and the last if it clashes)."""
    k_all = path.k
    colour = np.arange(k_all) % 2
    if path.cyclic and k_all % 2:
        colour[-1] = 2
    for c in range(3):
        for k in np.flatnonzero(colour == c):
            if k == 0 and fixed_first:
                continue
            _local_move(path, int(k))


def _local_move(path: _Path, k: int) -> None:
    q = path.q
    nb = path.neighbours(k)
    if not nb:
        return
    basis = _null_basis(path.tasks[k], q[k])
    if basis.shape[1] == 0:
        return
    w = path.weights
    lhs = np.zeros((basis.shape[1], basis.shape[1]))
    rhs = np.zeros(basis.shape[1])
    wb = w[:, None] * basis
    local = 0.0
    for j in nb:
        d = path.robot.delta(q[j], q[k])  # towards the neighbour
        norm = float(np.linalg.norm(d * w))
        local += norm
        omega = 1.0 / max(norm, 1e-9)
        lhs += omega * wb.T @ wb
        rhs += omega * wb.T @ (w * d)
    y = np.linalg.solve(lhs + 1e-12 * np.eye(lhs.shape[0]), rhs)
    alpha = 1.0
    for _ in range(5):
        p = path.project(k, q[k] + alpha * basis @ y)
        if p is not None:
            new_local = sum(float(np.linalg.norm(path.robot.delta(q[j], p) * w)) for j in nb)
            if new_local < local and path.moved(k, p, q):
                q[k] = p
                return
        alpha *= 0.5


def refine_path(
    tasks: list[Task],
    q: NDArray[np.float64],
    *,
    max_step: float,
    weights: NDArray[np.float64],
    cyclic: bool,
    fixed_first: bool,
    tol: float = 1e-10,
    rtol: float = 1e-6,
    max_iter: int = 200,
    segment_free: Callable[[NDArray, NDArray], bool] | None = None,
) -> Refinement:
    """Refine a valid path on the manifolds (see the module docstring).

    Args:
        tasks: one task per waypoint (K).
        q: the starting path (K, n), valid under every bound.
        max_step: the step bound [rad / m].
        weights: per-joint cost weights (n,).
        cyclic: the path closes (the step K − 1 → 0 counts and is bounded).
        fixed_first: q[0] does not move.
        tol: task error every moved configuration keeps [m / rad].
        rtol: stop when an iteration gains less than this fraction of the length.
        max_iter: iteration budget.
        segment_free: ``segment_free(qa, qb)``: the straight segment is collision-free
            (None: not checked; only with a collision model).

    Returns:
        The :class:`Refinement`.
    """
    path = _Path(tasks, q, max_step, weights, cyclic, tol, segment_free)
    start_cost = path.cost(path.q)
    cost = start_cost
    iterations, converged, n_global, n_local = 0, False, 0, 0
    while iterations < max_iter:
        iterations += 1
        if _global_step(path, fixed_first):
            n_global += 1
        else:
            _local_sweep(path, fixed_first)
            n_local += 1
        new = path.cost(path.q)
        gain = cost - new
        cost = new
        if gain <= rtol * max(cost, 1e-12):
            converged = True
            break
    return Refinement(path.q, cost, start_cost, iterations, converged, n_global, n_local)
