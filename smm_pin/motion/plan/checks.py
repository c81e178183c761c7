"""What a plan must satisfy, checked on what is returned; the start; why there is no plan.

- :func:`prepare_start`: a fixed start must satisfy waypoint 0 (:data:`START_TOL`).
- :func:`check_plan`: every configuration on its waypoint's task to :data:`PLAN_TOL`,
  inside the joint limits, every step (and a cyclic path's closing step) ≤ max_step
  + :data:`STEP_TOL`, the fixed start kept, collision-free configurations and steps.
- :func:`midpoints`: between waypoints. For each step, the joint midpoint
  m = q_k + wrap(q_{k+1} − q_k) / 2 is compared with the interpolated target
  (positions linearly, orientations by the SE(3)-geodesic midpoint, axis directions
  by the normalised mean): its task error is the tool's deviation from the path
  under joint-linear interpolation (``midpoint_error``); m is then projected by
  Newton onto the interpolated target, which must converge to :data:`PLAN_TOL`
  with the projection inside the limits and within max_step of both ends — so
  the path is also followed at twice the waypoint density within the same bounds
  (the correction, ``midpoint_correction``, is reported).
- :func:`diagnose`: the first waypoint no route reaches, and why.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ...exceptions import InvalidParameter
from ...kinematics.batch_task import batch_task, newton_project
from ...kinematics.newton import project
from ...kinematics.tasks import AxisTask, Task, make_task
from .dp import DPResult, relax
from .graph import Edges, nearest_step
from .samples import WaypointSamples

__all__ = [
    "PLAN_TOL",
    "START_TOL",
    "STEP_TOL",
    "check_plan",
    "diagnose",
    "midpoints",
    "polish",
    "prepare_start",
]

#: Task error every returned configuration keeps [m / rad].
PLAN_TOL = 1e-9
#: Slack on the step bound and the joint limits in the final check [rad / m].
STEP_TOL = 1e-9
#: Task error a fixed start may have at waypoint 0 before it is projected [m / rad].
START_TOL = 1e-6


def prepare_start(task: Task, start: ArrayLike | None) -> tuple[NDArray | None, float | None]:
    """Check a fixed start against waypoint 0 and put it on the task.

    Args:
        task: waypoint 0's task.
        start: the configuration (n,), or None.

    Returns:
        The start on the task (wrapped) and how far it moved [rad] (None, None without one).

    Raises:
        InvalidParameter: not n finite numbers, outside the joint limits, or a task
            error above :data:`START_TOL`.
    """
    if start is None:
        return None, None
    robot = task.robot
    try:
        q = np.asarray(start, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidParameter("start", start, f"{robot.nq} joint values [rad / m]") from err
    if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
        raise InvalidParameter("start", start, f"{robot.nq} finite joint values [rad / m]")
    q = robot.wrap(q)
    if not bool(robot.within_limits(q)):
        j = int(np.argmax(~((q >= robot.lower - 1e-9) & (q <= robot.upper + 1e-9))))
        raise InvalidParameter(
            "start",
            q.tolist(),
            f"inside the joint limits (joint {robot.joint_names[j]!r} is {q[j]:.6g}, "
            f"its range [{robot.lower[j]:.6g}, {robot.upper[j]:.6g}])",
        )
    if robot.collisions is not None and not bool(robot.feasible(q)):
        raise InvalidParameter("start", q.tolist(), "a collision-free configuration")
    err = task.error(q)
    if err <= PLAN_TOL:
        return q, 0.0
    if err > START_TOL:
        raise InvalidParameter(
            "start",
            q.tolist(),
            f"a configuration on waypoint 0 (task error ≤ {START_TOL:g}; "
            f"its task error is {err:.6g} m/rad)",
        )
    proj = project(task, q, tol=1e-13)
    if not proj.converged or proj.error > PLAN_TOL or not bool(robot.within_limits(proj.q)):
        raise InvalidParameter(
            "start", q.tolist(), f"a configuration on waypoint 0 (its task error is {err:.6g})"
        )
    return proj.q, proj.distance


def polish(tasks: list[Task], q: NDArray[np.float64], fixed_first: bool) -> NDArray[np.float64]:
    """Newton-project configurations whose task error exceeds PLAN_TOL / 10 (moves ~1e-10).

    A finder's points carry its own residual (the sweeps' closed forms ~1e-15, ssik's a
    little more near singularities); a projection that does not converge, or moves
    more than 1e-6, leaves the point as it was (the checks then decide).
    """
    out = q.copy()
    for k, task in enumerate(tasks):
        if (k == 0 and fixed_first) or task.error(out[k]) <= PLAN_TOL / 10:
            continue
        proj = project(task, out[k], tol=1e-13)
        if proj.converged and proj.distance <= 1e-6:
            out[k] = proj.q
    return out


def _steps(robot: object, q: NDArray, cyclic: bool) -> NDArray:
    nxt = np.roll(q, -1, axis=0) if cyclic else q[1:]
    return robot.delta(nxt, q if cyclic else q[:-1])  # type: ignore[attr-defined]


def check_plan(
    tasks: list[Task],
    q: NDArray[np.float64],
    *,
    max_step: float,
    cyclic: bool,
    start: NDArray | None,
    seg: Callable[[NDArray, NDArray], bool] | None,
) -> list[str]:
    """Every bound a returned plan must keep; the broken ones, in words (empty: valid)."""
    robot = tasks[0].robot
    problems = []
    errors = np.array([t.error(qk) for t, qk in zip(tasks, q, strict=True)])
    if errors.max() > PLAN_TOL:
        k = int(np.argmax(errors))
        problems.append(f"waypoint {k}: task error {errors[k]:.3g} > {PLAN_TOL:g}")
    inside = robot.within_limits(q, tol=STEP_TOL)
    if not np.all(inside):
        problems.append(f"waypoint {int(np.argmin(inside))}: outside the joint limits")
    step = np.abs(_steps(robot, q, cyclic)).max(axis=1)
    if step.max() > max_step + STEP_TOL:
        k = int(np.argmax(step))
        problems.append(f"step {k} → {(k + 1) % len(q)}: {step[k]:.6g} > max_step {max_step:g}")
    if start is not None and np.abs(robot.delta(q[0], start)).max() > 0.0:
        problems.append("the plan does not begin at the fixed start")
    if robot.collisions is not None:
        free = robot.feasible(q)
        if not np.all(free):
            problems.append(f"waypoint {int(np.argmin(free))}: in collision")
        if seg is not None:
            nxt = np.roll(q, -1, axis=0) if cyclic else q[1:]
            for k, (qa, qb) in enumerate(zip(q if cyclic else q[:-1], nxt, strict=True)):
                if not seg(qa, qb):
                    problems.append(f"step {k} → {(k + 1) % len(q)}: the segment collides")
                    break
    return problems


def _between(a: Task, b: Task) -> Task:
    """The task at the midpoint of two waypoints' targets (same kind and frame)."""
    robot, kind = a.robot, a.kind
    ta, tb = np.asarray(a.target_numbers()), np.asarray(b.target_numbers())
    if kind == "position":
        return make_task(robot, kind, (ta + tb) / 2, a.frame)
    if kind == "pose":
        ra, rb = a.placement.rotation, b.placement.rotation  # type: ignore[attr-defined]
        rot = ra @ pin.exp3(0.5 * pin.log3(ra.T @ rb))
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = rot, (ta[:3] + tb[:3]) / 2
        return make_task(robot, kind, m, a.frame)
    d = ta[3:] + tb[3:]
    d = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else ta[3:]
    axis = a.tool_axis if isinstance(a, AxisTask) else "z"
    return make_task(robot, kind, np.r_[(ta[:3] + tb[:3]) / 2, d], a.frame, tool_axis=axis)


