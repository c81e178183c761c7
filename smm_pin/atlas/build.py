"""The public entry points: :func:`build_atlas` (one manifold) and :func:`all_components`."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, SmmError
from ..manifold import ManifoldSet
from ..tasks import Task
from ..validation import check_int, check_vector
from .atlas import AtlasBuilder
from .curve import CurveBuilder
from .seeds import project_seed, random_seeds, sweep_seeds

__all__ = ["all_components", "build_atlas", "make_builder"]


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
    alpha_min: float = 0.1,
    max_charts: int = 100_000,
    rng: np.random.Generator | int | None = None,
    starts: int = 200,
    tol: float = 1e-12,
    general_polytope: bool = False,
) -> ManifoldSet:
    """Cover the manifold through one seed with an atlas of charts (r = 1: a traced curve).

    Args:
        task: the task; its manifold dimension is r = n − m.
        seed: a configuration (n,) [rad / m] projected onto the manifold first;
            None finds one by Newton projection from random starts.
        sigma: chart radius σ [rad] (paper: 0.3).
        epsilon: C1 tolerance ε [rad] (paper: 0.1).
        theta: C2 angle θ [rad] (paper: π/6).
        beta: step reduction factor β (paper: 0.8).
        alpha_min: smallest step fraction α before a direction counts as a boundary.
        max_charts: stop after this many charts (``info['complete']`` is then False).
        rng: generator or integer seed for the random starts (default 0).
        starts: random starts tried when ``seed`` is None.
        tol: Newton tolerance on ‖f‖ [m / rad]; chart centres satisfy ‖f‖ ≤ 10·tol.
        general_polytope: r = 2 with the general polytope instead of exact polygons.

    Returns:
        A :class:`~smm_pin.manifold.ManifoldSet` (method ``atlas``): q = chart
        centres, one component, chart data in ``arrays`` (see :mod:`smm_pin.atlas`).

    Raises:
        InvalidParameter: bad parameters or seed; no seed found from ``starts`` starts.
        SingularConfiguration: the given seed is singular.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    params = dict(
        sigma=sigma,
        epsilon=epsilon,
        theta=theta,
        beta=beta,
        alpha_min=alpha_min,
        max_charts=max_charts,
        tol=tol,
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
        if not found:  # README: an unreachable target is zero points and exit 0, not an error
            reason = f"no seed: Newton projection from {starts} random starts never converged"
            info = {"empty_reason": reason, "complete": False}
            out = {**params, "all_components": False}
            return builder.result(params=out, seconds=time.perf_counter() - t0, extra_info=info)
        q0, err = found[0]
    builder.add_seed(q0, residual=err)
    seconds = time.perf_counter() - t0
    out_params = {**params, "seed": [float(v) for v in q0], "all_components": False}
    cpu = {"cpu_seconds": round(time.process_time() - c0, 6)}
    return builder.result(params=out_params, seconds=seconds, extra_info=cpu)


def all_components(
    task: Task,
    *,
    sigma: float = 0.3,
    epsilon: float = 0.1,
    theta: float = math.pi / 6,
    beta: float = 0.8,
    alpha_min: float = 0.1,
    max_charts: int = 100_000,
    rng: np.random.Generator | int | None = None,
    starts: int = 200,
    use_sweep: bool = True,
    sweep_n: int = 300,
    seeds: Sequence[ArrayLike] = (),
    tol: float = 1e-12,
    general_polytope: bool = False,
) -> ManifoldSet:
    """Atlases of every disjoint manifold the seeds reach, labelled by component.

    Seeds: the given ``seeds`` (projected first), one per cluster of the analytic
    sweep when a sweep plugin models the robot (``use_sweep``), then Newton
    projections of ``starts`` random starts (:func:`smm_pin.hybrid.hybrid` gives
    one seed per component found by a complete method, and no random starts).
    A seed lying on an atlas already built (within 1.5σ of a chart centre and
    re-projected through that chart within ε/2) is skipped. Component labels
    are the connected components of the chart adjacency graph, largest first,
    so atlases grown from two seeds that meet are merged.

    Args:
        task: the task.
        sigma: chart radius σ [rad].
        epsilon: C1 tolerance ε [rad].
        theta: C2 angle θ [rad].
        beta: step reduction factor β.
        alpha_min: smallest step fraction α before a direction is a boundary.
        max_charts: chart budget over all components.
        tol: Newton tolerance on ‖f‖ [m / rad].
        general_polytope: r = 2 with the general polytope instead of exact polygons.
        rng: generator or integer seed for the random starts (default 0).
        starts: random starts.
        use_sweep: also seed from the sweep's clusters when available.
        sweep_n: sweep resolution for those seeds.
        seeds: configurations (n,) to seed from first, e.g. one per known component.

    Returns:
        A :class:`~smm_pin.manifold.ManifoldSet` with every component found;
        ``info`` has ``seeds_tried``, ``seeds_skipped``, ``sweep_components``.
    """
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 0:
        raise InvalidParameter("starts", starts, "an integer ≥ 0")
    t0, c0 = time.perf_counter(), time.process_time()
    params = dict(
        sigma=sigma,
        epsilon=epsilon,
        theta=theta,
        beta=beta,
        alpha_min=alpha_min,
        max_charts=max_charts,
        tol=tol,
    )
    builder = make_builder(task, general_polytope=general_polytope, **params)
    given = [project_seed(task, q, tol=tol) for q in seeds]
    found, sweep_count = sweep_seeds(task, n=sweep_n) if use_sweep else ([], None)
    seeds = given + found
    n_fixed_seeds = len(seeds)
    t_seed = time.perf_counter()
    seeds = seeds + random_seeds(task, starts, _rng(rng), tol=tol)
    seconds_seeding = time.perf_counter() - t_seed
    skipped = grown = 0
    from_random = 0
    for k, (q, err) in enumerate(seeds):
        if builder.covers(q):
            skipped += 1
            continue
        try:
            added = builder.add_seed(q, residual=err)
        except SmmError:  # pragma: no cover - seeds are checked before
            added = 0
        if added:
            grown += 1
            from_random += int(k >= n_fixed_seeds)
    seconds = time.perf_counter() - t0
    extra = {
        "cpu_seconds": round(time.process_time() - c0, 6),
        "seeds_tried": len(seeds),
        "seeds_skipped": skipped,
        "seeds_given": len(given),
        "seeds_from_sweep": len(found),
        "atlases_from_random_seeds": from_random,
        "sweep_components": sweep_count,
        "seconds_seeding": round(seconds_seeding, 6),
    }
    out_params = {
        **params,
        "all_components": True,
        "starts": int(starts),
        "use_sweep": bool(use_sweep),
        "sweep_n": int(sweep_n),
        "rng": rng if isinstance(rng, int) else None,
    }
    return builder.result(params=out_params, seconds=seconds, extra_info=extra)
