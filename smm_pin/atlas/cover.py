"""Covering a complete finder's components with charts, and checking the cover.

A *finder* (the analytic sweep or the cellular automaton,
:func:`smm_pin.finder.find_components`) gives points on every component. The
atlas must cover all of them:

1. one seed per component, largest first: the best-conditioned of a few of its
   points (:func:`smm_pin.atlas.seeds.first_good_seed`: a candidate on or a
   hair past a limit is clamped, a bad one is skipped and the next tried);
2. *coverage*: a finder point is covered when a chart centre lies within
   σ of it and the point lies within ε of that chart's tangent plane (same
   sheet: a nearby other component does not count), or within 1.5 σ and the
   point re-projects through the chart (the builders' ``covering``). Every
   uncovered point of a component is a candidate seed of a new atlas; rounds
   of reseeding run until every point is covered, no candidate makes a seed,
   the chart budget is spent or ``max_rounds`` pass;
3. *agreement*: each finder component should be covered by exactly one atlas
   component and each atlas component should cover exactly one finder
   component. Everything else (uncovered points, a component split or merged,
   an atlas component holding no finder point) is a sentence in
   ``disagreements``.

With a collision model on the robot, only the finder's *free* points count:
points in collision (by the finder's record when it was computed with the same
model — all free, ``info["points_free"]``, or its clearance — else checked here)
are neither seeds nor points to cover (``finder_points_colliding`` counts them).

A component on which the task Jacobian is rank-deficient at every point
examined (``singular``; taken from the finder's ``info["component_singular"]``
when it has one) cannot carry a chart: it is kept as the finder's points,
flagged, and excluded from the coverage figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..components.neighbors import WrappedKDTree
from ..kinematics.angles import wrapped_delta
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from .chart import tangent_space
from .seeds import first_good_seed

__all__ = ["Coverage", "candidate_seeds", "cover_components", "free_points"]

#: Points of a component examined for its seed and for the singular test.
CANDIDATES = 64
#: Uncovered points of one component tried as seeds per round.
TRIES_PER_ROUND = 8
#: Nearest chart centres tried for each finder point.
NEIGHBOURS = 4
#: Uncovered points re-checked through their nearest chart, in the final check.
MAX_REPROJECTION_CHECKS = 2000
#: A finder point is singular when σ_min / σ_max of J is below this. Looser than the
#: atlas's own test (1e-6): a finder point within its residual tolerance of a
#: singular set lies up to ~√tol from it, where the conditioning is ~√tol.
SINGULAR_POINT_RTOL = 1e-4
#: Uncovered points tested for singularity at most (the rest stay uncovered).
MAX_SINGULAR_CHECKS = 10_000


@dataclass
class Coverage:
    """What :func:`cover_components` did and found.

    Attributes:
        singular: per finder label, True when the component is singular.
        singular_points: the finder's points of singular components, (S, n).
        singular_labels: their finder labels, (S,).
        info: JSON-ready figures (see :func:`cover_components`).
        disagreements: sentences; empty when finder and atlas agree.
    """

    singular: dict[int, bool]
    singular_points: NDArray[np.float64]
    singular_labels: NDArray[np.int64]
    info: dict = field(default_factory=dict)
    disagreements: list[str] = field(default_factory=list)


def candidate_seeds(task: Task, points: NDArray[np.float64], count: int = CANDIDATES):
    """Up to ``count`` evenly spread points of one component, best-conditioned first.

    Args:
        task: the task.
        points: the component's points (P, n).
        count: candidates examined.

    Returns:
        ``(candidates (k, n), conditioning (k,))``: σ_min / σ_max of J at each,
        0 where singular (see :func:`smm_pin.atlas.chart.tangent_space`).
    """
    pick = points[np.linspace(0, len(points) - 1, min(count, len(points))).astype(int)]
    cond = np.array([tangent_space(task, q).conditioning for q in pick])
    order = np.argsort(-cond, kind="stable")
    return pick[order], cond[order]


def _fmt(q: NDArray) -> str:
    return "[" + ", ".join(f"{v:.4f}" for v in q) + "]"


def cover_components(
    builder,
    task: Task,
    found: ManifoldSet,
    *,
    tol: float = 1e-12,
    max_rounds: int = 20,
) -> Coverage:
    """Seed ``builder`` from every component of ``found`` until its points are covered.

    Args:
        builder: an :class:`~smm_pin.atlas.atlas.AtlasBuilder` or
            :class:`~smm_pin.atlas.curve.CurveBuilder` (charts may exist already).
        task: the task.
        found: the finder's result (points labelled by component).
        tol: Newton tolerance of the seeds.
        max_rounds: reseeding rounds at most.

    Returns:
        The :class:`Coverage`; ``info`` has ``finder_points_checked``,
        ``finder_points_covered``, ``finder_coverage`` (their fraction),
        ``coverage_radius`` [rad], ``max_uncovered_distance`` [rad],
        ``uncovered_examples`` (≤ 5 configurations), ``seeds_from_finder``,
        ``seeds_from_uncovered``, ``seed_failures``, ``reseed_rounds`` and
        ``finder_points_singular`` (uncovered points of regular components where
        J is singular, conditioning < :data:`SINGULAR_POINT_RTOL`: no chart can
        be centred there, so they are not counted as checked).
    """
    periodic = task.robot.periodic
    sigma = builder.sigma
    free = free_points(builder.guard, found)
    flags = found.info.get("component_singular")
    singular: dict[int, bool] = {}
    seeds_first = failures = 0
    labels = sorted(found.labels, key=lambda k: -int(np.sum(found.component == k)))
    for k in labels:
        if not free[found.component == k].any():  # entirely in collision: nothing to cover
            singular[k] = False
            continue
        cands, cond = candidate_seeds(task, found.q[(found.component == k) & free])
        if flags is not None and k < len(flags):
            singular[k] = bool(flags[k])
        else:
            singular[k] = bool(cond[0] < SINGULAR_POINT_RTOL)
        if singular[k] or builder.covers(cands[0]):
            continue
        seed, failed = first_good_seed(task, cands[cond >= SINGULAR_POINT_RTOL], tol=tol)
        failures += len(failed)
        if seed is not None and builder.add_seed(seed[0], residual=seed[1]):
            seeds_first += 1
    # the finder's points to cover: every point of a non-singular component
    regular = [k for k, v in singular.items() if not v]
    valid = (found.component >= 0) & free
    mask = np.isin(found.component, regular) & valid
    todo = np.flatnonzero(mask)
    checked = int(todo.size)
    tried = np.zeros(found.points, dtype=bool)
    dist = np.full(found.points, np.inf)
    by = np.full(found.points, -1, dtype=np.int64)  # the chart that covers each point
    at_singular = np.zeros(found.points, dtype=bool)  # uncovered, and J singular there
    tested = np.zeros(found.points, dtype=bool)
    reseeds = rounds = 0
    for rounds in range(1, max_rounds + 1):  # noqa: B007 - the count is reported
        todo = _uncovered(builder, found.q, todo, periodic, sigma, dist, by, reproject=False)
        todo = _drop_singular(task, found.q, todo, tested, at_singular)
        if todo.size == 0 or builder.truncated:
            break
        grown = 0
        for k in np.unique(found.component[todo]):
            pool = todo[(found.component[todo] == k) & ~tried[todo]]
            if pool.size == 0:
                continue
            pool = pool[np.argsort(-dist[pool], kind="stable")][:TRIES_PER_ROUND]
            seed, failed = first_good_seed(task, found.q[pool], tol=tol, tries=len(pool))
            # only the candidates tried are spent: the rest of the pool gets its turn
            # (marking all of it stranded uncovered points on thin strips, issue 19)
            tried[pool[: len(failed) + (seed is not None)]] = True
            failures += len(failed)
            if seed is not None and not builder.covers(seed[0]):
                if builder.add_seed(seed[0], residual=seed[1]):
                    grown += 1
        reseeds += grown
        if grown == 0 and not (~tried[todo]).any():
            break
    todo = _uncovered(builder, found.q, todo, periodic, sigma, dist, by, reproject=True)
    todo = _drop_singular(task, found.q, todo, tested, at_singular)
    n_singular = int(np.count_nonzero(at_singular))
    checked -= n_singular
    info = {
        "finder_points_checked": checked,
        "finder_points_covered": checked - int(todo.size),
        "finder_coverage": round(1.0 - todo.size / checked, 6) if checked else None,
        "coverage_radius": sigma,
        "max_uncovered_distance": float(dist[todo].max()) if todo.size else 0.0,
        "uncovered_examples": [[float(v) for v in found.q[i]] for i in todo[:5]],
        "seeds_from_finder": seeds_first,
        "seeds_from_uncovered": reseeds,
        "seed_failures": failures,
        "reseed_rounds": rounds,
        "finder_points_singular": n_singular,
        "finder_points_colliding": int(np.count_nonzero(~free & (found.component >= 0))),
    }
    sing = np.flatnonzero(~np.isin(found.component, regular) & valid)
    cov = Coverage(
        singular=singular,
        singular_points=found.q[sing],
        singular_labels=found.component[sing],
        info=info,
    )
    cov.disagreements = _disagreements(builder, found, mask, todo, dist, by)
    return cov


def free_points(guard, found: ManifoldSet) -> NDArray[np.bool_]:
    """Per point of ``found``: collision-free under ``guard``'s model (all True without one).

    The finder's own verdicts are reused when it recorded them with the same
    model (``info["collisions"]``): every point is free when it says so
    (``info["points_free"]``, :func:`~smm_pin.collision.record.record_checked_free`),
    else free ⇔ the recorded clearance (``arrays["clearance"]`` [m]) > the model's
    clearance margin. Otherwise every point is checked (one batched call).
    """
    if not guard.active:
        return np.ones(found.points, dtype=bool)
    clearance = found.arrays.get("clearance")
    same = found.info.get("collisions") == guard.model.to_dict()
    if same and found.info.get("points_free") is True:
        return np.ones(found.points, dtype=bool)
    if same and clearance is not None and len(clearance) == found.points:
        return np.asarray(clearance, dtype=float) > guard.model.clearance
    return guard.free_mask(found.q)


def _drop_singular(task, q_all, todo, tested, at_singular) -> NDArray[np.intp]:
    """``todo`` without the points where J is singular (each point tested once).

    At most :data:`MAX_SINGULAR_CHECKS` points are tested in all; untested ones stay.
    """
    fresh = todo[~tested[todo]][: max(MAX_SINGULAR_CHECKS - int(tested.sum()), 0)]
    if fresh.size:
        cond = np.array([tangent_space(task, q_all[i]).conditioning for i in fresh])
        tested[fresh] = True
        at_singular[fresh[cond < SINGULAR_POINT_RTOL]] = True
    return todo[~at_singular[todo]]


def _uncovered(
    builder, q_all, todo, periodic, sigma, dist, by, *, reproject: bool
) -> NDArray[np.intp]:
    """The points of ``todo`` not covered by the builder's charts.

    A point is covered by a chart when it lies within σ of the centre and within
    ε of the chart's tangent plane (on the same sheet: a nearby *other*
    component does not cover it); the :data:`NEIGHBOURS` nearest centres are
    tried. With ``reproject``, points within 1.5 σ that fail are re-projected
    through their nearest chart (the builders' ``covering``). Fills ``dist``
    (distance to the nearest centre) and ``by`` (the covering chart, else the
    nearest) at ``todo``.
    """
    centres = builder.index.points
    if todo.size == 0 or len(centres) == 0:
        return todo
    tree = WrappedKDTree(centres, periodic)
    d0, i0 = tree.query(q_all[todo])
    dist[todo], by[todo] = d0, i0
    far = np.ones(todo.size, dtype=bool)
    _same_sheet(builder, q_all, todo, np.asarray(i0)[:, None], np.asarray(d0)[:, None], far, by)
    # the nearest centre failed the sheet test: try the next few
    k = min(NEIGHBOURS, len(centres))
    again = np.flatnonzero(far & (d0 <= sigma))
    if k > 1 and again.size:
        dk, ik = tree.query(q_all[todo[again]], k=k)
        sub = far[again]
        _same_sheet(builder, q_all, todo[again], ik[:, 1:], dk[:, 1:], sub, by)
        far[again] = sub
    if not reproject:
        return todo[far]
    # within 1.5σ: covered when the point re-projects through its nearest chart
    near = np.flatnonzero(far & (d0 <= 1.5 * sigma))[:MAX_REPROJECTION_CHECKS]
    for i in near:
        c = builder.covering(q_all[todo[i]])
        if c >= 0:
            far[i] = False
            by[todo[i]] = c
    return todo[far]


def _same_sheet(builder, q_all, rows, idx, d, far, by) -> None:
    """Clear ``far`` where a candidate chart covers the point, and record it in ``by``.

    Candidates are the columns of ``idx`` (distances ``d``): a chart covers a point
    within σ of its centre and within ε of its tangent plane.
    """
    centres, bases, periodic = builder.index.points, builder.chart_bases(), builder.periodic
    for j in range(idx.shape[1]):
        sel = np.flatnonzero(far & (d[:, j] <= builder.sigma))
        if sel.size == 0:
            continue
        c = idx[sel, j]
        delta = wrapped_delta(q_all[rows[sel]], centres[c], periodic)
        tangential = np.einsum("knr,kn->kr", bases[c], delta)
        normal2 = np.einsum("kn,kn->k", delta, delta)
        normal2 -= np.einsum("kr,kr->k", tangential, tangential)
        ok = normal2 <= builder.epsilon**2
        far[sel[ok]] = False
        by[rows[sel[ok]]] = c[ok]


def _disagreements(builder, found, mask, todo, dist, by) -> list[str]:
    """Sentences for every way the atlas and the finder do not agree."""
    out: list[str] = []
    for k in np.unique(found.component[todo]):
        sel = todo[found.component[todo] == k]
        worst = sel[int(np.argmax(dist[sel]))]
        out.append(
            f"{sel.size} of {int(np.sum(found.component == k))} points of {found.method} "
            f"component {int(k)} are not covered by a chart (farther than σ = "
            f"{builder.sigma:g} rad; worst {dist[worst]:.3g} rad at q = {_fmt(found.q[worst])})"
        )
    centres = builder.index.points
    if len(centres) == 0:
        return out
    atlas_labels = builder.chart_labels()
    covered = mask & (by >= 0)
    covered[todo] = False
    keep = np.flatnonzero(covered)
    # the distinct (finder component, atlas component) pairs of the covered points
    width = int(atlas_labels.max()) + 1
    codes = np.unique(found.component[keep] * width + atlas_labels[by[keep]])
    pairs = np.stack(np.divmod(codes, width), axis=1).tolist()
    seen_by: dict[int, set[int]] = {}
    for k in sorted({p[0] for p in pairs}):
        cov = {a for f, a in pairs if f == k}
        if len(cov) > 1:
            out.append(
                f"{found.method} component {int(k)} is covered by atlas components "
                f"{sorted(cov)}: the atlas did not connect them"
            )
        for a in cov:
            seen_by.setdefault(int(a), set()).add(int(k))
    for a, ks in sorted(seen_by.items()):
        if len(ks) > 1:
            out.append(
                f"atlas component {a} covers {found.method} components {sorted(ks)}: "
                "merged by the atlas, or split by the finder (a complete finder would "
                "decide; this one is not, so either may be right)"
            )
    for a in np.unique(atlas_labels):
        if int(a) not in seen_by:
            out.append(f"atlas component {int(a)} holds no {found.method} point")
    return out