def midpoints(tasks: list[Task], q: NDArray[np.float64], *, max_step: float, cyclic: bool) -> dict:
    """The between-waypoint check (module docstring): errors, corrections, first failure."""
    robot = tasks[0].robot
    k_all = len(tasks)
    count = k_all if cyclic else k_all - 1
    worst_err, worst_corr, failed = 0.0, 0.0, None
    for k in range(count):
        k1 = (k + 1) % k_all
        d = robot.delta(q[k1], q[k])
        mid = robot.wrap(q[k] + d / 2)
        task = _between(tasks[k], tasks[k1])
        worst_err = max(worst_err, task.error(mid))
        proj = project(task, mid, tol=1e-13)
        ok = proj.converged and proj.error <= PLAN_TOL and bool(robot.within_limits(proj.q))
        if ok:
            reach = max(
                np.abs(robot.delta(proj.q, q[k])).max(), np.abs(robot.delta(q[k1], proj.q)).max()
            )
            ok = reach <= max_step + STEP_TOL
        if not ok and failed is None:
            failed = (
                f"between waypoints {k} and {k1} the tool cannot stay on the path: the joint "
                "midpoint does not project onto the interpolated target within the bounds"
            )
        worst_corr = max(worst_corr, proj.distance)
    return {"error": float(worst_err), "correction": float(worst_corr), "failed": failed}


