"""The automaton's transition rule: which face neighbours the manifold crosses into.

For a block of occupied cells with representatives x (on M) and their
candidate faces {q_i = b} (neighbour not yet occupied):

1. :func:`tangent_projectors` — P(x) = I − Jᵀ(JJᵀ)⁻¹J, the projector onto the
   tangent space (vectorised Cholesky of JJᵀ, m ≤ 6).
2. :func:`face_starts` — the cheap linear bound. The tangent plane
   T = x + range P meets the face plane in an (r−1)-flat; the face is kept
   only when that flat meets the face enlarged by a margin μ in the other
   coordinates (exact interval test for r = 1 and r = 2, a distance bound for
   r ≥ 3). The Newton start is the middle of the flat's segment inside the face
   itself when there is one (so clipped corners are entered), else inside the
   enlarged face.
3. :func:`face_tests` — the occupancy test: batched Newton onto M ∩ {q_i = b}
   (q_i held on the face plane). A converged point lies on the plane, so it is
   in the closures of both cells on either side of it, where it landed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..kinematics.batch_task import BatchTask, newton_project
from .grid import CellGrid

__all__ = ["face_starts", "face_tests", "tangent_projectors"]


def tangent_projectors(jac: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Tangent-space projectors and a near-singular mask.

    Args:
        jac: task Jacobians, shape (m, n, B) (batch last).

    Returns:
        P = I − Jᵀ(JJᵀ)⁻¹J, shape (n, n, B), and a mask (B,) of Jacobians whose
        Cholesky diagonal spans more than 10⁶ (rank about to drop).
    """
    m, n, _ = jac.shape
    a = np.einsum("inb,jnb->ijb", jac, jac)
    low = [[None] * m for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            acc = a[i, j] - sum(low[i][k] * low[j][k] for k in range(j))
            low[i][j] = np.sqrt(np.maximum(acc, 1e-300)) if i == j else acc / low[j][j]
    diag = np.stack([low[i][i] for i in range(m)])
    singular = diag.min(axis=0) < 1e-6 * diag.max(axis=0)
    y: list[NDArray] = []  # rows of L⁻¹ J
    for i in range(m):
        y.append((jac[i] - sum(low[i][k] * y[k] for k in range(i))) / low[i][i])
    ys = np.stack(y)
    return np.eye(n)[:, :, None] - np.einsum("iab,icb->acb", ys, ys), singular


def _segment(
    a0: NDArray, v: NDArray, flat: NDArray, lo: NDArray, hi: NDArray, others: NDArray
) -> tuple[NDArray, NDArray]:
    """Parameter range [s_min, s_max] of the line a0 + s v inside the box [lo, hi] (others)."""
    vs = np.where(flat, 1.0, v)
    s1, s2 = (lo - a0) / vs, (hi - a0) / vs
    inside = np.where((a0 >= lo) & (a0 <= hi), -np.inf, np.inf)
    smin = np.where(flat, inside, np.minimum(s1, s2))
    smax = np.where(flat, -inside, np.maximum(s1, s2))
    smin = np.where(others, smin, -np.inf).max(axis=1)
    smax = np.where(others, smax, np.inf).min(axis=1)
    return smin, smax


def face_starts(
    x: NDArray,
    lo: NDArray,
    proj: NDArray,
    singular: NDArray,
    axis: NDArray,
    plane: NDArray,
    side: NDArray,
    margin: NDArray,
    r: int,
    reach: float,
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Candidate mask and Newton starts for F faces at once.

    Args:
        x: representative of the face's cell, local coordinates (F, n).
        lo: lower corner of the face's cell (F, n).
        proj: tangent projector at x (n, n, F).
        singular: near-singular mask (F,): every face of such a cell is a candidate.
        axis: the face's normal axis i (F,).
        plane: the face plane's value b (F,).
        side: cell sides (n,).
        margin: enlargement μ of the face per coordinate (n,).
        r: manifold dimension n − m.
        reach: distance bound for r ≥ 3 [rad].

    Returns:
        Candidate mask (F,) and starts (F, n) with ``start[:, axis] = plane``.
    """
    f, n = x.shape
    rows = np.arange(f)
    others = np.arange(n)[None, :] != axis[:, None]
    hi = lo + side
    elo, ehi = lo - margin, hi + margin
    col = proj[:, axis, rows].T  # P e_i, (F, n)
    pii = col[rows, axis]
    ok_p = pii > 1e-12
    delta = plane - x[rows, axis]
    a0 = x + (delta / np.where(ok_p, pii, 1.0))[:, None] * col  # closest point of the flat to x
    if r == 1:
        cand = ok_p & np.all(~others | ((a0 >= elo) & (a0 <= ehi)), axis=1)
        start = a0
    elif r == 2:
        # the flat is the line a0 + s v, v ∝ a column of the rank-1 Π = P − P e eᵀ P / P_ii:
        # its largest diagonal entry's column (Π's diagonal and that column only)
        den = np.where(ok_p, pii, 1.0)
        dg = np.einsum("iib->bi", proj) - col * col / den[:, None]
        k = np.argmax(dg, axis=1)
        pk = proj[:, k, rows].T - col * col[rows, k][:, None] / den[:, None]
        v = pk / np.sqrt(np.maximum(dg[rows, k], 1e-300))[:, None]
        flat = np.abs(v) < 1e-12
        emin, emax = _segment(a0, v, flat, elo, ehi, others)
        fmin, fmax = _segment(a0, v, flat, lo, hi, others)
        cand = ok_p & (emin <= emax)
        with np.errstate(invalid="ignore"):
            mid = np.where(fmin <= fmax, 0.5 * (fmin + fmax), 0.5 * (emin + emax))
        start = a0 + np.where(cand, mid, 0.0)[:, None] * v
    else:
        cand = ok_p & (np.abs(delta) <= reach * np.sqrt(np.maximum(pii, 0.0)))
        start = np.clip(a0, elo, ehi)
    if singular.any():  # rank about to drop: test every face, from x moved onto the plane
        cand = cand | singular
        start = np.where(singular[:, None], np.clip(x, elo, ehi), start)
    start = np.array(start)
    start[rows, axis] = plane
    return cand, start


def face_tests(
    btask: BatchTask,
    grid: CellGrid,
    starts: NDArray,
    axis: NDArray,
    own: NDArray,
    other: NDArray,
    *,
    tol: float,
    step: float,
    reach: float,
) -> tuple[NDArray[np.int64], NDArray[np.float64], int]:
    """Occupancy tests: Newton onto M ∩ {q_axis = plane} from each start.

    Args:
        btask: the batched task.
        grid: the grid.
        starts: Newton starts on the face planes (T, n).
        axis: the tested face's axis (T,).
        own: index along ``axis`` of the tested cell (T,).
        other: index along ``axis`` of the neighbour across the face (T,).
        tol: residual tolerance [m / rad].
        step: Newton step bound [rad].
        reach: Newton distance budget [rad].

    Returns:
        Cell indices (2C, n) and representatives (2C, n) for the C converged
        points (each in the cells on both sides of its plane where it landed),
        and the Newton iterations spent.
    """
    pr = newton_project(
        btask, starts, tol=tol, max_iter=20, max_step=step, max_distance=reach, fixed=axis
    )
    ok = pr.converged
    p, ax = pr.q[ok], axis[ok]
    land = grid.index(p)
    rows = np.arange(p.shape[0])
    mine, theirs = land.copy(), land
    mine[rows, ax] = own[ok]
    theirs[rows, ax] = other[ok]
    return np.concatenate([mine, theirs]), np.concatenate([p, p]), int(pr.iterations.sum())
