"""Closed-form IK of the paper's 5-DOF arm (``dh5``) for the sweep: q4, q5 swept.

With the paper's equations, typos corrected (paper §2; docs/methods/sweep.md): for given (q4, q5),

    a' = 1 + cos q4 + cos(q4+q5),   b' = sin q4 + sin(q4+q5)
    A  = ±√(16(x²+y²) − b'²)                  (eq. 10, the 4 inside the root)
    cos q3 = (A² + 16z² − 1 − a'²) / (2a')     (2R arm, links 1 and a')
    q2 = atan2(4z, A) − atan2(a' sin q3, 1 + a' cos q3)
    q1 = atan2(b'x + Ay, Ax − b'y) = atan2(y, x) + atan2(b', A)

so up to four branches per cell, numbered ``b = 2·[A < 0] + [q3 < 0]``:
0 = (+A, +q3), 1 = (+A, −q3), 2 = (−A, +q3), 3 = (−A, −q3). The four share
their validity (A² ≥ 0 and |cos q3| ≤ 1 do not depend on the signs), and
they meet pairwise on two folds:

- margin 0, ``A² = 16(x²+y²) − b'²``: at A = 0 the ±A branches coincide
  (pairs 0–2 and 1–3);
- margin 1, ``4a'² − (A² + 16z² − 1 − a'²)²`` (= 4a'²(1 − cos² q3)): at
  |cos q3| = 1 the ±q3 branches coincide (pairs 0–1 and 2–3).

Per grid row, cos/sin of q4 are computed once; per column, cos/sin of q5;
cos/sin(q4+q5) follow by the addition formulas, so a cell costs a few
multiply-adds for its margins and, when valid, two square roots, one arccos and
three atan2 for all four branches.

Degenerate targets: on the base axis (x = y = 0) q1 is free and (q4, q5) do
not parametrise the manifold: :class:`~smm_pin.exceptions.InvalidTarget`.

Near the axis (ρ = √(x² + y²) small) a cell (q4, q5) has a solution only where
|b'| ≤ 4ρ (A = ±√(16ρ² − b'²) must be real): a strip around the curve b' = 0
whose full width across the curve is at least 8ρ/|∇b'| ≥ 8ρ/√5 (|∇b'|² =
(cos q4 + cos(q4+q5))² + cos²(q4+q5) ≤ 5), while q1 turns through a half-turn
across it. The grid clustering joins a strip's cells only when it is at least
two grid steps h = 2π/(N − 1) wide, so the sweep refuses (``check_resolution``)
targets with ρ < ρ_min(N) = (√5/4)·h (0.0117 m at N = 300, 0.0035 m at
N = 1000) and names ``ca`` / ``hybrid --finder ca`` and the N that would
resolve it. Measured at [ρ, 0, 0.3] (truth 2 components): N = 300 is right for
ρ/h ≥ 0.48 and wrong for ρ/h ≤ 0.24 (3, 4, 94 components at ρ = 5, 2, 1 mm);
N = 1000 right for ρ/h ≥ 0.79, wrong at 0.32 and 0.16.
Beyond the reach of 1 m the manifold is empty (a stated reason, no error).
Cells with a' = 0 exactly (q3 undefined) are invalid. A target with
1 ≤ 16‖p‖² ≤ 4 and 16z² ≤ 1 has a manifold that passes through a' = 0 at up to
four (q4, q5) points, each carrying a whole circle of q3 (:meth:`Dh5Plugin.junctions`):
the grid clustering joins the branches there, refinement adds the circles, and
``info["warnings"]`` says so.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidTarget
from .plugin import GridSolutions, Solutions, SweepPlugin

__all__ = ["AXIS_TOL", "BLOCK_CELLS", "Dh5Plugin", "NEAR_AXIS_FACTOR", "REACH"]

#: Reach of the arm: four links of 0.25 m [m].
REACH = 1.0
#: A target closer than this to the base axis counts as on it [m].
AXIS_TOL = 1e-9
#: The sweep resolves ρ ≥ NEAR_AXIS_FACTOR · grid step (√5/4: the strip ≥ two cells).
NEAR_AXIS_FACTOR = math.sqrt(5.0) / 4.0

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_PI_BELOW = math.nextafter(math.pi, 0.0)
#: Cells per sub-block of :meth:`Dh5Plugin.solve_grid` (temporaries stay in cache).
BLOCK_CELLS = 16384


def _wrap_(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap angles in [−3π, 3π) to [−π, π), in place (two conditional shifts)."""
    x -= _TWO_PI * (x >= _PI)
    x += _TWO_PI * (x < -_PI)
    return x