def _reached(layers: list[WaypointSamples], edges: list[Edges]) -> tuple[list, int | None]:
    """Open forward pass in path order: reached costs per layer and the first dead layer."""
    d = np.zeros(layers[0].size)
    costs = [d]
    if layers[0].size == 0:
        return costs, 0
    for k in range(len(layers) - 1):
        d = relax(d, edges[k])
        costs.append(d)
        if not np.isfinite(d).any():
            return costs, k + 1
    return costs, None


def _outside_limits(task: Task, seeds: int = 64) -> bool:
    """True when Newton from seeded random configurations reaches the task outside the limits."""
    rng = np.random.default_rng(0)
    robot = task.robot
    span = np.where(robot.periodic, math.pi, np.maximum(robot.upper - robot.lower, 1e-3))
    mid = np.where(robot.periodic, 0.0, (robot.upper + robot.lower) / 2)
    q0 = mid + rng.uniform(-1.5, 1.5, size=(seeds, robot.nq)) * span
    proj = newton_project(batch_task(task), q0, clip=False, max_step=0.5, max_iter=60)
    return bool(np.any(proj.converged))


def diagnose(
    tasks: list[Task],
    layers: list[WaypointSamples],
    edges: list[Edges],
    route: DPResult,
    *,
    cyclic: bool,
    max_step: float,
    collided: set[int],
) -> tuple[str, dict]:
    """The first waypoint no route reaches and why (unreachable, limit, collision, jump).

    Returns:
        The reason in words, and ``infeasible_waypoint`` / ``infeasible_kind`` for ``info``.
    """
    robot = tasks[0].robot
    costs, dead = _reached(layers, edges)
    if dead is None:  # every waypoint is reached: only a cyclic path's return fails
        return (
            "the path cannot close: no route returns to its own start at waypoint 0 "
            f"within max_step {max_step:g} (every route ends at waypoint {len(layers) - 1})",
            {"infeasible_waypoint": 0, "infeasible_kind": "jump"},
        )
    task = tasks[dead]
    where = f"waypoint {dead} ({', '.join(f'{v:.6g}' for v in task.target_numbers())})"
    if layers[dead].size == 0:
        if robot.collisions is not None:
            from ...finder import find_components

            bare = copy.copy(robot)
            bare.collisions = None
            opts = {"tool_axis": task.tool_axis} if isinstance(task, AxisTask) else {}
            twin = make_task(bare, task.kind, task.target_numbers(), task.frame, **opts)
            if find_components(twin).points:
                return (
                    f"{where}: collision (every configuration on its self-motion set collides)",
                    {"infeasible_waypoint": dead, "infeasible_kind": "collision"},
                )
        if _outside_limits(task):
            return (
                f"{where}: limit (reachable only outside the joint limits)",
                {"infeasible_waypoint": dead, "infeasible_kind": "limit"},
            )
        return (
            f"{where}: unreachable (the complete finder found no configuration, and Newton "
            "from 64 random configurations did not converge)",
            {"infeasible_waypoint": dead, "infeasible_kind": "unreachable"},
        )
    prev = dead - 1
    ends = layers[prev].q[np.isfinite(costs[prev])]
    tail = f"every route ends at waypoint {prev}"
    if prev in collided:
        return (
            f"{where}: collision (every step to it from the routes' ends collides; {tail})",
            {"infeasible_waypoint": dead, "infeasible_kind": "collision"},
        )
    jump = nearest_step(ends, layers[dead].q, robot.periodic, robot.lower, robot.upper)
    proj = newton_project(
        batch_task(task), ends[:4096], clip=False, max_distance=4 * max_step, max_iter=30
    )
    if proj.converged.any():
        steps = np.abs(robot.delta(proj.q, ends[:4096])).max(axis=1)
        near = proj.converged & (steps <= max_step) & ~robot.within_limits(proj.q)
        if near.any():
            q = proj.q[int(np.flatnonzero(near)[0])]
            out = ~((q >= robot.lower) & (q <= robot.upper)) & ~robot.periodic
            j = int(np.flatnonzero(out)[0])
            return (
                f"{where}: limit (the routes continue only past joint "
                f"{robot.joint_names[j]!r}'s range [{robot.lower[j]:.6g}, {robot.upper[j]:.6g}]; "
                f"within the limits the smallest step is {jump:.6g} > max_step {max_step:g}; "
                f"{tail})",
                {"infeasible_waypoint": dead, "infeasible_kind": "limit", "needed_step": jump},
            )
    return (
        f"{where}: needed jump (the smallest step from a route's end is {jump:.6g} > "
        f"max_step {max_step:g}; {tail})",
        {"infeasible_waypoint": dead, "infeasible_kind": "jump", "needed_step": jump},
    )
