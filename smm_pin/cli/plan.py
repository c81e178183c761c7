"""``smm plan ROBOT --task KIND --path PATH.csv [--max-step RAD] [--cyclic] [--start Q…] …``.

A least-cost joint path along a tool path over every self-motion component
(:func:`smm_pin.plan`), with the local minimal-norm tracker beside it
(:func:`smm_pin.motion.baseline.track`, from the plan's start). Exit 0 with a plan or
with ``feasible: false`` and ``infeasible_reason``; exit 2 with one line on bad input
(a bad tool-path file, a start off the first waypoint, bad options).

Step bound: ``--max-step`` bounds every joint's change between consecutive waypoints.
When the CSV has a ``t`` column and the URDF gives velocity limits v_j, the bound of
step k and joint j is min(max_step, v_j Δt_k) (:func:`smm_pin.motion.steps.step_bounds`).
The planner takes one number, so the smallest of these bounds is what the plan (and the
baseline, for a like-for-like comparison) obeys; ``step_bounds`` in the JSON says so.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from .common import TASK_CHOICES, add_robot_args, emit, positive_float

if TYPE_CHECKING:
    from ..motion.baseline import TrackerResult
    from ..motion.plan import PlanResult

__all__ = ["COST_CHOICES", "DEFAULT_MAX_STEP", "register", "run", "summary_lines"]

#: ``--cost`` names (= :data:`smm_pin.motion.plan.COSTS`, kept here so that building the
#: parser does not import Pinocchio; a test checks both agree).
COST_CHOICES = ("length",)
#: Default ``--max-step`` [rad].
DEFAULT_MAX_STEP = 0.1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plan`` subcommand."""
    p = sub.add_parser(
        "plan",
        help="plan a least-cost motion along a tool path over every self-motion component",
    )
    add_robot_args(p)
    p.add_argument(
        "--task",
        choices=TASK_CHOICES,
        default=None,
        help="task kind; the CSV header must fit it (default: the kind the header names)",
    )
    p.add_argument(
        "--tool-axis", choices=("x", "y", "z"), default="z", help="tool axis of an axis task"
    )
    p.add_argument(
        "--path",
        required=True,
        metavar="PATH.csv",
        help="tool path: a header (x,y,z | x,y,z,roll,pitch,yaw | x,y,z,dx,dy,dz, optional t "
        "[s]) and one waypoint a row",
    )
    p.add_argument(
        "--max-step",
        type=positive_float,
        default=DEFAULT_MAX_STEP,
        metavar="RAD",
        help="largest change of any joint between consecutive waypoints [rad, m] "
        f"(default {DEFAULT_MAX_STEP}; with t and URDF velocity limits: min(RAD, v·Δt))",
    )
    p.add_argument(
        "--cyclic",
        action="store_true",
        help="closed path: the last waypoint connects to the first and the plan returns",
    )
    p.add_argument(
        "--start",
        nargs="+",
        type=float,
        default=None,
        metavar="Q",
        help="fixed first configuration, n joint values [rad / m] (default: free start)",
    )
    p.add_argument("--cost", choices=COST_CHOICES, default="length", help="cost (default length)")
    p.add_argument(
        "--weights",
        nargs="+",
        type=positive_float,
        default=None,
        metavar="W",
        help="per-joint weights of the length cost (default: all 1)",
    )
    p.add_argument(
        "--resolution",
        type=positive_float,
        default=None,
        metavar="RAD",
        help="joint-space resolution of the per-waypoint samples [rad] (default: the planner's)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="PLAN.npz",
        help="write the plan file (smm animate PLAN.npz --html, smm plot PLAN.npz)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="local|tcp://HOST:PORT",
        help="sample the waypoints on Dask (the map engine's cluster): 'local' for a local "
        "cluster, or a running scheduler (default: in this process)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def _check_out(out: str, inputs: list[str]) -> None:
    """Refuse an output that is one of the inputs, a symlink, or not a regular file."""
    from ..exceptions import OutputFileError
    from ..manifold import check_output_path

    path = Path(out)
    if path.is_symlink():
        raise OutputFileError(out, "it is a symbolic link; give a plain file name")
    if path.exists() and not path.is_file() and not path.is_dir():
        raise OutputFileError(out, "it is not a regular file (a device or FIFO)")
    check_output_path(path)
    for name in inputs:
        if path.exists() and Path(name).exists() and path.samefile(name):
            raise OutputFileError(out, f"it is the command's input {name!r}")


def _check_start(start: list[float] | None, nq: int, names: list[str]) -> None:
    import math

    from ..exceptions import InvalidParameter

    if start is None:
        return
    if len(start) != nq:
        raise InvalidParameter(
            "--start", start, f"{nq} joint values [rad / m], one per joint ({', '.join(names)})"
        )
    if not all(math.isfinite(v) for v in start):
        raise InvalidParameter("--start", start, "finite joint values [rad / m]")


def run(args: argparse.Namespace) -> int:
    """Read the tool path, plan, run the baseline, print (and save) the result."""
    from ..motion.baseline import track
    from ..motion.plan import plan
    from ..motion.plan_file import plan_to_manifold_set
    from ..motion.steps import step_bounds
    from ..motion.toolpath import read_tool_path
    from .common import load_robot_from_args

    tool_path = read_tool_path(args.path, task=args.task)  # bad files: before any work
    if args.out:
        _check_out(args.out, [args.path] + ([args.scene] if args.scene else []))
    robot = load_robot_from_args(args)
    _check_start(args.start, robot.nq, robot.joint_names)
    bounds = step_bounds(
        robot,
        tool_path.n_waypoints,
        max_step=args.max_step,
        times=tool_path.times,
        cyclic=args.cyclic,
    )
    result = plan(
        robot,
        tool_path.kind,
        tool_path.waypoints,
        frame=args.frame,
        max_step=bounds.uniform,
        cyclic=args.cyclic,
        start=args.start,
        cost=args.cost,
        weights=args.weights,
        resolution=args.resolution,
        tool_axis=args.tool_axis,
        scheduler=args.scheduler,
    )
    if args.start is not None:
        start, source = args.start, "fixed"
    elif result.feasible and len(result.q):
        start, source = result.q[0], "plan"
    else:
        start, source = None, "reference"
    tracker = track(
        robot,
        tool_path.kind,
        tool_path.waypoints,
        start=start,
        start_source=source,
        frame=args.frame,
        tool_axis=args.tool_axis,
        max_step=bounds.uniform,
        cyclic=args.cyclic,
        weights=args.weights,
    )
    result.baseline = tracker.to_dict()
    summary = result.to_dict()
    summary["path"] = str(args.path)
    summary["task_kind"] = tool_path.kind
    summary["step_bounds"] = bounds.to_dict()
    if args.out:
        plan_set = plan_to_manifold_set(
            result,
            tool_path=tool_path,
            baseline_q=tracker.q,
            params={"step_bounds": bounds.to_dict()},
        )
        if robot.collisions is not None:  # the scene travels with the file (the page draws it)
            from ..collision.record import record_collisions

            record_collisions(plan_set, robot)
        plan_set.save(args.out)
        summary["out"] = str(args.out)
    emit(summary, args.json, summary_lines(result, tracker, summary))
    return 0


def _fmt(v: float | None, unit: str = "") -> str:
    return "—" if v is None else f"{v:.4g}{unit}"


def summary_lines(result: PlanResult, tracker: TrackerResult, summary: dict) -> list[str]:
    """The text summary: the plan's figures, then plan and baseline side by side."""
    k = result.n_waypoints
    closed = ", cyclic" if result.cyclic else ""
    lines = [f"tool path: {summary['path']} ({k} {summary['task_kind']} waypoints{closed})"]
    sb = summary["step_bounds"]
    bound = f"step bound: {result.max_step:.4g} rad per joint per waypoint"
    if sb["velocity_limited"]:
        bound += f" (min of --max-step {sb['max_step']:g} and URDF velocity × Δt)"
    lines.append(bound)
    cpw = list(result.components_per_waypoint)
    if cpw:
        changes = list(result.component_changes)
        where = f"at waypoint(s) {changes}" if changes else "nowhere"
        line = f"components per waypoint: {min(cpw)}–{max(cpw)}"
        if result.feasible:
            line += f"; the plan changes component {where}"
        lines.append(line)
    if result.feasible:
        lines.append(
            f"plan: feasible, cost {_fmt(result.cost)} rad (grid {_fmt(result.grid_cost)} rad "
            f"at resolution {result.resolution:.3g} rad), max task error "
            f"{result.max_residual:.1e}, midpoint error {result.midpoint_error:.1e}"
        )
    else:
        lines.append(f"plan: infeasible: {result.infeasible_reason}")
    if tracker.finished:
        base = "finished"
    elif tracker.failed_at is not None:
        base = f"failed at waypoint {tracker.failed_at}"
    else:  # pragma: no cover - an unfinished run always names its waypoint
        base = "failed"
    rows = [
        ("", "plan", "baseline (local J⁺ tracker)"),
        ("result", "feasible" if result.feasible else "infeasible", base),
        ("length [rad]", _fmt(result.cost), _fmt(tracker.length)),
        ("start", "free" if result.start is None else "fixed", tracker.start_source),
    ]
    if result.cyclic:
        rows.append(
            ("drift, 1 loop [rad]", "0" if result.feasible else "—", _fmt(tracker.drift_after(1)))
        )
        rows.append(
            (
                "drift, 10 loops [rad]",
                "0" if result.feasible else "—",
                _fmt(tracker.drift_after(10)),
            )
        )
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    lines += [f"  {a:<{w0}}  {b:<{w1}}  {c}" for a, b, c in rows]
    if tracker.failure:
        lines.append(f"baseline: {tracker.failure}")
    elif tracker.later_failure:
        lines.append(f"baseline: {tracker.later_failure}")
    lines.append(f"seconds: {result.seconds:.3g} (baseline {tracker.seconds:.3g})")
    if "out" in summary:
        lines.append(f"out: {summary['out']}")
    return lines