class Dh5Plugin(SweepPlugin):
    """The 5-DOF arm of the paper (Table 1): position task, q4 and q5 swept."""

    name = "dh5"
    description = "5-DOF arm of Fabregat-Jaén et al. 2025 (Table 1); q4, q5 swept, 4 branches"
    task_kinds = ("position",)
    n_joints = 5
    swept = (3, 4)
    n_branches = 4
    folds = (((0, 2), (1, 3)), ((0, 1), (2, 3)))

    def forward(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """End-effector position, paper eq. (4) [m], shape (P, 3)."""
        q = np.asarray(q, dtype=float).reshape(-1, 5)
        q1, q2, q3, q4, q5 = q.T
        ap = 1.0 + np.cos(q4) + np.cos(q4 + q5)
        bp = np.sin(q4) + np.sin(q4 + q5)
        big_a = ap * np.cos(q2 + q3) + np.cos(q2)
        x = (np.cos(q1) * big_a + bp * np.sin(q1)) / 4.0
        y = (np.sin(q1) * big_a - bp * np.cos(q1)) / 4.0
        z = (ap * np.sin(q2 + q3) + np.sin(q2)) / 4.0
        return np.stack([x, y, z], axis=1)

    def check_target(self, target: NDArray[np.float64]) -> str | None:
        """Raise on the base axis; return a reason when out of reach."""
        x, y, z = (float(v) for v in target)
        if math.hypot(x, y) < AXIS_TOL:
            raise InvalidTarget(
                [x, y, z],
                "a position off the base axis (x² + y² > 0) for the dh5 sweep: on the axis "
                "q1 is free and (q4, q5) do not parametrise the manifold; use the atlas or "
                "ca method",
            )
        dist = math.hypot(x, y, z)  # no overflow to inf at 1e308
        if dist > REACH:
            return (
                f"unreachable: the target is {dist:.6g} m from the base, beyond the arm's "
                f"reach of {REACH:g} m"
            )
        return None

    def check_resolution(self, target: NDArray[np.float64], n: int) -> None:
        """Refuse ρ = √(x² + y²) < (√5/4)·2π/(N − 1): the valid strip is under two cells wide."""
        x, y, z = (float(v) for v in target)
        rho = math.hypot(x, y)
        h = _TWO_PI / (n - 1)
        rho_min = NEAR_AXIS_FACTOR * h
        if rho < rho_min:
            n_needed = math.ceil(1 + NEAR_AXIS_FACTOR * _TWO_PI / rho)
            more = f", or --n {n_needed} or more" if n_needed <= 100_000 else ""
            raise InvalidTarget(
                [x, y, z],
                f"a target farther from the base axis for the N = {n} dh5 sweep: it is "
                f"{rho:.3g} m from the axis and the grid resolves only ρ ≥ (√5/4)·2π/(N − 1) "
                f"= {rho_min:.3g} m (the solution strip |b'| ≤ 4ρ is under two cells wide); "
                f"use smm ca dh5 (or smm hybrid dh5 --finder ca){more}",
            )

    def junctions(self, target):
        """The points (q4, q5) where a' = 0 and a circle of q3 lies on the manifold.

        With u = e^{i q4}(1 + e^{i q5}) = (a' − 1) + i b', a' = 0 and
        b'² = 16‖p‖² − 1 give cos q5 = (b'² − 1)/2 and
        q4 = atan2(b', −1) − q5/2: up to four points, when 1 ≤ 16‖p‖² ≤ 4 and
        16z² ≤ 1. Over each, the branches of one sign of A meet (all q3).
        """
        x, y, z = (float(v) for v in target)
        beta2 = 16.0 * (x * x + y * y + z * z) - 1.0
        if not (0.0 <= beta2 <= 3.0 and 16.0 * z * z <= 1.0):
            return []
        beta = math.sqrt(beta2)
        q5_abs = math.acos(min(1.0, max(-1.0, (beta2 - 1.0) / 2.0)))
        groups = ((0, 1), (2, 3)) if 16.0 * z * z < 1.0 else ((0, 1, 2, 3),)
        out = []
        for bp in sorted({beta, -beta}):
            for q5 in sorted({q5_abs, -q5_abs}):
                q4 = math.atan2(bp, -1.0) - q5 / 2.0
                out.append((_wrap_(np.array([q4, q5])), groups))
        return out

    def junction_points(self, target, params, count):
        """The q3 circles over a junction, one per sign of A: shape (2, count, 5)."""
        x, y, z = (float(v) for v in target)
        q4, q5 = (float(v) for v in params)
        bp = math.sin(q4) + math.sin(q4 + q5)
        big_a = math.sqrt(max(0.0, 16.0 * (x * x + y * y) - bp * bp))
        theta = math.atan2(y, x)
        q3 = np.linspace(-math.pi, math.pi, count, endpoint=False)
        out = np.empty((2, count, 5))
        for g, sign in enumerate((1.0, -1.0)):
            out[g, :, 0] = theta + math.atan2(bp, sign * big_a)
            out[g, :, 1] = math.atan2(4.0 * z, sign * big_a)
            out[g, :, 2] = q3
            out[g, :, 3] = q4
            out[g, :, 4] = q5
        return _wrap_(out.reshape(-1)).reshape(2, count, 5)

    def warnings(self, target: NDArray[np.float64]) -> list[str]:
        """Say when the manifold passes through a' = 0, where q3 is free."""
        js = self.junctions(target)
        if not js:
            return []
        where = ", ".join(f"({p[0]:.4f}, {p[1]:.4f})" for p, _ in js)
        return [
            f"the manifold passes through a' = 0 at (q4, q5) = {where}: there a circle of q3 "
            "lies over one (q4, q5) point, which the grid does not sample; the grid "
            "clustering joins the branches that meet there, refine adds the circles"
        ]

    # -- the closed form ---------------------------------------------------------------
    @staticmethod
    def _margins(target, c4, s4, c45, s45):
        """a', b', A², the 2R numerator and the two fold flags (broadcast shapes)."""
        x, y, z = (float(v) for v in target)
        ap = c45 + (1.0 + c4)
        bp = s45 + s4
        a2 = 16.0 * (x * x + y * y) - bp * bp
        num = (a2 + (16.0 * z * z - 1.0)) - ap * ap
        return ap, bp, a2, num

    @staticmethod
    def _branches(target, ap, bp, a2, num, q4, q5, q: NDArray[np.float64]) -> None:
        """Write the four branches of M valid cells into ``q`` (M, 4, 5)."""
        x, y, z = (float(v) for v in target)
        big_a = np.sqrt(a2)
        c3 = num / (2.0 * ap)
        np.clip(c3, -1.0, 1.0, out=c3)
        q3 = np.arccos(c3)
        s3 = np.sqrt(1.0 - c3 * c3)
        psi = np.arctan2(ap * s3, ap * c3 + 1.0)
        phi = np.arctan2(4.0 * z, big_a)
        alpha = np.arctan2(bp, big_a)
        theta = math.atan2(y, x)
        # q1 = theta + alpha (+A) or theta + pi - alpha (-A); each lies in [theta - pi, theta + pi]
        # or [theta, theta + 2 pi], so one conditional shift wraps it.
        q1p = alpha + theta
        q1p += _TWO_PI * (q1p < -_PI) if theta < 0.0 else -_TWO_PI * (q1p >= _PI)
        q1m = (theta + _PI) - alpha
        q1m -= _TWO_PI * (q1m >= _PI)
        phim = (_PI if z >= 0.0 else -_PI) - phi
        q[:, 0, 0] = q1p
        q[:, 1, 0] = q1p
        q[:, 2, 0] = q1m
        q[:, 3, 0] = q1m
        q[:, 0, 1] = _wrap_(phi - psi)
        q[:, 1, 1] = _wrap_(phi + psi)
        q[:, 2, 1] = _wrap_(phim - psi)
        q[:, 3, 1] = _wrap_(phim + psi)
        np.minimum(q3, _PI_BELOW, out=q3)  # arccos(-1) = pi is the angle -pi: keep [-pi, pi)
        q[:, 0, 2] = q3
        q[:, 2, 2] = q3
        np.negative(q3, out=q3)
        q[:, 1, 2] = q3
        q[:, 3, 2] = q3
        q[:, :, 3] = q4[:, None]
        q[:, :, 4] = q5[:, None]

    def solve(self, target: NDArray[np.float64], params: NDArray[np.float64]) -> Solutions:
        """All four branches at M (q4, q5) pairs, shape (M, 2) [rad]; margins (A², m3)."""
        params = np.asarray(params, dtype=float).reshape(-1, 2)
        q4 = _wrap_(params[:, 0].copy())
        q5 = _wrap_(params[:, 1].copy())
        c4, s4 = np.cos(q4), np.sin(q4)
        c45, s45 = np.cos(q4 + q5), np.sin(q4 + q5)
        ap, bp, a2, num = self._margins(target, c4, s4, c45, s45)
        m3 = 4.0 * ap * ap - num * num
        ok = (a2 >= 0.0) & (m3 >= 0.0) & (ap != 0.0)
        q = np.full((params.shape[0], 4, 5), np.nan)
        if ok.any():
            sub = np.empty((int(ok.sum()), 4, 5))
            self._branches(target, ap[ok], bp[ok], a2[ok], num[ok], q4[ok], q5[ok], sub)
            q[ok] = sub
        valid = np.repeat(ok[:, None], 4, axis=1)
        return Solutions(q, valid, np.stack([a2, m3], axis=1))

    def solve_grid(self, target, axes, out=None) -> GridSolutions:
        """All branches on a q4 × q5 block: q4 terms once per row, q5 terms once per column.

        Rows are processed in sub-blocks of about :data:`BLOCK_CELLS` cells so
        the temporaries stay in cache; ``q`` is written into ``out`` when given.
        """
        q4, q5 = (np.asarray(a, dtype=float) for a in axes)
        rows, cols = q4.size, q5.size
        total = rows * cols
        if out is None or out.size < total * 20:
            out = np.empty(total * 20)
        c4a, s4a = np.cos(q4), np.sin(q4)
        c5, s5 = np.cos(q5)[None, :], np.sin(q5)[None, :]
        q4w = _wrap_(q4.copy())
        q5w = _wrap_(q5.copy())
        fold_ok = np.empty((2, total), dtype=bool)
        cells_parts = []
        m = 0
        step = max(1, BLOCK_CELLS // max(cols, 1))
        for r0 in range(0, rows, step):
            r1 = min(r0 + step, rows)
            c4, s4 = c4a[r0:r1, None], s4a[r0:r1, None]
            c45 = c4 * c5
            c45 -= s4 * s5
            s45 = s4 * c5
            s45 += c4 * s5
            ap, bp, a2, num = self._margins(target, c4, s4, c45, s45)
            f0 = a2 >= 0.0
            f1 = np.abs(num) <= 2.0 * np.abs(ap)  # 1 - cos² q3 >= 0, without dividing by a'
            ok = f0 & f1
            ok &= ap != 0.0
            fold_ok[0, r0 * cols : r1 * cols] = f0.reshape(-1)
            fold_ok[1, r0 * cols : r1 * cols] = f1.reshape(-1)
            idx = np.flatnonzero(ok)
            if idx.size == 0:
                continue
            r, c = np.divmod(idx, cols)
            k = idx.size
            block = out[m * 20 : (m + k) * 20].reshape(k, 4, 5)
            self._branches(
                target,
                ap.reshape(-1)[idx],
                bp.reshape(-1)[idx],
                a2.reshape(-1)[idx],
                num.reshape(-1)[idx],
                q4w[r0 + r],
                q5w[c],
                block,
            )
            cells_parts.append(idx + r0 * cols)
            m += k
        cells = np.concatenate(cells_parts) if cells_parts else np.zeros(0, dtype=np.intp)
        q = out[: m * 20].reshape(m, 4, 5)
        valid = np.ones((m, 4), dtype=bool)
        return GridSolutions((rows, cols), fold_ok, cells, q, valid)
