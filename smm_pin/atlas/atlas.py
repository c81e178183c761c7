"""The atlas loop: Henderson's multiple-parameter continuation (Jaillet & Porta).

:class:`AtlasBuilder` grows an atlas of charts (:mod:`smm_pin.atlas.chart`)
from one or more seeds. Each chart owns a domain P_c (initially the cube
around the ball of radius σ). While some chart has a vertex v of P_c outside
the ball, a candidate r = α σ v/‖v‖ is mapped to q_i = φ_c(r) and accepted when

- (C1) ‖q_i ⊖ (q_c + Φ_c r)‖ ≤ ε (the paper's sign typo corrected),
- (C2) the cosine of the largest principal angle between the tangent spaces
  at q_c and q_i is ≥ cos θ,
- (C3) q_i is inside the limits of every bounded joint,
- q_i is not singular (rank J = m) and Newton converged;

otherwise α ← β α (for a limit violation, at once to the fraction of the
step that stays inside) until α < α_min, where the chart's domain is cut by
the half-space v̂·x ≤ α σ: the chart meets a boundary and stops there.
A new chart C_i and every chart C_j whose centre lies within 2σ (on the same
sheet: normal deviation ≤ 2ε) cut each other's domains by the bisectors
2 xᵀ r ≤ ‖r‖² (eq. 22 as an inequality) and become adjacent.

Neighbour search uses :class:`~smm_pin.atlas.index.ChartIndex`, a
wrap-around k-d tree rebuilt in batches. The result arrays are documented in
:mod:`smm_pin.atlas`.
"""

from __future__ import annotations

import math
import time
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..angles import wrapped_delta
from ..exceptions import InvalidParameter
from ..manifold import ManifoldSet
from ..tasks import Task
from .chart import Chart, MemoTask, chart_point, principal_cosine, tangent_space
from .polytope import Polygon, make_domain

__all__ = ["AtlasBuilder", "check_parameters", "limit_fraction"]


