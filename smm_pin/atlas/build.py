"""The public entry points: :func:`build_atlas` (one manifold) and :func:`all_components`."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..ca.automaton import DEFAULT_SEEDS
from ..collision.record import record_collisions
from ..components.unseen import DEFAULT_UNSEEN_BOUND
from ..exceptions import InvalidParameter
from ..finder import FINDER_CELL
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from ..validation import check_covered_dimension, check_int, check_vector
from .atlas import AtlasBuilder
from .collide import COLLISION_RESOLUTION
from .cover import cover_components
from .curve import CurveBuilder
from .cuts import DEFAULT_ALPHA_MIN
from .seeds import first_good_seed, project_seed, random_seeds

__all__ = [
    "DEFAULT_CA_CELL",
    "DEFAULT_CA_SEEDS",
    "SEEDINGS",
    "all_components",
    "build_atlas",
    "make_builder",
]

#: Seeding strategies of :func:`all_components`.
SEEDINGS = ("finder", "random")
#: Cell side of the CA finder behind the atlas's default seeding [rad]: the finder's
#: (:data:`smm_pin.finder.FINDER_CELL`), as for the hybrid. It was 0.2 before issue 19,
#: which merged components 0.18 rad apart into one and called the count complete.
DEFAULT_CA_CELL = FINDER_CELL
#: CA box samples per full round behind the atlas's default seeding: the automaton's own
#: (:data:`smm_pin.ca.automaton.DEFAULT_SEEDS`; 1,024 before issue 19): one budget.
DEFAULT_CA_SEEDS = DEFAULT_SEEDS


def make_builder(task: Task, **params) -> AtlasBuilder | CurveBuilder:
    """The builder for the task's manifold dimension: a curve tracer for r = 1, else an atlas."""
    if not isinstance(task, Task):
        raise InvalidParameter("task", type(task).__name__, "a smm_pin Task")
    if task.redundancy == 1:
        params.pop("general_polytope", None)
        return CurveBuilder(task, **params)
    return AtlasBuilder(task, **params)


def _rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool)):
        return np.random.default_rng(0 if rng is None else int(rng))
    raise InvalidParameter("rng", rng, "an integer seed or a numpy Generator")


