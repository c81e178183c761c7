"""Self-motion loops of a pose task, traced from seeds by pseudo-arclength continuation.

A 7R arm holding a regular pose has a self-motion set of disjoint closed loops
in joint space (r = 1). :func:`trace_loops` follows each loop from a seed, all
loops at once (NumPy batches over the active tracks):

- **predictor**: a step of length ``h_i ≤ step`` along the unit tangent τ (the
  null vector of the task Jacobian J, oriented along the previous tangent);
- **corrector**: Newton on ``f(q) = 0, τ·(q − q_pred) = 0`` (the square system
  ``[J; τᵀ]``) to ‖f‖ ≤ :data:`NEWTON_TOL`;
- **step control**: a step is accepted when Newton converged in
  :data:`NEWTON_ITERS` iterations, every joint moved at most ``step`` and the
  tangent turned by at most :data:`MAX_TURN`; otherwise ``h_i`` halves (and grows
  back by 1.5 after each accepted step). A track whose step falls below
  :data:`MIN_STEP` stops there: a singular point (reported, ``failed``).
- **loops**: a track ends when its chord passes within :data:`HIT_FRACTION` ×
  ``step`` of its own seed (after :data:`MIN_CLOSE_STEPS` steps): its loop is
  closed. A track whose chord passes that close to another track's seed is on
  the same loop: of the two, the track of the lower seed index goes on, the other
  stops (its points are dropped). So each loop is traced once, from the first of
  its seeds.

Folds of a joint coordinate need no special care: the loop is followed by arc
length, not by a joint. Two distinct loops closer than ``HIT_FRACTION × step``
to a seed would be merged: a near-singular pose (the chord's sagitta at the
stated steps is ≈ κ h²/8, far below it for curvatures κ ≲ 10 rad⁻¹).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi

__all__ = [
    "HIT_FRACTION",
    "MAX_TURN",
    "MIN_CLOSE_STEPS",
    "MIN_STEP",
    "NEWTON_ITERS",
    "NEWTON_TOL",
    "TracedLoops",
    "trace_loops",
]

#: Corrector tolerance on ‖f(q)‖ [m / rad].
NEWTON_TOL = 1e-12
#: Corrector iterations per step at most.
NEWTON_ITERS = 8
#: Largest tangent turn across one accepted step [rad].
MAX_TURN = 0.3
#: A track stops when its step would fall below this [rad]: a singular point.
MIN_STEP = 1e-7
#: A chord within this fraction of the step of a seed passes through it.
HIT_FRACTION = 0.2
#: A track can close its loop only after this many steps.
MIN_CLOSE_STEPS = 3


@dataclass
class TracedLoops:
    """The loops :func:`trace_loops` traced.

    Attributes:
        loops: one array per loop, (L, n), consecutive points at most ``step``
            apart in every joint (unwrapped along the loop; the last point is
            within ``step`` of the first).
        seeds: the seed each loop starts from (index into the deduplicated seeds).
        failed: tracks that stopped at a singular point or ran out of steps
            (their loops are not in ``loops``).
        step: the step bound [rad].
        steps: accepted steps of every track (work done).
        seed_count: distinct seeds traced from.
    """

    loops: list[NDArray[np.float64]]
    seeds: list[int] = field(default_factory=list)
    failed: int = 0
    step: float = 0.0
    steps: int = 0
    seed_count: int = 0


def _null_vector(jac: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit null vectors of (A, n−1, n) Jacobians (the last right singular vector)."""
    return np.linalg.svd(jac)[2][:, -1, :]