def check_parameters(
    *, sigma: float, epsilon: float, theta: float, beta: float, alpha_min: float, max_charts: int
) -> None:
    """Validate the continuation parameters; raises :class:`InvalidParameter`."""
    for name, v in (("sigma", sigma), ("epsilon", epsilon)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InvalidParameter(name, v, "a finite number > 0 [rad]")
    if not (isinstance(theta, (int, float)) and 0 < theta < math.pi / 2):
        raise InvalidParameter("theta", theta, "an angle in (0, π/2) [rad]")
    if not (isinstance(beta, (int, float)) and 0 < beta < 1):
        raise InvalidParameter("beta", beta, "a factor in (0, 1)")
    if not (isinstance(alpha_min, (int, float)) and 0 < alpha_min < 1):
        raise InvalidParameter("alpha_min", alpha_min, "a factor in (0, 1)")
    if isinstance(max_charts, bool) or not isinstance(max_charts, (int, np.integer)):
        raise InvalidParameter("max_charts", max_charts, "an integer ≥ 1")
    if max_charts < 1:
        raise InvalidParameter("max_charts", max_charts, "an integer ≥ 1")


def limit_fraction(
    q0: NDArray[np.float64],
    step: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    bounded: NDArray[np.bool_],
) -> float:
    """Largest t ∈ [0, 1] with q0 + t·step inside the limits of the bounded joints."""
    t = 1.0
    for k in np.flatnonzero(bounded & (step != 0.0)):
        lim = upper[k] if step[k] > 0 else lower[k]
        t = min(t, max((lim - q0[k]) / step[k], 0.0))
    return t


class AtlasBuilder:
    """Grows atlases of charts on the manifold of a task, seed by seed.

    Args:
        task: the task (manifold dimension r = n − m ≥ 1; r = 1 works but
            :mod:`smm_pin.atlas.curve` is the faster tracer).
        sigma: chart radius σ [rad].
        epsilon: C1 tolerance ε [rad].
        theta: C2 angle θ [rad].
        beta: step reduction factor β.
        alpha_min: smallest step fraction before a direction is a boundary.
        max_charts: stop once the atlas has this many charts.
        tol: Newton tolerance on ‖f‖ [m / rad].
        general_polytope: use the general polytope even for r = 2.
    """

    def __init__(
        self,
        task: Task,
        *,
        sigma: float = 0.3,
        epsilon: float = 0.1,
        theta: float = math.pi / 6,
        beta: float = 0.8,
        alpha_min: float = 0.1,
        max_charts: int = 100_000,
        tol: float = 1e-12,
        general_polytope: bool = False,
    ) -> None:
        check_parameters(
            sigma=sigma,
            epsilon=epsilon,
            theta=theta,
            beta=beta,
            alpha_min=alpha_min,
            max_charts=max_charts,
        )
        from .index import ChartIndex

        self.task = task
        self._memo = MemoTask(task)
        self.robot = task.robot
        self.periodic = self.robot.periodic
        self.bounded = ~self.periodic
        self.dim = task.redundancy
        self.sigma, self.epsilon, self.theta = float(sigma), float(epsilon), float(theta)
        self.beta, self.alpha_min, self.max_charts = float(beta), float(alpha_min), int(max_charts)
        self.tol = float(tol)
        self.general = bool(general_polytope)
        self.cos_theta = math.cos(self.theta)
        n = self.robot.nq
        self.charts: list[Chart] = []
        self.residuals: list[float] = []
        self.seed_label: list[int] = []
        self.index = ChartIndex(self.periodic)
        self._bases = np.empty((1024, n, self.dim))
        self.edges: list[tuple[int, int]] = []
        self.counts = dict.fromkeys(
            (
                "projections",
                "newton_failures",
                "c1_failures",
                "c2_failures",
                "limit_failures",
                "singular",
                "boundary_cuts",
            ),
            0,
        )
        self.times = dict.fromkeys(("projection", "tangent", "search", "clipping"), 0.0)
        self.seeds = 0
        self.truncated = False

    # -- charts -------------------------------------------------------------------------
    def _add_chart(self, q: NDArray[np.float64], basis: NDArray[np.float64], residual: float) -> int:
        """Store a chart and cut it against its neighbours; returns its index."""
        t0 = time.perf_counter()
        i = len(self.charts)
        chart = Chart(q, basis, make_domain(self.dim, self.sigma, general=self.general))
        near = self.index.within(q, 2.0 * self.sigma)
        if near.size:
            d = wrapped_delta(self.index.points[near], q, self.periodic)  # q_j ⊖ q_i
            r_ij = d @ basis  # q_j in chart i
            r_ji = -np.einsum("knr,kn->kr", self._bases[near], d)  # q_i in chart j
            # squared normal deviations (orthonormal bases): ‖d‖² − ‖Φᵀd‖²
            dd = np.einsum("kn,kn->k", d, d)
            h_ij = 0.5 * np.einsum("kr,kr->k", r_ij, r_ij)
            h_ji = 0.5 * np.einsum("kr,kr->k", r_ji, r_ji)
            lim = 4.0 * self.epsilon * self.epsilon
            ok = (dd - 2.0 * h_ij <= lim) & (dd - 2.0 * h_ji <= lim)
            near, r_ij, r_ji, h_ij, h_ji = near[ok], r_ij[ok], r_ji[ok], h_ij[ok], h_ji[ok]
        t1 = time.perf_counter()
        self.times["search"] += t1 - t0
        if near.size:
            own = chart.domain
            charts = self.charts
            if isinstance(own, Polygon):
                rows = zip(near.tolist(), r_ij.tolist(), h_ij.tolist(), r_ji.tolist(), h_ji.tolist())
                for j, (ax, ay), hi, (bx, by), hj in rows:
                    own.clip_xy(ax, ay, hi)
                    charts[j].domain.clip_xy(bx, by, hj)  # type: ignore[attr-defined]
                    self.edges.append((j, i))
            else:
                for k, j in enumerate(near.tolist()):
                    own.clip(r_ij[k], h_ij[k])
                    charts[j].domain.clip(r_ji[k], h_ji[k])
                    self.edges.append((j, i))
        t2 = time.perf_counter()
        self.times["clipping"] += t2 - t1
        self.charts.append(chart)
        self.residuals.append(float(residual))
        self.seed_label.append(self.seeds - 1)
        if i == self._bases.shape[0]:
            self._bases = np.concatenate([self._bases, np.empty_like(self._bases)])
        self._bases[i] = basis
        self.index.add(q)
        self.times["search"] += time.perf_counter() - t2
        return i

    def _extend(self, c: int, v: NDArray[np.float64]) -> int | None:
        """Try to make a chart from chart c towards vertex v; returns the new index or None."""
        chart = self.charts[c]
        u = v / math.sqrt(float(v @ v))
        alpha = 1.0
        task, counts, times = self._memo, self.counts, self.times
        last, bound = alpha, None
        while alpha >= self.alpha_min:
            last = alpha
            coords = (alpha * self.sigma) * u
            t0 = time.perf_counter()
            p = chart_point(
                task,
                chart.centre,
                chart.basis,
                coords,
                tol=self.tol,
            )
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
                step = chart.basis @ coords
                frac = limit_fraction(
                    chart.centre, step, self.robot.lower, self.robot.upper, self.bounded
                )
                bound = frac * alpha if bound is None else min(bound, frac * alpha)
                alpha *= min(self.beta, 0.95 * frac) if frac > 0 else 0.0
                continue
            ts = tangent_space(task, p.q)
            if ts.basis is None:
                times["tangent"] += time.perf_counter() - t1
                counts["singular"] += 1
                alpha *= self.beta
                continue
            cos = principal_cosine(chart.basis, ts.basis)
            times["tangent"] += time.perf_counter() - t1
            if cos < self.cos_theta:
                counts["c2_failures"] += 1
                alpha *= self.beta
                continue
            return self._add_chart(p.q, ts.basis, p.error)
        # no valid chart in this direction: the chart meets a boundary here, cut
        # strictly inside the ball (so the chart gets bounded in finitely many cuts)
        t0 = time.perf_counter()
        chart.domain.clip(u, self._boundary_radius(last, bound))
        chart.boundary = True
        counts["boundary_cuts"] += 1
        self.times["clipping"] += time.perf_counter() - t0
        return None

    def _boundary_radius(self, last: float, bound: float | None) -> float:
        """Where a failed direction is cut [rad]: the last step tried, or the joint
        limit's linear estimate, clamped to [α_min σ, β σ]."""
        d = last if bound is None else min(last, bound)
        return min(max(d, self.alpha_min), self.beta) * self.sigma

    # -- seeds --------------------------------------------------------------------------
    def add_seed(self, q: ArrayLike, *, residual: float | None = None) -> int:
        """Grow a new atlas from a configuration on the manifold.

        Args:
            q: seed (n,), on the manifold, not singular, inside the limits.
            residual: its task error (computed when None).

        Returns:
            Number of charts added.
        """
        q = self.robot.wrap(np.asarray(q, dtype=float))
        ts = tangent_space(self.task, q)
        if ts.basis is None:
            self.counts["singular"] += 1
            return 0
        if len(self.charts) >= self.max_charts:
            self.truncated = True
            return 0
        self.seeds += 1
        start = len(self.charts)
        err = self.task.error(q) if residual is None else residual
        first = self._add_chart(q, ts.basis, err)
        self._grow(deque([first]))
        return len(self.charts) - start

    def _grow(self, queue: deque[int]) -> None:
        charts, sigma = self.charts, self.sigma
        while queue:
            c = queue[0]
            t0 = time.perf_counter()
            v = charts[c].domain.outside_vertex(sigma)
            self.times["clipping"] += time.perf_counter() - t0
            if v is None:
                queue.popleft()
                continue
            if len(charts) >= self.max_charts:
                self.truncated = True
                return
            new = self._extend(c, v)
            if new is not None:
                queue.append(new)
                if charts[c].domain.contains(v, tol=1e-12):
                    # the new chart did not cut v off (Newton drifted): cut it explicitly
                    charts[c].domain.clip(v / math.sqrt(float(v @ v)), 0.5 * sigma)

    def covers(self, q: ArrayLike) -> bool:
        """True when q lies on an atlas already built (near a chart, same sheet).

        Within σ of a chart centre c, and φ_c(φ_c⁻¹(q)) lands within ε/2 of q.
        """
        q = np.asarray(q, dtype=float)
        dist, c = self.index.nearest(q)
        if c < 0 or dist > 1.5 * self.sigma:
            return False
        chart = self.charts[c]
        coords = chart.basis.T @ wrapped_delta(q, chart.centre, self.periodic)
        p = chart_point(self.task, chart.centre, chart.basis, coords, tol=self.tol)
        return bool(p.converged and float(self.robot.distance(p.q, q)) <= 0.5 * self.epsilon)

    # -- output -------------------------------------------------------------------------
    def components(self) -> NDArray[np.int64]:
        """Label per chart: connected components of the adjacency graph, largest first."""
        k = len(self.charts)
        if k == 0:
            return np.empty(0, dtype=np.int64)
        e = np.array(self.edges, dtype=np.int64).reshape(-1, 2)
        g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(k, k))
        _, raw = connected_components(g, directed=False)
        sizes = np.bincount(raw)
        order = np.argsort(-sizes, kind="stable")
        relabel = np.empty_like(order)
        relabel[order] = np.arange(order.size)
        return relabel[raw].astype(np.int64)

    def arrays(self) -> dict[str, NDArray]:
        """The chart data saved in the result file (see :mod:`smm_pin.atlas`)."""
        k, n = len(self.charts), self.robot.nq
        verts = [c.domain.vertices() for c in self.charts]
        offsets = np.zeros(k + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([len(v) for v in verts]) if k else []
        edges = np.array(sorted(set(self.edges)), dtype=np.int64).reshape(-1, 2)
        comp = self.components()
        return {
            "chart_centres": self.index.points.copy().reshape(k, n),
            "chart_bases": self._bases[:k].copy(),
            "chart_vertices": (
                np.concatenate(verts) if k else np.empty((0, self.dim))
            ).astype(np.float64),
            "chart_vertex_offsets": offsets,
            "chart_edges": edges,
            "chart_component": comp,
            "chart_boundary": np.array([c.boundary for c in self.charts], dtype=bool),
            "chart_residual": np.array(self.residuals, dtype=np.float64),
        }

    def info(self) -> dict:
        """JSON-ready diagnostics: counts, failures, time split [s]."""
        k = len(self.charts)
        unbounded = sum(1 for c in self.charts if c.domain.outside_vertex(self.sigma) is not None)
        return {
            "charts": k,
            "dimension": self.dim,
            "seeds_grown": self.seeds,
            "edges": len(set(self.edges)),
            "boundary_charts": int(sum(c.boundary for c in self.charts)),
            "unbounded_charts": int(unbounded),
            "complete": bool(not self.truncated and unbounded == 0),
            **self.counts,
            "index_rebuilds": self.index.rebuilds,
            "seconds_projection": round(self.times["projection"], 6),
            "seconds_tangent": round(self.times["tangent"], 6),
            "seconds_search": round(self.times["search"], 6),
            "seconds_clipping": round(self.times["clipping"], 6),
        }

    def result(self, *, params: dict, seconds: float, extra_info: dict | None = None) -> ManifoldSet:
        """The :class:`~smm_pin.manifold.ManifoldSet`: q = chart centres, with chart data."""
        arrays = self.arrays()
        info = self.info()
        info["charts_per_second"] = round(len(self.charts) / seconds, 1) if seconds > 0 else None
        info.update(extra_info or {})
        return ManifoldSet(
            q=arrays["chart_centres"],
            component=arrays["chart_component"],
            method="atlas",
            robot=self.robot.source,
            task=self.task.to_dict(),
            joint_names=list(self.robot.joint_names),
            params=params,
            seconds=seconds,
            max_residual=float(max(self.residuals, default=0.0)),
            locked_joints=list(self.robot.locked_joints),
            info=info,
            arrays=arrays,
        )