def build_atlas(
    task: Task,
    seed: ArrayLike | None = None,
    *,
    sigma: float = 0.3,
    epsilon: float = 0.1,
    theta: float = math.pi / 6,
    beta: float = 0.8,
    alpha_min: float = DEFAULT_ALPHA_MIN,
    max_charts: int = 100_000,
    rng: np.random.Generator | int | None = None,
    starts: int = 200,
    tol: float = 1e-12,
    general_polytope: bool = False,
    collision_resolution: float = COLLISION_RESOLUTION,
) -> ManifoldSet:
    """Cover the manifold through one seed with an atlas of charts (r = 1: a traced curve).

    Args:
        task: the task; its manifold dimension is r = n − m.
        seed: a configuration (n,) [rad / m] projected onto the manifold first;
            None finds one by Newton projection from random starts (none
            converging gives an empty result with ``info["empty_reason"]``).
        sigma: chart radius σ [rad] (paper: 0.3).
        epsilon: C1 tolerance ε [rad] (paper: 0.1).
        theta: C2 angle θ [rad] (paper: π/6).
        beta: step reduction factor β (paper: 0.8).
        alpha_min: the step floor α_min (see :mod:`smm_pin.atlas.cuts`).
        max_charts: stop after this many charts (``info['complete']`` is then False).
        rng: generator or integer seed for the random starts (default 0).
        starts: random starts tried when ``seed`` is None.
        tol: Newton tolerance on ‖f‖ [m / rad]; chart centres satisfy ‖f‖ ≤ 10·tol.
        general_polytope: r = 2 with the general polytope instead of exact polygons.
        collision_resolution: with a collision model on the robot, how closely a
            chart cut at a collision boundary is located along the step [rad]
            (:mod:`smm_pin.atlas.collide`).

    Returns:
        A :class:`~smm_pin.manifold.ManifoldSet` (method ``atlas``): q = chart
        centres, one component, chart data in ``arrays`` (see :mod:`smm_pin.atlas`).

    Raises:
        InvalidParameter: bad parameters or seed (also a seed in collision, when the
            robot has a collision model).
        SingularConfiguration: the given seed is singular.
    """
    check_covered_dimension(task, "the atlas")
    t0, c0 = time.perf_counter(), time.process_time()
    params = dict(
        sigma=sigma,
        epsilon=epsilon,
        theta=theta,
        beta=beta,
        alpha_min=alpha_min,
        max_charts=max_charts,
        tol=tol,
        collision_resolution=collision_resolution,
    )
    builder = make_builder(task, general_polytope=general_polytope, **params)
    if seed is not None:
        seed = check_vector("seed configuration", seed, task.robot.nq, "joint values [rad / m]")
        q0, err = project_seed(task, seed, tol=tol)
    else:
        starts = check_int("starts", starts, low=1)
        gen = _rng(rng)
        found = []
        for _ in range(int(starts)):
            found = random_seeds(task, 1, gen, tol=tol)
            if found:
                break
        if not found:
            out_params = {**params, "seed": None, "all_components": False}
            reason = (
                f"no random start converged onto the manifold ({int(starts)} starts): "
                "the target is probably unreachable"
            )
            extra = {"cpu_seconds": round(time.process_time() - c0, 6), "empty_reason": reason}
            extra["complete"] = False
            seconds = time.perf_counter() - t0
            empty = builder.result(params=out_params, seconds=seconds, extra_info=extra)
            record_collisions(empty, task.robot)
            return empty
        q0, err = found[0]
    builder.add_seed(q0, residual=err)
    out_params = {**params, "seed": [float(v) for v in q0], "all_components": False}
    result = builder.result(params=out_params, seconds=0.0, extra_info={})
    record_collisions(result, task.robot)
    result.seconds = time.perf_counter() - t0
    result.info["cpu_seconds"] = round(time.process_time() - c0, 6)
    result.info["charts_per_second"] = (
        round(result.info["charts"] / result.seconds, 1) if result.seconds > 0 else None
    )
    return result


def _random_seeding(builder, task, rng, *, starts, max_starts, bound, tol) -> dict:
    """Batches of random starts until the Good–Turing unseen mass ≤ bound, or the budget.

    A converged start hits the component of the chart that covers it, or grows
    a new atlas (its first chart). Hits are counted per final component label.
    As in the CA, the bound counts as met only with at least ⌈3 / bound⌉ hits
    (U resolves only 1 / hits).
    """
    from ..components.unseen import completeness_summary, good_turing_unseen

    min_hits = math.ceil(3.0 / bound)
    hit_charts: list[int] = []
    tried = batches = 0
    while tried < max_starts:
        count = min(starts, max_starts - tried)
        tried += count
        batches += 1
        for q, err in random_seeds(task, count, rng, tol=tol):
            c = builder.covering(q)
            if c < 0:
                first = len(builder.index.points)
                if builder.add_seed(q, residual=err):
                    c = first
            if c >= 0:
                hit_charts.append(c)
        labels = builder.chart_labels()
        hits = np.bincount(labels[hit_charts], minlength=int(labels.max(initial=-1)) + 1)
        if len(hit_charts) >= min_hits and good_turing_unseen(hits) <= bound:
            break
    labels = builder.chart_labels()
    hits = np.bincount(labels[hit_charts], minlength=int(labels.max(initial=-1)) + 1)
    out = completeness_summary(hits, bound=bound)
    out["complete"] = bool(out["complete"] and len(hit_charts) >= min_hits)
    out["min_hits"] = min_hits
    out["starts_tried"] = tried
    out["start_batches"] = batches
    return out