def _tangent(jac: NDArray[np.float64], prev: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit null vectors of ``jac`` (A, n−1, n) oriented along ``prev`` (A, n)."""
    t = _null_vector(jac)
    sign = np.sign(np.einsum("ij,ij->i", t, prev))
    return t * np.where(sign == 0, 1.0, sign)[:, None]


def _correct(btask, q_pred, tau):
    """Newton on ``[f(q); τ·(q − q_pred)] = 0`` from ``q_pred``.

    A row is done when ‖f‖ ≤ :data:`NEWTON_TOL` at an iterate and the step taken
    from it is below :data:`NEWTON_TOL` ^ ½ (quadratic convergence: the next
    residual is far below the tolerance); its last Jacobian (at that iterate,
    within the step of the result) gives the new tangent.

    Returns:
        ``(q, converged, jac)``: the corrected rows (A, n), converged flags (A,)
        and each row's last Jacobian (A, n − 1, n).
    """
    q = q_pred.copy()
    done = np.zeros(q.shape[0], dtype=bool)
    jac_last = np.zeros((q.shape[0], q.shape[1] - 1, q.shape[1]))
    rows = np.arange(q.shape[0])
    small = math.sqrt(NEWTON_TOL)
    for _ in range(NEWTON_ITERS):
        f, jac = btask.residual_and_jacobian(q[rows])
        jac_last[rows] = jac
        g = np.einsum("ij,ij->i", tau[rows], q[rows] - q_pred[rows])
        m = np.concatenate([jac, tau[rows, None, :]], axis=1)
        rhs = np.concatenate([f, g[:, None]], axis=1)
        with np.errstate(all="ignore"):
            try:
                dq = np.linalg.solve(m, rhs[..., None])[..., 0]
            except np.linalg.LinAlgError:  # a singular system in the block: row by row
                dq = np.stack([np.linalg.lstsq(a, b, rcond=None)[0] for a, b in zip(m, rhs)])
        q[rows] -= dq
        fine = np.isfinite(q[rows]).all(axis=1)
        q[rows[~fine]] = q_pred[rows[~fine]]
        finished = fine & (np.linalg.norm(f, axis=1) <= NEWTON_TOL)
        finished &= np.abs(dq).max(axis=1) <= small
        done[rows[finished]] = True
        rows = rows[fine & ~finished]
        if rows.size == 0:
            break
    return q, done, jac_last


def _oriented(jac, prev):
    """Unit null vectors of ``jac`` (A, n−1, n) oriented along ``prev`` (A, n).

    Solves ``[J; prevᵀ] v = e_n`` (the null vector with ``prev · v = 1``); rows
    where that system is singular fall back to the SVD.
    """
    m = np.concatenate([jac, prev[:, None, :]], axis=1)
    e = np.zeros(prev.shape)
    e[:, -1] = 1.0
    with np.errstate(all="ignore"):
        try:
            v = np.linalg.solve(m, e[..., None])[..., 0]
        except np.linalg.LinAlgError:
            return _tangent(jac, prev)
    norm = np.linalg.norm(v, axis=1)
    bad = ~np.isfinite(norm) | (norm == 0)
    v[~bad] /= norm[~bad, None]
    if bad.any():
        v[bad] = _tangent(jac[bad], prev[bad])
    return v


def _chord_hits(q0, q1, seeds, radius) -> NDArray[np.bool_]:
    """(A, K): the chord q0→q1 of each track passes within ``radius`` of seed k (wrap-aware)."""
    d = q1 - q0  # (A, n), unwrapped chord
    a = wrap_to_pi(seeds[None, :, :] - q0[:, None, :])  # (A, K, n), nearest image
    dd = np.einsum("ij,ij->i", d, d)
    u = np.clip(np.einsum("ikj,ij->ik", a, d) / np.maximum(dd, 1e-300)[:, None], 0.0, 1.0)
    gap = a - u[..., None] * d[:, None, :]
    return np.einsum("ikj,ikj->ik", gap, gap) <= radius * radius


def trace_loops(
    btask, seeds: NDArray[np.float64], step: float, *, max_points: int = 200_000
) -> TracedLoops:
    """Trace the self-motion loop through each seed (see the module docstring).

    Args:
        btask: the batched pose task (:class:`~smm_pin.kinematics.batch_task.BatchTask`),
            m = n − 1.
        seeds: configurations on the manifold, (K, n) [rad] (‖f‖ ≤ 1e-10; duplicates
            within 1e-6 rad are traced once).
        step: largest move of any joint between consecutive points [rad].
        max_points: points per track at most (a track that reaches it fails).

    Returns:
        The loops, and how many tracks failed.
    """
    seeds = np.asarray(seeds, dtype=float).reshape(-1, btask.robot.nq)
    keep: list[int] = []
    for k in range(seeds.shape[0]):  # a few dozen seeds: a plain scan
        if not keep or np.abs(wrap_to_pi(seeds[keep] - seeds[k])).max(axis=1).min() > 1e-6:
            keep.append(k)
    seeds = seeds[keep]
    out = TracedLoops([], step=step, seed_count=int(seeds.shape[0]))
    if seeds.shape[0] == 0:
        return out
    k_all = seeds.shape[0]
    _, jac = btask.residual_and_jacobian(seeds)
    tau = _null_vector(jac)
    q = seeds.copy()
    h = np.full(k_all, step)
    alive = np.ones(k_all, dtype=bool)  # tracks still running
    dead = np.zeros(k_all, dtype=bool)  # stopped on another track's loop, or failed
    points: list[list[NDArray[np.float64]]] = [[seeds[k].copy()] for k in range(k_all)]
    count = np.ones(k_all, dtype=int)
    radius = HIT_FRACTION * step
    while alive.any():
        rows = np.flatnonzero(alive)
        q_pred = q[rows] + h[rows, None] * tau[rows]
        q_new, ok, jac = _correct(btask, q_pred, tau[rows])
        move = np.abs(q_new - q[rows]).max(axis=1)
        ok &= move <= step * (1.0 + 1e-9)
        tau_new = _oriented(jac, tau[rows])
        ok &= np.einsum("ij,ij->i", tau_new, tau[rows]) >= np.cos(MAX_TURN)
        failed_rows = rows[~ok]
        h[failed_rows] *= 0.5
        stuck = failed_rows[h[failed_rows] < MIN_STEP]
        alive[stuck] = False
        dead[stuck] = True
        out.failed += int(stuck.size)
        rows, q_prev, q_new, tau_new = rows[ok], q[rows[ok]], q_new[ok], tau_new[ok]
        if rows.size == 0:
            continue
        out.steps += int(rows.size)
        hits = _chord_hits(q_prev, q_new, seeds, radius)  # (A, K)
        own = hits[np.arange(rows.size), rows] & (count[rows] >= MIN_CLOSE_STEPS)
        hits[np.arange(rows.size), rows] = False
        plain = ~(hits.any(axis=1) | own)
        plain &= count[rows] + 1 < max_points
        for i in np.flatnonzero(plain):
            points[rows[i]].append(q_new[i])
        count[rows[plain]] += 1
        for i in np.flatnonzero(~plain):
            r = rows[i]
            others = np.flatnonzero(hits[i])
            if others.size and others.min() < r:  # r is on an earlier seed's loop
                alive[r] = False
                dead[r] = True
                continue
            for k in others:  # later seeds on r's loop: their tracks stop
                if not dead[k]:
                    alive[k] = False
                    dead[k] = True
            if own[i]:
                alive[r] = False  # closed
                continue
            points[r].append(q_new[i])
            count[r] += 1
            if count[r] >= max_points:
                alive[r] = False
                dead[r] = True
                out.failed += 1
        q[rows] = q_new
        tau[rows] = tau_new
        h[rows] = np.minimum(step, 1.5 * h[rows])
    for k in range(k_all):
        if not dead[k]:
            out.loops.append(np.array(points[k]))
            out.seeds.append(k)
    return out
