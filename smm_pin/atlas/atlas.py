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
- q_i is collision-free, when the robot has a collision model (checked last,
  so only points that would become charts are checked;
  :mod:`smm_pin.atlas.collide`);

otherwise α ← β α (for a limit violation, at once to the fraction of the
step that stays inside, and then only down to the limit floor
:data:`~smm_pin.atlas.parameters.LIMIT_ALPHA_MIN` = 0.1) until α < α_min (the step
floor, default 0.01), where
the chart's domain is cut by the half-space v̂·x ≤ α σ: the chart meets a
boundary and stops there. A colliding q_i is handled as a limit violation:
the collision boundary is located by bisection along the step (to
``collision_resolution``), the step shrinks to just inside it, and the chart
is cut at its free side. Each cut is logged by cause (joint limit, collision
with its closest pair, singularity, or the floor: a warning with its configuration;
:mod:`smm_pin.atlas.cuts`).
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

from ..kinematics.angles import wrap_to_pi, wrapped_delta
from ..kinematics.newton import project
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from .chart import (
    Chart,
    MemoTask,
    chart_point,
    principal_cosine,
    tangent_from_jacobian,
    tangent_space,
)
from .collide import COLLISION_RESOLUTION, CollisionGuard, step_boundary
from .cuts import DEFAULT_ALPHA_MIN, CutLog, cut_cause
from .parameters import COUNTERS, LIMIT_ALPHA_MIN, TIMERS, check_parameters
from .polytope import ChartDomain, Polygon, make_domain

__all__ = ["AtlasBuilder", "limit_fraction"]

