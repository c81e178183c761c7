"""Curve tracing for one-dimensional self-motion manifolds (r = 1, Burdick 1989).

From a seed, step along the oriented null-space direction t (predictor
q + α σ t), project with Newton (:func:`smm_pin.atlas.chart.chart_point`),
and accept under the atlas conditions C1 (‖q_i ⊖ (q + α σ t)‖ ≤ ε), C2
(|tᵀ t_i| ≥ cos θ), C3 (joint limits), non-singularity and, with a collision
model on the robot, freedom from collision (checked last; a collision is located
by bisection along the step, :mod:`smm_pin.atlas.collide`, and treated as a
limit); on failure α ← β α down to the floor α_min (default 0.01), where the
curve meets a boundary: a joint limit, a collision, a singularity, or the floor
itself (a warning with its configuration, :mod:`smm_pin.atlas.cuts`). A loop
that a collision cuts opens there: it is traced as an arc ended at the
collision boundary (both ends, when the cut region lies between them). The loop closes when
the seed lies ahead within one step (along t, normal deviation ≤ ε); an open
arc (ended by limits or singularities) is traced in both directions from the
seed. Each point is a chart with an interval domain, so the result carries
the same chart arrays as a 2-D atlas (:mod:`smm_pin.atlas`), plus
``curve_closed`` (one flag per component).
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..kinematics.angles import wrapped_delta
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from .atlas import limit_fraction
from .chart import MemoTask, chart_point, tangent_space
from .collide import COLLISION_RESOLUTION, CollisionGuard, step_boundary
from .cuts import DEFAULT_ALPHA_MIN, CutLog, cut_cause
from .index import ChartIndex
from .parameters import COUNTERS, TIMERS, check_parameters

__all__ = ["CurveBuilder"]


class CurveBuilder:
    """Traces the closed curves and arcs of a task with redundancy r = 1, seed by seed.

    Args:
        task: the task (n − m = 1).
        sigma: step length σ [rad].
        epsilon: C1 tolerance ε [rad].
        theta: C2 angle θ [rad].
        beta: step reduction factor β.
        alpha_min: the step floor: smallest step fraction before the curve ends
            (an end at the floor away from limits and singularities is a warning).
        max_charts: stop after this many points in all.
        tol: Newton tolerance on ‖f‖ [m / rad].
        collision_resolution: how closely a collision boundary is located along a
            step [rad] (used when ``task.robot.collisions`` is set).
    """

    def __init__(
        self,
        task: Task,
        *,
        sigma: float = 0.3,
        epsilon: float = 0.1,
        theta: float = math.pi / 6,
        beta: float = 0.8,
        alpha_min: float = DEFAULT_ALPHA_MIN,
        max_charts: int = 100_000,
        tol: float = 1e-12,
        collision_resolution: float = COLLISION_RESOLUTION,
    ) -> None:
        check_parameters(
            sigma=sigma,
            epsilon=epsilon,
            theta=theta,
            beta=beta,
            alpha_min=alpha_min,
            max_charts=max_charts,
        )
        self.task, self.robot = task, task.robot
        self._memo = MemoTask(task)
        self.periodic = self.robot.periodic
        self.bounded = ~self.periodic
        self.sigma, self.epsilon = float(sigma), float(epsilon)
        self.cos_theta = math.cos(theta)
        self.beta, self.alpha_min, self.max_charts = float(beta), float(alpha_min), int(max_charts)
        self.tol = float(tol)
        self.dim = 1
        # one entry per curve: (points, tangents, residuals, closed, end extents)
        self.curves: list[tuple[list, list, list, bool, tuple[float, float]]] = []
        self.index = ChartIndex(self.periodic)
        self.total = 0
        self.truncated = False
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.times = dict.fromkeys(TIMERS, 0.0)
        self.cuts = CutLog(self.alpha_min, self.sigma)
        self.guard = CollisionGuard(self.robot, collision_resolution)
        #: None, or a predicate on configurations (n,): False where the curve may not go
        #: (another finder component's territory, :mod:`smm_pin.atlas.partition`)
        self.owner = None

    def _step(
        self, q: NDArray[np.float64], t: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, float, float]:
        """One predictor–corrector step; returns (q_i, t_i, residual, last α) or Nones."""
        alpha, last, bound, singular, foreign = 1.0, 1.0, None, False, False
        bound_cause, hit = "limit", None  # what set ``bound``; the collision met
        counts, times = self.counts, self.times
        basis = t.reshape(-1, 1)
        while alpha >= self.alpha_min:
            last = alpha
            coords = np.array([alpha * self.sigma])
            t0 = time.perf_counter()
            p = chart_point(self._memo, q, basis, coords, tol=self.tol)
            t1 = time.perf_counter()
            times["projection"] += t1 - t0
            counts["projections"] += 1
            if not p.converged:
                counts["newton_failures"] += 1
                alpha *= self.beta
                continue
            if p.distance > self.epsilon:
                counts["c1_failures"] += 1
                alpha *= self.beta
                continue
            if self.bounded.any() and not self.robot.within_limits(p.q, tol=0.0):
                counts["limit_failures"] += 1
                frac = limit_fraction(
                    q, alpha * self.sigma * t, self.robot.lower, self.robot.upper, self.bounded
                )
                if bound is None or frac * alpha < bound:
                    bound, bound_cause = frac * alpha, "limit"
                alpha *= min(self.beta, 0.95 * frac) if frac > 0 else 0.0
                continue
            ts = tangent_space(self._memo, p.q)
            times["tangent"] += time.perf_counter() - t1
            if ts.basis is None:
                counts["singular"] += 1
                singular = True
                alpha *= self.beta
                continue
            t_new = ts.basis[:, 0]
            dot = float(t @ t_new)
            if abs(dot) < self.cos_theta:
                counts["c2_failures"] += 1
                alpha *= self.beta
                continue
            if self.owner is not None and not self.owner(p.q):
                counts["other_component_failures"] += 1
                foreign = True
                alpha *= self.beta
                continue
            if self.guard.active and not self.guard.free(p.q):
                counts["collision_failures"] += 1
                if hit is None:  # locate the boundary once per step
                    hit = step_boundary(self, q, basis, np.ones(1), alpha, p.q)
                    if bound is None or hit.alpha_free < bound:
                        bound, bound_cause = hit.alpha_free, "collision"
                    alpha = min(alpha * self.beta, 0.95 * hit.alpha_free)
                else:
                    alpha *= self.beta
                continue
            return p.q, (t_new if dot > 0 else -t_new), p.error, last
        counts["boundary_cuts"] += 1
        cause = cut_cause(bound_cause if bound is not None else None, foreign, singular)
        self.cuts.add(
            cause, q, t, boundary=self.guard.with_pair(hit) if cause == "collision" else None
        )
        d = last if bound is None else min(last, bound)
        return None, None, 0.0, min(max(d, self.alpha_min), self.beta)

    def _trace(
        self, q0: NDArray[np.float64], t0: NDArray[np.float64], budget: int
    ) -> tuple[list, list, list, bool, float]:
        """Trace from q0 along t0 until the loop closes, a boundary, or the budget."""
        pts, tans, res = [], [], []
        q, t = q0, t0
        while len(pts) < budget:
            if len(pts) >= 2:
                d0 = wrapped_delta(q0, q, self.periodic)
                s = float(t @ d0)
                if 0.0 < s <= self.sigma and float(np.linalg.norm(d0 - s * t)) <= self.epsilon:
                    return pts, tans, res, True, 0.0
            q_new, t_new, err, last = self._step(q, t)
            if q_new is None:
                return pts, tans, res, False, last * self.sigma
            pts.append(q_new)
            tans.append(t_new)
            res.append(err)
            q, t = q_new, t_new
        self.truncated = True
        return pts, tans, res, False, 0.0

    def add_seed(self, q: ArrayLike, *, residual: float | None = None) -> int:
        """Trace the curve through a seed on the manifold; returns the points added."""
        q0 = self.robot.wrap(np.asarray(q, dtype=float))
        if not self.guard.free(q0):
            self.counts["seed_collisions"] += 1
            return 0
        ts = tangent_space(self.task, q0)
        if ts.basis is None:
            self.counts["singular"] += 1
            return 0
        budget = self.max_charts - self.total - 1
        if budget < 0:
            self.truncated = True
            return 0
        t0 = ts.basis[:, 0]
        err0 = self.task.error(q0) if residual is None else residual
        fw, ft, fr, closed, end_f = self._trace(q0, t0, budget)
        pts, tans, res = [q0, *fw], [t0, *ft], [err0, *fr]
        ends = (0.0, end_f)
        if not closed and not self.truncated:
            bw, bt, br, _, end_b = self._trace(q0, -t0, budget - len(fw))
            pts = [*bw[::-1], *pts]
            tans = [-v for v in bt[::-1]] + tans
            res = [*br[::-1], *res]
            ends = (end_b, end_f)
        self.curves.append((pts, tans, res, closed, ends))
        t_idx = time.perf_counter()
        for p in pts:
            self.index.add(p)
        self.times["search"] += time.perf_counter() - t_idx
        self.total += len(pts)
        return len(pts)

    def covers(self, q: ArrayLike) -> bool:
        """True when q lies on a curve already traced (near a point, same sheet)."""
        return self.covering(q) >= 0

    def covering(self, q: ArrayLike) -> int:
        """Index (in ``index``) of the traced point that covers q (as :meth:`covers`), or −1."""
        q = np.asarray(q, dtype=float)
        dist, k = self.index.nearest(q)
        if k < 0 or dist > 1.5 * self.sigma:
            return -1
        centre = self.index.points[k]
        tan = self._tangents()[k].reshape(-1, 1)
        coords = tan.T @ wrapped_delta(q, centre, self.periodic)
        p = chart_point(self.task, centre, tan, coords, tol=self.tol)
        ok = p.converged and float(self.robot.distance(p.q, q)) <= 0.5 * self.epsilon
        return k if ok else -1

    def chart_bases(self) -> NDArray[np.float64]:
        """Unit tangents of the points as (K, n, 1) bases, in the order of ``index``."""
        return self._tangents()[:, :, None]

    def chart_labels(self) -> NDArray[np.int64]:
        """Component label of each point, in the order of ``index`` (as in :meth:`result`)."""
        order = sorted(range(len(self.curves)), key=lambda i: -len(self.curves[i][0]))
        rank = np.empty(len(order), dtype=np.int64)
        rank[order] = np.arange(len(order))
        parts = [np.full(len(c[0]), rank[i], dtype=np.int64) for i, c in enumerate(self.curves)]
        return np.concatenate(parts) if parts else np.empty(0, dtype=np.int64)

    def _tangents(self) -> NDArray[np.float64]:
        return np.array([t for c in self.curves for t in c[1]]).reshape(-1, self.robot.nq)

    def result(
        self, *, params: dict, seconds: float, extra_info: dict | None = None
    ) -> ManifoldSet:
        """Curves as a :class:`~smm_pin.manifold.ManifoldSet`, largest curve first."""
        n = self.robot.nq
        order = sorted(range(len(self.curves)), key=lambda i: -len(self.curves[i][0]))
        q_parts, t_parts, labels, res_all, edges, verts, closed_flags = [], [], [], [], [], [], []
        start = 0
        for label, ci in enumerate(order):
            pts, tans, res, closed, (end_b, end_f) = self.curves[ci]
            q = np.array(pts).reshape(-1, n)
            t = np.array(tans).reshape(-1, n)
            k = len(q)
            steps = np.einsum("kn,kn->k", wrapped_delta(q[1:], q[:-1], self.periodic), t[:-1])
            hi = np.append(0.5 * steps, end_f)
            lo = np.insert(-0.5 * steps, 0, -end_b)
            if closed and k > 1:
                close = float(t[-1] @ wrapped_delta(q[0], q[-1], self.periodic))
                hi[-1], lo[0] = 0.5 * close, -0.5 * close
            verts.append(np.column_stack([lo, hi]).reshape(-1, 1))
            idx = np.arange(start, start + k)
            edges.extend(zip(idx[:-1].tolist(), idx[1:].tolist(), strict=True))
            if closed and k > 2:
                edges.append((start, start + k - 1))
            q_parts.append(q)
            t_parts.append(t)
            labels.append(np.full(k, label, dtype=np.int64))
            res_all.extend(res)
            closed_flags.append(closed)
            start += k
        total = start
        q_all = np.concatenate(q_parts) if q_parts else np.empty((0, n))
        comp = np.concatenate(labels) if labels else np.empty(0, dtype=np.int64)
        arrays = {
            "chart_centres": q_all,
            "chart_bases": (np.concatenate(t_parts) if t_parts else np.empty((0, n))).reshape(
                -1, n, 1
            ),
            "chart_vertices": np.concatenate(verts) if verts else np.empty((0, 1)),
            "chart_vertex_offsets": np.arange(0, 2 * total + 1, 2, dtype=np.int64),
            "chart_edges": np.array(edges, dtype=np.int64).reshape(-1, 2),
            "chart_component": comp,
            "chart_boundary": np.zeros(total, dtype=bool),
            "chart_residual": np.array(res_all, dtype=np.float64),
            "curve_closed": np.array(closed_flags, dtype=bool),
        }
        if total:
            for label, ci in enumerate(order):
                if not self.curves[ci][3]:
                    first = int(np.flatnonzero(comp == label)[0])
                    last = int(np.flatnonzero(comp == label)[-1])
                    arrays["chart_boundary"][[first, last]] = True
        info = {
            "charts": total,
            "dimension": 1,
            "seeds_grown": len(self.curves),
            "edges": len(edges),
            "closed_curves": int(sum(closed_flags)),
            "open_curves": int(len(closed_flags) - sum(closed_flags)),
            "boundary_charts": int(arrays["chart_boundary"].sum()),
            "complete": not self.truncated and self.cuts.counts["floor"] == 0,
            **self.counts,
            **self.cuts.info(),
            **self.guard.info(),
            "seconds_projection": round(self.times["projection"], 6),
            "seconds_tangent": round(self.times["tangent"], 6),
            "seconds_search": round(self.times["search"], 6),
            "seconds_clipping": 0.0,
            "charts_per_second": round(total / seconds, 1) if seconds > 0 else None,
            **(extra_info or {}),
        }
        return ManifoldSet(
            q=q_all,
            component=comp,
            method="atlas",
            robot=self.robot.source,
            task=self.task.to_dict(),
            joint_names=list(self.robot.joint_names),
            params=params,
            seconds=seconds,
            max_residual=float(max(res_all, default=0.0)),
            locked_joints=list(self.robot.locked_joints),
            info=info,
            arrays=arrays,
        )
