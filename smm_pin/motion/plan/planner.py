"""The public entry :func:`plan`: a least-cost joint path along a tool path, over every component.

Steps: sample every waypoint's whole self-motion set (:mod:`.samples`), join
consecutive waypoints' samples within the step bound (:mod:`.graph`), find the
least-cost route by dynamic programming (:mod:`.dp`), refine it continuously on
the manifolds (:mod:`.refine`), then check every bound on what is returned
(:mod:`.checks`). An infeasible path is an answer (``feasible=False`` with the
first waypoint where every route ends and why), never an exception.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...exceptions import InvalidParameter
from ...kinematics.catalog import load_robot
from ...kinematics.robot import Robot
from ...kinematics.tasks import TASK_KINDS, Task, make_task
from .checks import check_plan, diagnose, midpoints, polish, prepare_start
from .distributed import sample_waypoints
from .dp import DPResult, cyclic_route, open_route
from .graph import Edges, build_graph, component_changes, edge_is_free
from .refine import path_cost, refine_path
from .result import PlanResult
from .samples import WaypointSamples

__all__ = ["COSTS", "MAX_COLLISION_ROUNDS", "plan"]

#: Cost names :func:`plan` accepts.
COSTS = ("length",)
#: Lazy collision rounds (DP, check the route's edges, drop colliding ones) at most.
MAX_COLLISION_ROUNDS = 200


def _check_number(name: str, value: object, valid: str, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidParameter(name, value, valid)
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0):
        raise InvalidParameter(name, value, valid)
    return v


def _waypoint_array(waypoints: ArrayLike, kind: str) -> NDArray[np.float64]:
    width = 3 if kind == "position" else 6
    try:
        w = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidParameter("waypoints", waypoints, f"a (K, {width}) array of numbers") from err
    if w.ndim != 2 or w.shape[1] != width or w.shape[0] < 2:
        raise InvalidParameter(
            "waypoints shape", w.shape, f"(K, {width}) with K ≥ 2 for a {kind} task"
        )
    bad = np.flatnonzero(~np.all(np.isfinite(w), axis=1))
    if bad.size:
        raise InvalidParameter(
            f"waypoint {int(bad[0])}", w[bad[0]].tolist(), "finite numbers (no NaN or inf)"
        )
    return w


def _weights(weights: Sequence[float] | None, robot: Robot) -> NDArray[np.float64]:
    if weights is None:
        return np.ones(robot.nq)
    try:
        w = np.asarray(weights, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidParameter("weights", weights, f"{robot.nq} numbers ≥ 0") from err
    if w.shape != (robot.nq,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not w.any():
        raise InvalidParameter(
            "weights", weights, f"{robot.nq} finite numbers ≥ 0, not all zero (one per joint)"
        )
    return w


def _route_edges(
    layers: list[WaypointSamples], nodes: NDArray[np.int64], cyclic: bool
) -> list[tuple[int, NDArray, NDArray]]:
    k_layers = len(layers)
    count = k_layers if cyclic else k_layers - 1
    return [
        (k, layers[k].q[nodes[k]], layers[(k + 1) % k_layers].q[nodes[(k + 1) % k_layers]])
        for k in range(count)
    ]


def _solve(
    layers: list[WaypointSamples], edges: list[Edges], cyclic: bool, fixed: bool, max_starts: int
) -> DPResult:
    if cyclic:
        return cyclic_route(
            [s.size for s in layers],
            edges,
            start_layer=0 if fixed else None,
            max_starts=max_starts,
        )
    return open_route(np.zeros(layers[0].size), edges)


def plan(
    robot: str | Path | Robot,
    task_kind: str,
    waypoints: ArrayLike,
    *,
    frame: str | None = None,
    max_step: float = 0.1,
    cyclic: bool = False,
    start: ArrayLike | None = None,
    cost: str = "length",
    weights: Sequence[float] | None = None,
    resolution: float | None = None,
    scene: object | None = None,
    tool_axis: str = "z",
    finder: str = "auto",
    sweep_n: int | None = None,
    ca_cell: float | None = None,
    refine: bool = True,
    max_cyclic_starts: int = 4096,
    collision_resolution: float = 0.02,
    workers: int = 1,
    scheduler: object = None,
) -> PlanResult:
    """Plan a least-cost joint path along a tool path over every self-motion component.

    Every waypoint's whole self-motion set is sampled by a complete finder and thinned
    to ``resolution``; consecutive waypoints' samples within ``max_step`` are joined;
    dynamic programming finds the least-cost route over every component (exact over
    this sample graph; a cyclic path by branch and bound over its starts, see
    :mod:`smm_pin.motion.plan.dp`); the route is then refined continuously on the
    manifolds (:mod:`smm_pin.motion.plan.refine`) and every bound is checked on the
    result.

    Args:
        robot: ``dh5``, an example-robot-data name, a URDF path, or a :class:`Robot`
            (its collision model, if any, is used).
        task_kind: ``position``, ``pose`` or ``axis``.
        waypoints: task targets (K, m), K ≥ 2: ``x y z`` [m] (position), ``x y z roll
            pitch yaw`` [m, rad] (pose), ``x y z dx dy dz`` (axis), as :func:`make_task`.
        frame: task frame (the robot's default tool frame when None).
        max_step: the largest change of any joint between consecutive waypoints,
            wrap-aware [rad; m for prismatic joints].
        cyclic: the path is closed: the plan returns to its own start, the closing step
            q[K−1] → q[0] obeys ``max_step`` and counts in the cost.
        start: a fixed first configuration (n,); its task error at waypoint 0 must be
            ≤ :data:`~smm_pin.motion.plan.checks.START_TOL` (it is then projected onto
            the task, moving it by about that much; the move is ``info["start_moved"]``).
        cost: ``length``: Σ ‖diag(weights) · wrap(q[k+1] − q[k])‖₂ [rad].
        weights: per-joint cost weights (n,) ≥ 0 (None: ones).
        resolution: joint-space voxel side of the samples [rad] (None: max_step / 2 for
            a one-dimensional self-motion, max_step for r ≥ 2, where samples grow as
            resolution^−r).
        scene: obstacles (a scene file or :class:`~smm_pin.collision.Scene`): the robot
            is loaded with a collision model (self-collision included).
        tool_axis: the tool axis of an ``axis`` task (``x``, ``y`` or ``z``).
        finder: ``auto``, ``sweep`` or ``ca`` (:func:`smm_pin.finder.find_components`).
        sweep_n: sweep points per swept joint (None: the plugin's ``finder_n``, at
            least 2π / resolution + 1).
        ca_cell: CA cell side [rad] (None: ``resolution``).
        refine: refine the grid route continuously (False: return the grid route).
        max_cyclic_starts: cyclic paths: the most starts evaluated exactly.
        collision_resolution: with collisions, spacing of the checks along every step
            (largest joint change) [rad].
        workers: threads of the graph's neighbour queries (−1: every core; 1: one, the
            default on a shared machine).
        scheduler: where the waypoints are sampled (they are independent): None (this
            process, in turn), ``"local"`` (a new local Dask cluster, one process per
            core), ``"tcp://HOST:PORT"`` (a running scheduler) or a
            ``distributed.Client`` — the map engine's cluster
            (:mod:`smm_pin.motion.plan.distributed`). The plan is the same.

    Returns:
        The :class:`PlanResult`.

    Raises:
        InvalidParameter: a bad option, waypoint array, weights or start.
        InvalidTarget: a waypoint the task kind cannot take.
        MemoryBudgetExceeded: the sample graph would not fit in the memory budget.
    """
    t0 = time.perf_counter()
    if task_kind not in TASK_KINDS:
        raise InvalidParameter("task kind", task_kind, f"one of {', '.join(sorted(TASK_KINDS))}")
    if cost not in COSTS:
        raise InvalidParameter("cost", cost, f"one of {', '.join(COSTS)}")
    if not isinstance(cyclic, bool):
        raise InvalidParameter("cyclic", cyclic, "True or False")
    if not isinstance(refine, bool):
        raise InvalidParameter("refine", refine, "True or False")
    max_step = _check_number("max_step", max_step, "a finite step > 0 [rad / m]")
    if resolution is not None:
        resolution = _check_number("resolution", resolution, "a finite voxel side > 0 [rad]")
    coll_res = _check_number(
        "collision_resolution", collision_resolution, "a finite spacing > 0 [rad]"
    )
    if isinstance(workers, bool) or not isinstance(workers, int) or workers == 0 or workers < -1:
        raise InvalidParameter("workers", workers, "an integer ≥ 1, or −1 for every core")
    if isinstance(max_cyclic_starts, bool) or not isinstance(max_cyclic_starts, int):
        raise InvalidParameter("max_cyclic_starts", max_cyclic_starts, "an integer ≥ 1")
    if max_cyclic_starts < 1:
        raise InvalidParameter("max_cyclic_starts", max_cyclic_starts, "an integer ≥ 1")
    wp = _waypoint_array(waypoints, task_kind)
    rob = load_robot(robot, frame=frame, scene=scene) if scene is not None else load_robot(robot)
    w = _weights(weights, rob)
    options = {"tool_axis": tool_axis} if task_kind == "axis" else {}
    tasks: list[Task] = [make_task(rob, task_kind, t, frame, **options) for t in wp]
    q_start, start_moved = prepare_start(tasks[0], start)
    if resolution is not None:
        res = resolution
    else:  # samples grow as resolution^−r: a coarser default for r ≥ 2 (see docs/plan.md)
        res = max_step / 2 if tasks[0].redundancy == 1 else max_step

    # 1. samples
    t_samples = time.perf_counter()
    layers = sample_waypoints(
        tasks, res, finder=finder, sweep_n=sweep_n, ca_cell=ca_cell, scheduler=scheduler
    )
    components = [s.n_components for s in layers]
    if q_start is not None:
        label = -1
        if layers[0].size:
            d = rob.distance(layers[0].q, q_start)
            label = int(layers[0].component[int(np.argmin(d))])
        layers[0] = WaypointSamples(
            q=q_start[None, :],
            component=np.array([label]),
            n_components=layers[0].n_components,
            finder="start",
            complete=True,
            found=1,
            seconds=0.0,
        )
    t_graph = time.perf_counter()

    # 2. graph
    k_layers = len(layers)
    pairs = [(k, (k + 1) % k_layers) for k in range(k_layers if cyclic else k_layers - 1)]
    edges = build_graph([s.q for s in layers], pairs, rob, max_step, w, workers)
    t_dp = time.perf_counter()

    # 3. dynamic program, with lazy collision checks of the route's edges
    removed = 0
    rounds = 0
    collided: set[int] = set()
    while True:
        route = _solve(layers, edges, cyclic, q_start is not None, max_cyclic_starts)
        rounds += 1
        if route.nodes is None or rob.collisions is None or rounds > MAX_COLLISION_ROUNDS:
            break
        clash = False
        for k, qa, qb in _route_edges(layers, route.nodes, cyclic):
            if not edge_is_free(rob, qa, qb, coll_res):
                e = edges[k]
                mask = (e.src == route.nodes[k]) & (e.dst == route.nodes[(k + 1) % k_layers])
                e.remove(mask)
                removed += int(mask.sum())
                collided.add(k)
                clash = True
        if not clash:
            break
    t_refine = time.perf_counter()

    info: dict = {
        "finder": sorted({s.finder for s in layers}),
        "finder_complete": bool(all(s.complete for s in layers)),
        "samples_per_waypoint": [s.size for s in layers],
        "finder_points_per_waypoint": [s.found for s in layers],
        "edges_per_step": [e.size for e in edges],
        "collision_edges_removed": removed,
        "collision_rounds": rounds if rob.collisions is not None else 0,
        "start_moved": start_moved,
        "dp": route.info,
        "seconds_samples": round(t_graph - t_samples, 6),
        "seconds_graph": round(t_dp - t_graph, 6),
        "seconds_dp": round(t_refine - t_dp, 6),
    }
    notes = {k: s.info for k, s in enumerate(layers) if s.info}
    if notes:
        info["finder_notes"] = {str(k): v for k, v in notes.items()}
    meta = {
        "waypoints": wp,
        "cyclic": cyclic,
        "max_step": max_step,
        "resolution": res,
        "components_per_waypoint": components,
        "robot": rob.source,
        "task": {k: v for k, v in tasks[0].to_dict().items() if k != "target"},
        "joint_names": list(rob.joint_names),
        "locked_joints": list(rob.locked_joints),
        "cost_name": cost,
        "weights": None if weights is None else w.tolist(),
        "start": None if q_start is None else q_start.tolist(),
    }

    def infeasible(reason: str, extra: dict) -> PlanResult:
        info.update(extra)
        return PlanResult(
            feasible=False,
            q=np.zeros((0, rob.nq)),
            cost=None,
            grid_cost=None,
            component_changes=[],
            infeasible_reason=reason,
            seconds=time.perf_counter() - t0,
            max_residual=0.0,
            midpoint_error=0.0,
            optimality="no route over the sample graph obeys the bounds",
            info=info,
            **meta,
        )

    if route.nodes is None:
        reason, extra = diagnose(
            tasks, layers, edges, route, cyclic=cyclic, max_step=max_step, collided=collided
        )
        return infeasible(reason, extra)

    q_grid = np.array([layers[k].q[route.nodes[k]] for k in range(k_layers)])
    q_grid = polish(tasks, q_grid, fixed_first=q_start is not None)
    grid_cost = path_cost(rob, q_grid, w, cyclic)

    def segment_free(qa: NDArray, qb: NDArray) -> bool:
        return edge_is_free(rob, qa, qb, coll_res)

    seg = segment_free if rob.collisions is not None else None
    q_plan = q_grid
    if refine:
        ref = refine_path(
            tasks,
            q_grid,
            max_step=max_step,
            weights=w,
            cyclic=cyclic,
            fixed_first=q_start is not None,
            segment_free=seg,
        )
        q_plan = ref.q
        info["refine"] = {
            "iterations": ref.iterations,
            "converged": ref.converged,
            "global_steps": ref.global_steps,
            "local_sweeps": ref.local_sweeps,
        }
    problems = check_plan(tasks, q_plan, max_step=max_step, cyclic=cyclic, start=q_start, seg=seg)
    if problems and refine:  # never return a plan that breaks a bound: the grid route instead
        info["refine_rejected"] = problems[0]
        q_plan = q_grid
        problems = check_plan(
            tasks, q_plan, max_step=max_step, cyclic=cyclic, start=q_start, seg=seg
        )
    if problems:
        return infeasible(f"the route breaks a bound: {problems[0]}", {"problems": problems})
    mid = midpoints(tasks, q_plan, max_step=max_step, cyclic=cyclic)
    if mid["failed"] is not None:
        return infeasible(mid["failed"], {})
    final_cost = path_cost(rob, q_plan, w, cyclic)
    info["cost_moved"] = grid_cost - final_cost
    info["seconds_refine"] = round(time.perf_counter() - t_refine, 6)
    labels = [s.component for s in layers]
    changes = component_changes(labels, edges, route.nodes)
    if route.exact:
        optimality = (
            "grid cost exact over the sample graph"
            + (" (cyclic: branch and bound over every start)" if cyclic else "")
            + "; refined to a local optimum of the continuous cost from it"
        )
    else:
        optimality = (
            f"grid cost within {route.cost - route.lower_bound:.6g} of the sample graph's "
            f"optimum (cyclic: {max_cyclic_starts} starts evaluated, bound not closed); "
            "refined to a local optimum of the continuous cost from it"
        )
    incomplete = [k for k, s in enumerate(layers) if not s.complete]
    if incomplete:
        shown = ", ".join(str(k) for k in incomplete[:10]) + (" …" if len(incomplete) > 10 else "")
        optimality += (
            f"; the finder's completeness bound did not hold at waypoint(s) {shown} "
            "(see info['finder_notes']): there the samples may miss a component"
        )
    errors = np.array([t.error(q) for t, q in zip(tasks, q_plan, strict=True)])
    return PlanResult(
        feasible=True,
        q=q_plan,
        cost=final_cost,
        grid_cost=grid_cost,
        component_changes=changes,
        infeasible_reason=None,
        seconds=time.perf_counter() - t0,
        max_residual=float(errors.max()),
        midpoint_error=mid["error"],
        midpoint_correction=mid["correction"],
        optimality=optimality,
        info=info,
        **meta,
    )