#: Newton step budget of φ_c (as :func:`~smm_pin.atlas.chart.chart_point`).
_CHART_MAX_ITER = 20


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
        alpha_min: the step floor: smallest step fraction before a direction is
            cut (a cut at the floor away from limits and singularities is a warning).
        max_charts: stop once the atlas has this many charts.
        tol: Newton tolerance on ‖f‖ [m / rad].
        general_polytope: use the general polytope even for r = 2.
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
        general_polytope: bool = False,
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
        self._polygon = self.dim == 2 and not self.general
        self._all_periodic = bool(self.periodic.all())
        self._any_bounded = bool(self.bounded.any())
        self.cos_theta = math.cos(self.theta)
        self._limit_floor = max(self.alpha_min, LIMIT_ALPHA_MIN)
        n = self.robot.nq
        self.charts: list[Chart] = []
        self.residuals: list[float] = []
        self.seed_label: list[int] = []
        self.index = ChartIndex(self.periodic)
        self._bases = np.empty((1024, n, self.dim))
        self.edges: list[tuple[int, int]] = []
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.times = dict.fromkeys(TIMERS, 0.0)
        self.seeds = 0
        self.truncated = False
        self.cuts = CutLog(self.alpha_min, self.sigma)
        self.guard = CollisionGuard(self.robot, collision_resolution)
        #: None, or a predicate on configurations (n,): False where a chart may not go
        #: (another finder component's territory, :mod:`smm_pin.atlas.partition`)
        self.owner = None

    # -- charts -------------------------------------------------------------------------
    def _new_domain(self) -> ChartDomain:
        """The initial domain of a new chart (the cube around the ball of radius σ)."""
        if self._polygon:
            return Polygon(self.sigma)
        return make_domain(self.dim, self.sigma, general=self.general)

    def _add_chart(
        self, q: NDArray[np.float64], basis: NDArray[np.float64], residual: float
    ) -> int:
        """Store a chart and cut it against its neighbours; returns its index."""
        perf = time.perf_counter
        t0 = perf()
        i = len(self.charts)
        own = self._new_domain()
        chart = Chart(q, basis, own)
        index = self.index
        near = index.within(q, 2.0 * self.sigma)
        if near.size:
            pts = index.points[near]
            # q_j ⊖ q_i
            d = wrap_to_pi(pts - q) if self._all_periodic else wrapped_delta(pts, q, self.periodic)
            r_ij = d @ basis  # q_j in chart i
            m_ji = np.einsum("knr,kn->kr", self._bases[near], d)  # −(q_i in chart j)
            # squared normal deviations (orthonormal bases): ‖d‖² − ‖Φᵀd‖², both ≤ 4ε²
            # (the larger of the two is the one with the smaller ‖Φᵀd‖²)
            dd = np.einsum("kn,kn->k", d, d)
            s_ij = np.einsum("kr,kr->k", r_ij, r_ij)
            s_ji = np.einsum("kr,kr->k", m_ji, m_ji)
            ok = dd - np.minimum(s_ij, s_ji) <= 4.0 * self.epsilon * self.epsilon
            if not ok.all():
                near, r_ij, m_ji, s_ij, s_ji = near[ok], r_ij[ok], m_ji[ok], s_ij[ok], s_ji[ok]
        t1 = perf()
        times = self.times
        times["search"] += t1 - t0
        if near.size:
            charts, edges = self.charts, self.edges
            # bisectors (eq. 22): 2 xᵀ r ≤ ‖r‖², i.e. rᵀ x ≤ ‖r‖²/2
            if self._polygon:
                rows = zip(
                    near.tolist(),
                    r_ij.tolist(),
                    s_ij.tolist(),
                    m_ji.tolist(),
                    s_ji.tolist(),
                    strict=True,
                )
                own_clip = own.clip_xy  # type: ignore[attr-defined]
                for j, (ax, ay), si, (bx, by), sj in rows:
                    own_clip(ax, ay, 0.5 * si)
                    charts[j].domain.clip_xy(-bx, -by, 0.5 * sj)  # type: ignore[attr-defined]
                    edges.append((j, i))
            else:
                for k, j in enumerate(near.tolist()):
                    own.clip(r_ij[k], 0.5 * s_ij[k])
                    charts[j].domain.clip(-m_ji[k], 0.5 * s_ji[k])
                    edges.append((j, i))
        t2 = perf()
        times["clipping"] += t2 - t1
        self.charts.append(chart)
        self.residuals.append(float(residual))
        self.seed_label.append(self.seeds - 1)
        if i == self._bases.shape[0]:
            self._bases = np.concatenate([self._bases, np.empty_like(self._bases)])
        self._bases[i] = basis
        index.add(q)
        times["search"] += perf() - t2
        return i

    def _extend(self, c: int, u: NDArray[np.float64]) -> int | None:
        """Try to make a chart from chart c in the unit direction u (r,).

        Returns:
            The new chart's index, or None (the domain of c was cut instead).
        """
        chart = self.charts[c]
        centre, basis = chart.centre, chart.basis
        alpha = 1.0
        task, counts, times = self._memo, self.counts, self.times
        sigma, tol, beta, epsilon = self.sigma, self.tol, self.beta, self.epsilon
        perf = time.perf_counter
        last, bound, singular, foreign = alpha, None, False, False
        bound_cause, hit = "limit", None  # what set ``bound``; the collision met
        guard = self.guard
        floor = self.alpha_min  # raised to the limit floor once a step has met a limit
        while alpha >= floor:
            last = alpha
            coords = (alpha * sigma) * u
            t0 = perf()
            # φ_c(r) (chart_point, inlined): Newton projection of q_c + Φ_c r
            p = project(task, centre + basis @ coords, tol=tol, max_iter=_CHART_MAX_ITER)
            t1 = perf()
            times["projection"] += t1 - t0
            counts["projections"] += 1
            if not p.converged:
                counts["newton_failures"] += 1
                alpha *= beta
                continue
            if p.distance > epsilon:
                counts["c1_failures"] += 1
                alpha *= beta
                continue
            if self._any_bounded and not self.robot.within_limits(p.q, tol=0.0):
                counts["limit_failures"] += 1
                step = basis @ coords
                frac = limit_fraction(
                    centre, step, self.robot.lower, self.robot.upper, self.bounded
                )
                if bound is None or frac * alpha < bound:
                    bound, bound_cause = frac * alpha, "limit"
                alpha *= min(beta, 0.95 * frac) if frac > 0 else 0.0
                floor = self._limit_floor
                continue
            # the Jacobian of project()'s last kinematics pass, when it was at p.q
            new_basis = tangent_from_jacobian(task.jacobian(p.q)).basis
            if new_basis is None:
                times["tangent"] += perf() - t1
                counts["singular"] += 1
                singular = True
                alpha *= beta
                continue
            cos = principal_cosine(basis, new_basis)
            times["tangent"] += perf() - t1
            if cos < self.cos_theta:
                counts["c2_failures"] += 1
                alpha *= beta
                continue
            if self.owner is not None and not self.owner(p.q):
                counts["other_component_failures"] += 1
                foreign = True
                alpha *= beta
                continue
            if guard.active and not guard.free(p.q):
                counts["collision_failures"] += 1
                if hit is None:  # locate the boundary once per direction
                    hit = step_boundary(self, centre, basis, u, alpha, p.q)
                    if bound is None or hit.alpha_free < bound:
                        bound, bound_cause = hit.alpha_free, "collision"
                    alpha = min(alpha * beta, 0.95 * hit.alpha_free)
                else:
                    alpha *= beta
                floor = self._limit_floor
                continue
            return self._add_chart(p.q, new_basis, p.error)
        # no valid chart in this direction: the chart meets a boundary here, cut
        # strictly inside the ball (so the chart gets bounded in finitely many cuts)
        t0 = perf()
        chart.domain.clip(u, self._boundary_radius(last, bound))
        chart.boundary = True
        counts["boundary_cuts"] += 1
        cause = cut_cause(bound_cause if bound is not None else None, foreign, singular)
        self.cuts.add(
            cause,
            centre,
            basis @ u,
            boundary=guard.with_pair(hit) if cause == "collision" else None,
        )
        times["clipping"] += perf() - t0
        return None

    def _boundary_radius(self, last: float, bound: float | None) -> float:
        """Where a failed direction is cut [rad].

        The last step tried, or the joint limit's linear estimate, clamped to
        [α_min σ, β σ] (strictly inside the ball, so the chart gets bounded).
        """
        d = last if bound is None else min(last, bound)
        return min(max(d, self.alpha_min), self.beta) * self.sigma

    # -- seeds --------------------------------------------------------------------------
    def add_seed(self, q: ArrayLike, *, residual: float | None = None) -> int:
        """Grow a new atlas from a configuration on the manifold.

        Args:
            q: seed (n,), on the manifold, not singular, inside the limits.
            residual: its task error (computed when None).

        Returns:
            Number of charts added (0 when q is singular or in collision).
        """
        q = self.robot.wrap(np.asarray(q, dtype=float))
        if not self.guard.free(q):
            self.counts["seed_collisions"] += 1
            return 0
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
        charts, sigma, times = self.charts, self.sigma, self.times
        perf = time.perf_counter
        polygon = self._polygon
        while queue:
            c = queue[0]
            t0 = perf()
            dom = charts[c].domain
            # the farthest vertex beyond σ (r = 2: as plain floats, no small arrays)
            v = dom.farthest_xy(sigma) if polygon else dom.outside_vertex(sigma)  # type: ignore[attr-defined]
            times["clipping"] += perf() - t0
            if v is None:
                queue.popleft()
                continue
            if len(charts) >= self.max_charts:
                self.truncated = True
                return
            if polygon:
                x, y = v
                norm = math.sqrt(x * x + y * y)
                u = np.array((x / norm, y / norm))
            else:
                u = v / math.sqrt(float(v @ v))
            new = self._extend(c, u)
            if new is None:
                continue
            queue.append(new)
            if polygon:
                # cheap radius test first: beyond every vertex, v cannot be inside
                r2 = dom.rmax * dom.rmax * (1.0 + 1e-6)  # type: ignore[attr-defined]
                inside = x * x + y * y <= r2 and dom.contains_xy(x, y, 1e-12)  # type: ignore[attr-defined]
            else:
                inside = dom.contains(v, 1e-12)
            if inside:
                # the new chart did not cut v off (Newton drifted): cut it explicitly
                dom.clip(u, 0.5 * sigma)

    def covers(self, q: ArrayLike) -> bool:
        """True when q lies on an atlas already built (near a chart, same sheet).

        Within 1.5σ of a chart centre c, and φ_c(φ_c⁻¹(q)) lands within ε/2 of q.
        """
        return self.covering(q) >= 0

    def covering(self, q: ArrayLike) -> int:
        """Index of the chart that covers q (as :meth:`covers`), or −1."""
        q = np.asarray(q, dtype=float)
        dist, c = self.index.nearest(q)
        if c < 0 or dist > 1.5 * self.sigma:
            return -1
        chart = self.charts[c]
        coords = chart.basis.T @ wrapped_delta(q, chart.centre, self.periodic)
        p = chart_point(self.task, chart.centre, chart.basis, coords, tol=self.tol)
        ok = p.converged and float(self.robot.distance(p.q, q)) <= 0.5 * self.epsilon
        return c if ok else -1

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

    def chart_bases(self) -> NDArray[np.float64]:
        """Tangent bases of the charts (K, n, r), in the order of ``index``."""
        return self._bases[: len(self.charts)]

    def chart_labels(self) -> NDArray[np.int64]:
        """Component label of each chart, in the order of ``index`` (= :meth:`components`)."""
        return self.components()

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
            "chart_vertices": (np.concatenate(verts) if k else np.empty((0, self.dim))).astype(
                np.float64
            ),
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
            "complete": bool(
                not self.truncated and unbounded == 0 and not self.cuts.counts["floor"]
            ),
            **self.counts,
            **self.cuts.info(),
            **self.guard.info(),
            "index_rebuilds": self.index.rebuilds,
            "seconds_projection": round(self.times["projection"], 6),
            "seconds_tangent": round(self.times["tangent"], 6),
            "seconds_search": round(self.times["search"], 6),
            "seconds_clipping": round(self.times["clipping"], 6),
        }

    def result(
        self, *, params: dict, seconds: float, extra_info: dict | None = None
    ) -> ManifoldSet:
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