def all_components(
    task: Task,
    *,
    sigma: float = 0.3,
    epsilon: float = 0.1,
    theta: float = math.pi / 6,
    beta: float = 0.8,
    alpha_min: float = DEFAULT_ALPHA_MIN,
    max_charts: int = 100_000,
    seeding: str = "finder",
    finder: str = "auto",
    finder_result: ManifoldSet | None = None,
    use_sweep: bool = True,
    sweep_n: int | None = None,
    ca_cell: float = DEFAULT_CA_CELL,
    ca_seeds: int = DEFAULT_CA_SEEDS,
    rng: np.random.Generator | int | None = None,
    starts: int = 200,
    max_starts: int = 5000,
    unseen_bound: float = DEFAULT_UNSEEN_BOUND,
    seeds: Sequence[ArrayLike] = (),
    tol: float = 1e-12,
    general_polytope: bool = False,
    collision_resolution: float = COLLISION_RESOLUTION,
) -> ManifoldSet:
    """Atlases of every disjoint manifold, labelled by component.

    Seeding (``seeding``):

    - ``"finder"`` (default): a complete finder (:func:`smm_pin.finder.find_components`:
      the sweep where a plugin applies, else the cellular automaton) gives points on
      every component; each is seeded, and finder points not covered by a chart
      seed new atlases until covered (:func:`smm_pin.atlas.cover.cover_components`).
      Singular components (J rank-deficient everywhere) are kept as the finder's
      points, flagged in ``info["component_singular"]``. ``complete`` is true only
      when the finder is complete, every finder point is covered and finder and
      atlas agree (``info["disagreements"]`` empty), within the chart budget.
    - ``"random"``: Newton projections of random starts, in batches of ``starts``,
      until the Good–Turing unseen mass (:mod:`smm_pin.components.unseen`) is at most
      ``unseen_bound`` with at least ⌈3 / ``unseen_bound``⌉ hits, or
      ``max_starts`` are spent; ``info`` has the
      per-component hit counts, the estimate and ``unseen_bound_met``.
      ``complete`` is always false: the estimate is about the random starts'
      Newton basins, and a small component may have a tiny basin.

    The given ``seeds`` are tried first (a bad one is skipped and reported). A
    seed on an atlas already built is not grown again. Labels are the connected
    components of the chart adjacency graph, largest first (singular components
    after them).

    Args:
        task: the task.
        sigma: chart radius σ [rad].
        epsilon: C1 tolerance ε [rad].
        theta: C2 angle θ [rad].
        beta: step reduction factor β.
        alpha_min: the step floor α_min (see :mod:`smm_pin.atlas.cuts`).
        max_charts: chart budget over all components.
        seeding: ``finder`` or ``random``.
        finder: ``auto``, ``sweep`` or ``ca`` (finder seeding).
        finder_result: a finder's result to seed from instead of running the finder.
        use_sweep: False forbids the sweep as the finder (``auto`` then means CA).
        sweep_n: sweep resolution of the finder (None: the plugin's ``finder_n``).
        ca_cell: cell side of the CA finder [rad].
        ca_seeds: CA seed samples per round.
        rng: generator or integer seed for the random starts (default 0).
        starts: random starts per batch (random seeding).
        max_starts: random-start budget (random seeding).
        unseen_bound: bound on the Good–Turing unseen mass (random seeding).
        seeds: configurations (n,) to seed from first.
        tol: Newton tolerance on ‖f‖ [m / rad].
        general_polytope: r = 2 with the general polytope instead of exact polygons.
        collision_resolution: with a collision model on the robot, how closely a
            chart cut at a collision boundary is located along the step [rad].

    Returns:
        A :class:`~smm_pin.manifold.ManifoldSet` (method ``atlas``): q = the chart
        centres, then the points of singular components (no charts); chart data in
        ``arrays``. ``empty_reason`` is set when nothing was found.
    """
    if seeding not in SEEDINGS:
        raise InvalidParameter("seeding", seeding, f"one of {', '.join(SEEDINGS)}")
    for name, v, lo in (("starts", starts, 0), ("max_starts", max_starts, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InvalidParameter(name, v, f"an integer ≥ {lo}")
    check_covered_dimension(task, "the atlas")
    t0, c0 = time.perf_counter(), time.process_time()
    params = dict(
        sigma=sigma,
        epsilon=epsilon,
        theta=theta,
        beta=beta,
        alpha_min=alpha_min,
        max_charts=max_charts,
        tol=tol,
        collision_resolution=collision_resolution,
    )
    builder = make_builder(task, general_polytope=general_polytope, **params)
    extra: dict = {"seeding": seeding}
    warnings: list[str] = []
    projected = []
    for q in seeds:
        seed, failed = first_good_seed(task, [q], tol=tol)
        warnings += [f"given seed skipped: {m}" for m in failed]
        if seed is not None:
            projected.append(seed)
    t_seed = time.perf_counter()
    found = None
    if seeding == "finder":
        found = finder_result
        if found is None:
            from ..finder import find_components

            choice = "ca" if (finder == "auto" and not use_sweep) else finder
            found = find_components(
                task, choice, sweep_n=sweep_n, ca_cell=ca_cell, ca_seeds=ca_seeds
            )
        extra.update(_finder_info(found))
    # a complete finder decides the count: one atlas per finder component (issue 19)
    atlases = None
    if found is not None and extra["finder_complete"] and found.points:
        from .partition import cover_by_component

        def make(budget: int):
            return make_builder(
                task, general_polytope=general_polytope, **{**params, "max_charts": budget}
            )

        atlases = cover_by_component(
            make,
            task,
            found,
            max_charts=max_charts,
            tol=tol,
            seeds=_seeds_by_component(projected, found, task),
        )
        given = len(projected)
    else:
        given = 0
        for seed in projected:
            if not builder.covers(seed[0]) and builder.add_seed(*seed):
                given += 1
    extra["seeds_given"] = len(seeds)
    extra["atlases_from_given_seeds"] = given
    coverage = None
    if seeding == "random":
        stats = _random_seeding(
            builder,
            task,
            _rng(rng),
            starts=max(int(starts), 1),
            max_starts=int(max_starts),
            bound=unseen_bound,
            tol=tol,
        )
        # the stopping rule's verdict; random starts never make the result complete
        extra["unseen_bound_met"] = stats.pop("complete")
        extra.update(stats)
    elif atlases is not None:
        coverage = atlases.coverage
        extra.update(coverage.info)
    else:
        coverage = cover_components(builder, task, found, tol=tol)
        extra["one_atlas_per_component"] = False
        extra.update(coverage.info)
    seconds_seeding = time.perf_counter() - t_seed
    if atlases is not None:
        from .partition import merge_results

        result = merge_results(atlases, task)
        truncated = atlases.truncated
    else:
        result = builder.result(params={}, seconds=0.0, extra_info={})
        truncated = builder.truncated
    info = result.info
    if coverage is not None:
        result = _with_singular(result, coverage, task)
        info = result.info
        info["disagreements"] = coverage.disagreements
        info["finder_decides"] = list(atlases.notes) if atlases is not None else []
        if atlases is not None:  # label j of the result is finder component ...[j]
            sing = [int(k) for k, v in sorted(coverage.singular.items()) if v]
            info["component_finder_label"] = [*atlases.finder_labels, *sing]
        n_atlas = result.n_components
        if n_atlas != found.n_components:
            info["disagreements"].append(
                f"{found.method} found {found.n_components} components, the atlas "
                f"(with singular ones) {n_atlas}"
                + (
                    f": the {found.method} is complete, so its count is right; the atlas "
                    "misses the components named above"
                    if atlases is not None
                    else f": the {found.method} is not complete, so either may be wrong"
                )
            )
        info["complete_bound"] = (
            "the finder's bound (finder_complete_bound), one atlas per finder component, and "
            "every finder point within σ of a chart of its own component's atlas"
            if atlases is not None
            else "the finder is not complete: no bound"
        )
        info["complete"] = bool(
            extra["finder_complete"]
            and not truncated
            and not coverage.disagreements
            and info.get("unbounded_charts", 0) == 0
        )
    else:
        info["complete"] = False
    warnings = warnings + info.get("warnings", [])
    info.update(extra)
    info["warnings"] = warnings
    info["seconds_seeding"] = round(seconds_seeding, 6)
    info["cpu_seconds"] = round(time.process_time() - c0, 6)
    if result.points == 0:
        info["empty_reason"] = _empty_reason(task, seeding, info)
    record_collisions(result, task.robot)
    result.seconds = time.perf_counter() - t0
    info["charts_per_second"] = (
        round(info["charts"] / result.seconds, 1) if result.seconds > 0 else None
    )
    result.params = {
        **params,
        "all_components": True,
        "seeding": seeding,
        "finder": finder if seeding == "finder" else None,
        "starts": int(starts),
        "max_starts": int(max_starts),
        "unseen_bound": float(unseen_bound),
        "use_sweep": bool(use_sweep),
        "sweep_n": None if sweep_n is None else int(sweep_n),  # None: the plugin's finder_n
        "ca_cell": float(ca_cell),
        "ca_seeds": int(ca_seeds),
        "rng": rng if isinstance(rng, int) else None,
    }
    return result


def _seeds_by_component(projected: list, found: ManifoldSet, task: Task) -> dict[int, list]:
    """Given seeds ``(q, residual)`` assigned to the finder component of their nearest point."""
    from ..components.neighbors import WrappedKDTree

    keep = found.component >= 0
    if not projected or not keep.any():
        return {}
    tree = WrappedKDTree(found.q[keep], task.robot.periodic)
    _, idx = tree.query(np.array([q for q, _ in projected]))
    labels = found.component[keep][np.ravel(idx)]
    out: dict[int, list] = {}
    for seed, k in zip(projected, labels.tolist(), strict=True):
        out.setdefault(int(k), []).append(seed)
    return out


def _finder_info(found: ManifoldSet) -> dict:
    """The finder's figures as reported by the atlas."""
    fi = found.info
    # the sweep is exhaustive over its grid (all branches): complete unless it says otherwise
    complete = fi.get("complete", found.method == "sweep" and found.points > 0)
    out = {
        "finder": found.method,
        "finder_components": found.n_components,
        "finder_component_sizes": found.component_sizes,
        "finder_points": found.points,
        "finder_complete": bool(complete),
        "finder_seconds": round(float(found.seconds), 6),
    }
    keys = ("component_hits", "unseen_mass", "unseen_bound", "samples", "empty_reason")
    for key in (*keys, "complete_bound"):
        if key in fi:
            out[f"finder_{key}"] = fi[key]
    if "finder_fallback" in fi:
        out["finder_fallback"] = fi["finder_fallback"]
    return out


def _with_singular(result: ManifoldSet, coverage, task: Task) -> ManifoldSet:
    """Append the singular components' points (labelled after the atlas's) to ``result``."""
    n_atlas = result.n_components
    flags = [False] * n_atlas
    parts_q, parts_c = [result.q], [result.component]
    sing_labels = [k for k, v in sorted(coverage.singular.items()) if v]
    for j, k in enumerate(sing_labels):
        pts = coverage.singular_points[coverage.singular_labels == k]
        parts_q.append(pts)
        parts_c.append(np.full(len(pts), n_atlas + j, dtype=np.int64))
        flags.append(True)
    if sing_labels:
        extra = np.concatenate(parts_q[1:])
        result.max_residual = max(result.max_residual, float(task.errors(extra).max()))
        result.q = np.concatenate(parts_q)
        result.component = np.concatenate(parts_c)
    result.info["component_singular"] = flags
    result.info["singular_components"] = len(sing_labels)
    return result


def _empty_reason(task: Task, seeding: str, info: dict) -> str:
    """Why an atlas run found nothing."""
    if seeding == "random":
        return (
            f"no random start converged onto the manifold ({info.get('starts_tried', 0)} "
            "starts): the target is probably unreachable"
        )
    reason = info.get("finder_empty_reason")
    if reason:
        return f"{info.get('finder', 'the finder')} found nothing: {reason}"
    return f"{info.get('finder', 'the finder')} found no point on the manifold"
