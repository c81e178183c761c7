"""The sweep driver: grid the swept joints, solve every cell in closed form, cluster.

:func:`sweep` is the analytic method of the paper (§3, its ref. [10]) for any
arm with a registered :class:`~smm_pin.sweep.plugin.SweepPlugin`:

1. each swept joint j gets N values over its range, both ends included
   (``linspace(lower_j, upper_j, N)``; a full-turn joint gives −π and π, the
   same angle, and both are kept, as in the paper's count of 144,648 points);
2. the grid is processed in chunks of rows; the plugin returns every branch of
   every cell of a chunk, written straight into one output buffer, so peak
   memory stays near the size of the output;
3. joint limits of bounded joints filter the solutions, then, when the robot
   has a collision model (``robot.collisions``), colliding solutions are
   dropped too (:mod:`smm_pin.sweep.collisions`); both plugins (dh5 and ssik) pass here;
4. the points are clustered into disjoint manifolds, by the grid graph
   (:func:`~smm_pin.components.grid_graph.grid_components`) or by
   :class:`~smm_pin.components.clustering.TorusDBSCAN`;
5. optionally, points are added along the folds (:mod:`smm_pin.sweep.refine`).

Points come in grid order: cells in C order (first swept joint slowest), the
branches of a cell together; refined points follow.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..components.grid_graph import grid_components
from ..exceptions import InvalidParameter, NoPluginForRobot
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from ..validation import check_memory
from .collisions import COLLISION_BOUND, collision_filter, junction_collisions
from .grid import run_grid, sweep_bytes
from .plugin import SweepPlugin, find_plugin, plugins

__all__ = [
    "CLUSTERINGS",
    "DBSCAN_EPS_STEPS",
    "DBSCAN_MAX_POINTS",
    "NOISE_FRACTION",
    "sweep",
]

#: Clustering choices of :func:`sweep`.
CLUSTERINGS = ("grid", "dbscan", "none")
#: Default noise rule: components with fewer than this fraction of the points are noise.
NOISE_FRACTION = 1e-3
#: Default DBSCAN radius in grid steps.
DBSCAN_EPS_STEPS = 7.0
#: DBSCAN refuses more points than this (its neighbour graph would not fit in memory).
DBSCAN_MAX_POINTS = 3_000_000
#: Points checked against the closed form by ``check="sample"`` (about; evenly spaced).
SAMPLE_CHECK = 2_000
#: Points checked against Pinocchio, always (evenly spaced).
PINOCCHIO_CHECK = 8


def _check_int(name: str, value: object, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameter(name, value, f"an integer >= {lo}")
    if value < lo or (hi is not None and value > hi):
        raise InvalidParameter(name, value, f"an integer in [{lo}, {hi}]" if hi else f">= {lo}")
    return int(value)


def _residual(plugin, robot, task, q, check: str) -> tuple[float, int]:
    """Largest task error: closed form on a sample (or all), Pinocchio on a few points."""
    p = q.shape[0]
    if p == 0:
        return 0.0, 0
    target = np.asarray(task.target_numbers())[: plugin.forward(q[:1]).shape[1]]
    if check == "all":
        worst = 0.0
        for i in range(0, p, 1 << 20):
            worst = max(worst, float(np.max(np.abs(plugin.forward(q[i : i + (1 << 20)]) - target))))
        checked = p
    else:
        sample = q[:: max(1, p // SAMPLE_CHECK)]
        worst = float(np.max(np.linalg.norm(plugin.forward(sample) - target, axis=1)))
        checked = sample.shape[0]
    worst = max(worst, float(np.max(task.errors(q[:: max(1, p // PINOCCHIO_CHECK)]))))
    return worst, checked


def sweep(
    task: Task,
    *,
    n: int = 300,
    cluster: str = "grid",
    refine: bool | None = None,
    progress: bool = False,
    noise_fraction: float | None = None,
    eps: float | None = None,
    min_samples: int = 4,
    check: str = "sample",
    chunk_cells: int = 1 << 18,
    refine_spacing: float | None = None,
    plugin: SweepPlugin | None = None,
    record_clearance: bool = True,
) -> ManifoldSet:
    """Self-motion manifolds by the analytic sweep (paper §3).

    Args:
        task: the task (a position task for dh5; pose or axis for the ssik arms).
        n: grid points per swept joint, both ends included (≥ 2).
        cluster: ``grid`` (grid-graph connectivity, linear), ``dbscan``
            (:class:`~smm_pin.components.clustering.TorusDBSCAN`, at most
            :data:`DBSCAN_MAX_POINTS` points) or ``none`` (every point label 0).
        refine: add points along the folds, where the uniform grid leaves gaps. None
            (default): True for ``dbscan`` (its count is unreliable at tangencies without
            it: 3 instead of 2 at the paper's target, N = 300), False otherwise.
        progress: show a progress bar on stderr.
        noise_fraction: noise rule: components with fewer than
            ``max(1, ceil(noise_fraction × P))`` points are labelled −1 (P: grid points).
            None: the plugin's absolute rule (:attr:`SweepPlugin.noise_points`)
            when it has one, else :data:`NOISE_FRACTION`.
        eps: DBSCAN radius [rad]; default 7 × the grid step (0.147 rad at N = 300),
            reported as ``info["dbscan_eps"]``. With ``refine=False`` the gaps at folds
            (≈ √step) exceed any small radius and ``info["warnings"]`` says the count is
            unreliable.
        min_samples: DBSCAN core-point threshold.
        check: ``sample`` (closed-form residual of about 2,000 evenly spaced
            points) or ``all``; about 8 points are always checked with Pinocchio.
        chunk_cells: grid cells per chunk.
        refine_spacing: target spacing of refined points [rad]; default the grid step.
        plugin: use this plugin instead of looking one up.
        record_clearance: with a collision model, record every point's clearance
            (one distance query per point); False: record only that every point
            was checked free (as the hybrid's finder does).

    Returns:
        The points (method ``sweep``), component labels and diagnostics.

    Raises:
        NoPluginForRobot: no registered plugin models the robot.
        InvalidParameter: a bad option, or a task kind the plugin does not solve.
        InvalidTarget: a target the swept joints do not parametrise (dh5: the base axis),
            or one the N-point grid cannot resolve (dh5: ρ < (√5/4)·2π/(N − 1)).
    """
    t_start = time.perf_counter()
    if not isinstance(task, Task):
        raise InvalidParameter("task", task, "a Task (PositionTask, …)")
    n = _check_int("n", n, 2, 100_000)
    if cluster not in CLUSTERINGS:
        raise InvalidParameter("cluster", cluster, f"one of {', '.join(CLUSTERINGS)}")
    if refine is None:
        refine = cluster == "dbscan"
    for name, flag in (
        ("refine", refine),
        ("progress", progress),
        ("record_clearance", record_clearance),
    ):
        if not isinstance(flag, (bool, np.bool_)):
            raise InvalidParameter(name, flag, "True or False")
    if noise_fraction is not None and not (
        isinstance(noise_fraction, (int, float)) and 0.0 <= noise_fraction < 1.0
    ):
        raise InvalidParameter("noise_fraction", noise_fraction, "a number in [0, 1) or None")
    if eps is not None and not (isinstance(eps, (int, float)) and math.isfinite(eps) and eps > 0):
        raise InvalidParameter("eps", eps, "a finite number > 0 [rad] or None")
    min_samples = _check_int("min_samples", min_samples, 1)
    if check not in ("sample", "all"):
        raise InvalidParameter("check", check, "sample or all")
    chunk_cells = _check_int("chunk_cells", chunk_cells, 1)
    robot = task.robot
    plug = plugin if plugin is not None else find_plugin(robot, task.frame)
    if plug is None:
        # the robot is right but the frame is not (``--frame link3`` on dh5): say so
        frames = [f for f in robot.frames if f != task.frame and find_plugin(robot, f)]
        if frames:
            valid = f"a frame a sweep plugin solves for: {', '.join(frames)}"
            raise InvalidParameter("frame", task.frame, valid)
        from .ssik.arms import ssik_reason

        reason = ssik_reason(robot, task.frame)  # which test ruled out ssik's sweep
        raise NoPluginForRobot(robot.source, plugins(), hint=reason and f"ssik: {reason}")
    if task.kind not in plug.task_kinds:
        kinds = ", ".join(plug.task_kinds)
        raise InvalidParameter("task kind", task.kind, f"one of {kinds} (sweep plugin {plug.name})")
    plug = plug.bind(task)
    target = np.asarray(task.target_numbers(), dtype=float)
    empty_reason = plug.check_target(target)
    if empty_reason is None:
        plug.check_resolution(target, n)
    params = {"n": n, "cluster": cluster, "refine": bool(refine), "plugin": plug.name}
    info: dict = {
        "swept_joints": plug.coordinate_names(robot),
        "grid": [n] * len(plug.coordinate_names(robot)),
        "cells": n ** len(plug.coordinate_names(robot)),
        "branches": plug.n_branches,
    }

    check_memory(f"a sweep at N = {n}", sweep_bytes(plug, robot, target, n), "use a smaller N", "n")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    grid = run_grid(
        plug,
        robot,
        target,
        n,
        chunk_cells=chunk_cells,
        progress=progress,
        clearance=record_clearance,
    )
    timings["sweep_s"] = time.perf_counter() - t0
    info["grid"] = [int(v) for v in grid.valid.shape[:-1]]  # a plugin's axes may hold more
    info["cells"] = math.prod(info["grid"])
    warnings = list(plug.warnings(target))  # after the grid: a plugin may find junctions there
    junctions = list(plug.junctions(target))
    if junctions:
        info["junctions"] = len(junctions)
    q = grid.q
    p_grid = q.shape[0]
    info["valid_cells"] = grid.solved_cells
    info["grid_points"] = p_grid
    free = collision_filter(robot)
    if free is not None:
        info["colliding_points"] = grid.colliding
        warnings += junction_collisions(plug, target, junctions, free)

    refined = None
    if refine and p_grid:
        from .refine import refine_folds

        t0 = time.perf_counter()
        refined = refine_folds(plug, robot, target, grid, spacing=refine_spacing)
        timings["refine_s"] = time.perf_counter() - t0
        info["refined_points"] = int(refined.q.shape[0])
        info["refine_spacing"] = refined.spacing

    if noise_fraction is None and plug.noise_points is not None:
        min_points = max(1, int(plug.noise_points))
        info["noise_rule"] = f"components with fewer than {min_points} points are noise (-1)"
    else:
        fraction = NOISE_FRACTION if noise_fraction is None else noise_fraction
        min_points = max(1, math.ceil(fraction * p_grid))
        info["noise_rule"] = (
            f"components with fewer than {min_points} points "
            f"(noise_fraction {fraction:g} of {p_grid} grid points) are noise (-1)"
        )
    t0 = time.perf_counter()
    if cluster == "grid":
        comps = grid_components(
            grid.valid,
            grid.fold_ok,
            plug.folds,
            grid.closed,
            junctions=[(grid.index_of(par), groups) for par, groups in junctions],
            junction_radius=plug.junction_radius,
            min_points=min_points,
        )
        labels = comps.labels
        if plug.fragment_points > 0:
            from .fragments import ALL_COMPONENTS, absorb_fragments

            labels, joined = absorb_fragments(
                q,
                labels,
                robot.periodic,
                max_points=plug.fragment_points,
                radius=plug.fragment_radius,
            )
            info["fragment_joins"] = joined
            info["fragment_rule"] = (
                f"components with fewer than {plug.fragment_points} grid points join every "
                f"component within {plug.fragment_radius:g} rad"
                if plug.fragment_points < ALL_COMPONENTS
                else f"components closer than {plug.fragment_radius:g} rad are one"
            )
        info.update(
            sheets=comps.sheets,
            seam_joins=comps.seam_joins,
            fold_joins=comps.fold_joins,
            junction_joins=comps.junction_joins,
            noise_components=comps.noise_components,
        )
        if refined is not None:
            labels = np.concatenate([labels, labels[refined.parent]])
    elif cluster == "dbscan":
        pts = q if refined is None else np.concatenate([q, refined.q])
        if pts.shape[0] > DBSCAN_MAX_POINTS:
            raise InvalidParameter(
                "cluster",
                "dbscan",
                f"grid or none for more than {DBSCAN_MAX_POINTS:,} points "
                f"(n={n} gives {pts.shape[0]:,})",
            )
        step = max((a[1] - a[0]) for a in grid.axes) if n > 1 else 1.0
        eps_used = float(eps) if eps is not None else DBSCAN_EPS_STEPS * float(step)
        from ..components.clustering import TorusDBSCAN  # scikit-learn loads only for DBSCAN

        db = TorusDBSCAN(
            eps=eps_used, min_samples=min_samples, periodic=robot.periodic, min_points=min_points
        ).fit(pts)
        labels = db.labels_
        if not refine:
            warnings.append(
                "dbscan without refinement: the grid leaves gaps at the folds (≈ √step) "
                "that can split a manifold; the count is unreliable (use refine=True / drop "
                "--no-refine)"
            )
        info.update(
            dbscan_eps=eps_used, dbscan_min_samples=min_samples, dbscan_algorithm=db.algorithm_
        )
    else:
        total = p_grid + (0 if refined is None else refined.q.shape[0])
        labels = np.zeros(total, dtype=np.int64)
    timings["cluster_s"] = time.perf_counter() - t0
    if refined is not None:
        q = np.concatenate([q, refined.q])

    t0 = time.perf_counter()
    max_residual, checked = _residual(plug, robot, task, q, check)
    timings["check_s"] = time.perf_counter() - t0
    info["residual_checked"] = checked
    if q.shape[0] == 0:
        info["empty_reason"] = empty_reason or (
            f"every solution on the grid collides ({grid.colliding} dropped at n={n})"
            if grid.colliding
            else f"no grid cell has a solution at n={n}: the manifold is empty or smaller "
            "than the grid step; try a larger n"
        )
    if warnings:
        info["warnings"] = warnings
    # the sweep's bound: every manifold whose swept-joint projection is at least two grid
    # cells wide has grid points (check_resolution passed); nothing dropped as noise;
    # DBSCAN only on the refined set
    n_noise = int(np.count_nonzero(labels < 0))
    complete_kind = plug.is_complete_finder(task.kind)
    info["complete"] = complete_kind and bool(
        (empty_reason is not None)
        or (cluster != "none" and n_noise == 0 and (cluster == "grid" or refine))
    )
    if not complete_kind:
        proven = [k for k in plug.task_kinds if plug.is_complete_finder(k)]
        info["incomplete_reason"] = plug.incomplete_reason(task.kind) or (
            f"sweep plugin {plug.name} is not proven a complete finder for {task.kind} "
            f"tasks (only for: {', '.join(proven) or 'none'}); use smm ca or hybrid"
        )
    info["complete_bound"] = (
        "closed form: out of reach"
        if empty_reason is not None
        else plug.completeness_bound(task.kind)
        + ("" if cluster != "dbscan" or refine else "; dbscan without refinement: unreliable")
        + ("" if free is None else COLLISION_BOUND)
    )
    info.update({k: round(v, 6) for k, v in timings.items()})
    result = ManifoldSet(
        q=q,
        component=labels,
        method="sweep",
        robot=robot.source,
        task=task.to_dict(),
        joint_names=list(robot.joint_names),
        params=params,
        seconds=time.perf_counter() - t_start,
        max_residual=max_residual,
        locked_joints=list(robot.locked_joints),
        info=info,
    )
    if free is None:
        return result
    from ..collision.record import record_checked_free, record_collisions

    t0 = time.perf_counter()
    if record_clearance:
        result = record_collisions(result, robot, known=grid.clearance)
    else:
        result = record_checked_free(result, robot)
    result.info["clearance_s"] = round(time.perf_counter() - t0, 6)
    result.seconds = time.perf_counter() - t_start
    return result
