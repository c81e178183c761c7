"""The local baseline beside a plan: a minimal-norm tracker, as a user would write it.

What a user does today without self-motion manifolds: start somewhere on the first
waypoint and, at each next waypoint, run pseudo-inverse Newton steps
``q ← q − J(q)⁺ f(q)`` (the project's :func:`smm_pin.kinematics.newton.project`, undamped, the
least-norm correction) from the previous configuration until the task holds. The
tracker never looks ahead and knows nothing of joint limits or other components, so
it may

- run into a joint limit (the converged configuration is outside the limits),
- need a jump (a step larger than the step bound),
- lose the path (Newton does not converge: a singularity or an unreachable target),
- hit an obstacle (with a collision model on the robot),

and on a closed path it need not come back to where it started: after each loop it
is at a configuration of the first waypoint, possibly a different one, so a robot
that repeats the loop drifts. :func:`track` records all of that — whether it
finished within the bounds, the first waypoint where it failed and why, its
joint-path length (the plan's cost, ``Σ ‖diag(w) · wrap(Δq)‖₂``) and, on cyclic
paths, its drift ``‖wrap(q_after_loops − q_start)‖₂`` after 1 and 10 loops.

The tracker runs to the first failure and stops there: a failed step is not taken,
so the figures (length, reached waypoints) describe what it did before failing.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter
from ..kinematics.newton import project
from ..kinematics.robot import Robot
from ..kinematics.tasks import make_task

__all__ = ["DRIFT_LOOPS", "TRACK_TOL", "TrackerResult", "track"]

#: Loops run on a cyclic path; the drift is reported after the first and the last.
DRIFT_LOOPS = 10
#: Newton tolerance of each waypoint ‖f‖ [m / rad].
TRACK_TOL = 1e-11
#: Newton steps per waypoint at most.
TRACK_ITER = 50


@dataclass
class TrackerResult:
    """What the local tracker did along a tool path.

    Attributes:
        finished: True when it reached every waypoint (and, on a cyclic path, came
            back to the first) within the step bound, the joint limits and without
            collision.
        q: configurations reached, one per waypoint in path order, up to the failure
            (first loop only), shape (F, nq) [rad / m].
        start: the start configuration (n,), or None when none was found.
        start_source: ``fixed`` (given), ``plan`` (the plan's first configuration) or
            ``reference`` (the robot's reference configuration projected onto the
            first waypoint).
        length: joint-path length of the steps taken in the first loop (with the
            closing step when it was taken) [rad], the plan's cost.
        failed_at: index of the first waypoint it could not reach within the bounds
            (0 when there was no start; on a cyclic path, 0 also for the closing step),
            None when it finished.
        failure: why, in words; None when it finished.
        max_step_taken: the largest change of any joint in one step taken [rad / m].
        max_residual: the largest task error over the configurations reached [m / rad].
        cyclic: the path was closed.
        drift: wrap-aware distance from the start after each completed loop (cyclic
            paths), ``drift[L − 1]`` after L loops [rad].
        loops_completed: full loops completed within the bounds (cyclic paths).
        later_failure: on a cyclic path, why a loop after the first failed (None when
            every loop completed).
        seconds: wall time [s].
        method: a one-line description of the tracker.
    """

    finished: bool
    q: NDArray[np.float64]
    start: list[float] | None
    start_source: str
    length: float
    failed_at: int | None
    failure: str | None
    max_step_taken: float
    max_residual: float
    cyclic: bool
    drift: list[float] = field(default_factory=list)
    loops_completed: int = 0
    later_failure: str | None = None
    seconds: float = 0.0
    method: str = "pseudo-inverse Newton (J⁺), previous configuration to next waypoint"

    def drift_after(self, loops: int) -> float | None:
        """Drift after ``loops`` loops [rad], None when not that many were completed."""
        return self.drift[loops - 1] if 1 <= loops <= len(self.drift) else None

    def to_dict(self) -> dict:
        """JSON-ready summary (everything but ``q``): goes into ``PlanResult.baseline``."""
        return {
            "method": self.method,
            "finished": bool(self.finished),
            "length": float(self.length),
            "waypoints_reached": len(self.q),
            "failed_at": self.failed_at,
            "failure": self.failure,
            "max_step_taken": float(self.max_step_taken),
            "max_residual": float(self.max_residual),
            "start": self.start,
            "start_source": self.start_source,
            "cyclic": bool(self.cyclic),
            "drift_1": self.drift_after(1),
            "drift_10": self.drift_after(DRIFT_LOOPS),
            "loops_completed": int(self.loops_completed),
            "later_failure": self.later_failure,
            "seconds": float(self.seconds),
        }


def _bounds(max_step: float | ArrayLike, steps: int, nq: int) -> NDArray[np.float64]:
    b = np.asarray(max_step, dtype=float)
    if b.ndim == 0:
        if not (math.isfinite(float(b)) and b > 0):
            raise InvalidParameter("max_step", float(b), "a finite number > 0 [rad]")
        return np.full((steps, nq), float(b))
    if b.shape != (steps, nq) or not np.all(np.isfinite(b) & (b > 0)):
        raise InvalidParameter("max_step", b.shape, f"a number or ({steps}, {nq}) bounds > 0")
    return b


class _Tracker:
    """One Newton solve per waypoint, checked against the bounds."""

    def __init__(self, robot: Robot, tasks: list, bounds: NDArray, weights: NDArray) -> None:
        self.robot, self.tasks, self.bounds, self.weights = robot, tasks, bounds, weights

    def step(self, q: NDArray, k: int, s: int) -> tuple[NDArray | None, str | None, float]:
        """From ``q`` to waypoint ``k`` (step ``s``): the new configuration or why not."""
        robot = self.robot
        p = project(self.tasks[k], q, tol=TRACK_TOL, max_iter=TRACK_ITER)
        if not p.converged:
            why = "a singular Jacobian" if p.singular else f"{TRACK_ITER} Newton steps"
            return None, f"Newton did not converge (task error {p.error:.3g} after {why})", 0.0
        d = np.abs(robot.delta(p.q, q))
        j = int(np.argmax(d / self.bounds[s]))
        if d[j] > self.bounds[s, j] * (1 + 1e-9):
            return (
                None,
                f"needs a jump: joint {robot.joint_names[j]} moves {d[j]:.4g} > "
                f"step bound {self.bounds[s, j]:.4g}",
                float(d.max()),
            )
        if not bool(robot.within_limits(p.q)):
            lo = p.q < robot.lower - 1e-9
            hi = p.q > robot.upper + 1e-9
            j = int(np.argmax((lo | hi) & ~robot.periodic))
            side, lim = ("lower", robot.lower[j]) if lo[j] else ("upper", robot.upper[j])
            return (
                None,
                f"joint limit: {robot.joint_names[j]} = {p.q[j]:.4g} beyond its {side} "
                f"limit {lim:.4g}",
                float(d.max()),
            )
        if robot.collisions is not None and not bool(robot.feasible(p.q)):
            return None, "collision", float(d.max())
        return p.q, None, float(d.max())

    def cost(self, a: NDArray, b: NDArray) -> float:
        return float(np.linalg.norm(self.robot.delta(b, a) * self.weights))


def track(
    robot: Robot,
    task_kind: str,
    waypoints: ArrayLike,
    *,
    start: ArrayLike | None = None,
    start_source: str | None = None,
    frame: str | None = None,
    tool_axis: str = "z",
    max_step: float | ArrayLike = 0.1,
    cyclic: bool = False,
    weights: ArrayLike | None = None,
    loops: int = DRIFT_LOOPS,
) -> TrackerResult:
    """Follow the waypoints with the local minimal-norm tracker (see the module docstring).

    Args:
        robot: the robot (with its collision model, if any).
        task_kind: ``position``, ``pose`` or ``axis``.
        waypoints: targets (K, m) as in a tool-path file [m, rad].
        start: the first configuration (n,); projected onto the first waypoint (a
            configuration already on it stays put). None: the robot's reference
            configuration, projected.
        start_source: how ``start`` was chosen (``fixed``, ``plan``), for the record.
        frame: task frame (the robot's default when None).
        tool_axis: tool axis of an axis task.
        max_step: the step bound [rad / m]: a number, or per-step per-joint bounds
            (S, n) with S = K − 1 (K on a cyclic path) as
            :func:`smm_pin.motion.steps.step_bounds` gives.
        cyclic: the path is closed (the last waypoint connects to the first).
        weights: per-joint cost weights (n,), ones when None.
        loops: loops run on a cyclic path (drift after each).

    Returns:
        The :class:`TrackerResult`.
    """
    t0 = time.perf_counter()
    wp = np.asarray(waypoints, dtype=float)
    if wp.ndim != 2 or wp.shape[0] < 2:
        raise InvalidParameter("waypoints", wp.shape, "(K, m) targets with K ≥ 2")
    if isinstance(loops, bool) or not isinstance(loops, int) or loops < 1:
        raise InvalidParameter("loops", loops, "an integer ≥ 1")
    k_total, nq = wp.shape[0], robot.nq
    bounds = _bounds(max_step, k_total if cyclic else k_total - 1, nq)
    w = np.ones(nq) if weights is None else np.asarray(weights, dtype=float).reshape(nq)
    options = {"tool_axis": tool_axis} if task_kind == "axis" else {}
    tasks = [make_task(robot, task_kind, target, frame, **options) for target in wp]
    tr = _Tracker(robot, tasks, bounds, w)

    def result(**kw) -> TrackerResult:
        kw.setdefault("seconds", time.perf_counter() - t0)
        return TrackerResult(cyclic=bool(cyclic), **kw)

    source = start_source or ("fixed" if start is not None else "reference")
    q0 = robot.reference_configuration() if start is None else np.asarray(start, float)
    p = project(tasks[0], q0, tol=TRACK_TOL, max_iter=100, max_step=0.25)
    ok = p.converged and bool(robot.within_limits(p.q))
    if ok and robot.collisions is not None:
        ok = bool(robot.feasible(p.q))
    if not ok:
        return result(
            finished=False,
            q=np.zeros((0, nq)),
            start=None,
            start_source=source,
            length=0.0,
            failed_at=0,
            failure=f"no start: the {source} configuration does not project onto waypoint 0 "
            f"within the limits (task error {p.error:.3g})",
            max_step_taken=0.0,
            max_residual=float(p.error),
        )
    q_start = p.q
    reached = [q_start]
    length, biggest = 0.0, 0.0
    order = list(range(1, k_total)) + ([0] if cyclic else [])
    drift: list[float] = []
    later = None
    q = q_start
    for loop in range(loops if cyclic else 1):
        for s, k in enumerate(order):
            q_new, why, moved = tr.step(q, k, s)
            if loop == 0:
                biggest = max(biggest, moved)
            if why is not None:
                if loop == 0:
                    return result(
                        finished=False,
                        q=np.array(reached),
                        start=q_start.tolist(),
                        start_source=source,
                        length=length,
                        failed_at=k,
                        failure=f"waypoint {k}: {why}",
                        max_step_taken=biggest,
                        max_residual=_residual(tasks, reached),
                    )
                later = f"loop {loop + 1}, waypoint {k}: {why}"
                break
            if loop == 0:
                length += tr.cost(q, q_new)
                if k != 0:
                    reached.append(q_new)
            q = q_new
        if later is not None:
            break
        if cyclic:
            drift.append(float(np.linalg.norm(robot.delta(q, q_start))))
    return result(
        finished=True,
        q=np.array(reached),
        start=q_start.tolist(),
        start_source=source,
        length=length,
        failed_at=None,
        failure=None,
        max_step_taken=biggest,
        max_residual=_residual(tasks, reached),
        drift=drift,
        loops_completed=len(drift),
        later_failure=later,
    )


def _residual(tasks: list, reached: list[NDArray]) -> float:
    return max((tasks[k].error(q) for k, q in enumerate(reached)), default=0.0)
