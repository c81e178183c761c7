"""The plan file: a :class:`~smm_pin.motion.plan.PlanResult` as a result file (``PLAN.npz``).

A plan is saved as a :class:`~smm_pin.manifold.ManifoldSet` with ``method="plan"``, so it
shares the result files' conventions (written atomically, loads with
``numpy.load(allow_pickle=False)``, ``smm animate`` and ``smm plot`` read it):

- ``q``: (K, nq) float64, one configuration per waypoint in path order [rad / m]
  ((0, nq) for an infeasible plan);
- ``component``: (K,) int64, the plan's *segment* at each waypoint: 0 from the start,
  increased by one at each waypoint where the plan changes component
  (``component_changes``);
- ``meta``: a JSON string with ``method: "plan"``, the robot and task (its ``target``
  is the first waypoint, so the task can be rebuilt), ``params`` (the inputs) and
  ``info``: ``kind: "plan"``, :meth:`PlanResult.meta` (every JSON field of the plan, the
  baseline, and ``waypoint_targets``), ``tool_path`` (K × 3 tool positions [m]),
  ``times`` (K, [s], or null), ``closed`` (the path is cyclic);
- arrays ``waypoints`` (K, m), ``tool_path`` (K, 3) [m], ``times`` (K,) [s] when the
  path has times, and ``baseline_q`` (F, nq): the local tracker's configurations up to
  where it stopped.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import ResultFileError
from ..manifold import ManifoldSet
from .plan import PlanResult
from .toolpath import ToolPath

__all__ = ["PLAN_METHOD", "is_plan", "load_plan", "plan_segments", "plan_to_manifold_set"]

#: ``method`` of a plan file.
PLAN_METHOD = "plan"


def plan_segments(n_waypoints: int, component_changes: list[int]) -> NDArray[np.int64]:
    """Segment index per waypoint: 0, then +1 at each waypoint in ``component_changes``."""
    seg = np.zeros(n_waypoints, dtype=np.int64)
    for k in component_changes:
        if 0 <= int(k) < n_waypoints:
            seg[int(k) :] += 1
    return seg


def plan_to_manifold_set(
    result: PlanResult,
    *,
    tool_path: ToolPath | None = None,
    baseline_q: ArrayLike | None = None,
    params: dict | None = None,
) -> ManifoldSet:
    """The plan as a result set, ready for :meth:`ManifoldSet.save`.

    Args:
        result: the plan.
        tool_path: the tool path it followed (its times and source are recorded);
            None takes the waypoints from ``result``.
        baseline_q: the local tracker's configurations (F, nq), or None.
        params: more inputs to record (``path`` file, step bounds, …).

    Returns:
        A :class:`ManifoldSet` with ``method="plan"`` (see the module docstring).
    """
    wp = np.asarray(result.waypoints, dtype=float)
    nq = len(result.joint_names)
    q = np.asarray(result.q, dtype=float).reshape(-1, nq)
    times = None if tool_path is None or tool_path.times is None else tool_path.times
    arrays: dict[str, NDArray] = {"waypoints": wp, "tool_path": wp[:, :3].copy()}
    if times is not None:
        arrays["times"] = np.asarray(times, dtype=float)
    if baseline_q is not None:
        arrays["baseline_q"] = np.asarray(baseline_q, dtype=float).reshape(-1, nq)
    info = {
        **result.meta(),
        "kind": PLAN_METHOD,
        "closed": bool(result.cyclic),
        "frames": int(q.shape[0]),
        "tool_path": wp[:, :3].tolist(),
        "times": None if times is None else np.asarray(times, dtype=float).tolist(),
    }
    task = {**dict(result.task), "target": wp[0].tolist()}
    return ManifoldSet(
        q=q,
        component=plan_segments(q.shape[0], list(result.component_changes)),
        method=PLAN_METHOD,
        robot=result.robot,
        task=task,
        joint_names=list(result.joint_names),
        params={
            "max_step": float(result.max_step),
            "cyclic": bool(result.cyclic),
            "cost": result.cost_name,
            "weights": result.weights,
            "resolution": float(result.resolution),
            "start": result.start,
            "path": None if tool_path is None else tool_path.source,
            **(params or {}),
        },
        seconds=float(result.seconds),
        max_residual=float(result.max_residual),
        locked_joints=list(result.locked_joints),
        info=info,
        arrays=arrays,
    )


def is_plan(result: ManifoldSet) -> bool:
    """True for a plan file's result (``method == "plan"``)."""
    return result.method == PLAN_METHOD


def load_plan(path: str | Path) -> ManifoldSet:
    """Load a plan file (no pickle), checking it is one.

    Raises:
        ResultFileError: not a readable result file, not a plan, or a plan without its
            ``waypoints`` / ``tool_path`` arrays.
    """
    result = ManifoldSet.load(path)
    if not is_plan(result):
        raise ResultFileError(str(path), f"method {result.method!r}: not a plan (smm plan --out)")
    for key in ("waypoints", "tool_path"):
        if key not in result.arrays:
            raise ResultFileError(str(path), f"a plan file without its {key!r} array")
    tp = result.arrays["tool_path"]
    if tp.ndim != 2 or tp.shape[1] != 3 or not np.all(np.isfinite(tp)):
        raise ResultFileError(str(path), f"tool_path has shape {tp.shape}; expected (K, 3) finite")
    if result.points and result.points != tp.shape[0]:
        raise ResultFileError(
            str(path), f"{result.points} configurations for {tp.shape[0]} waypoints"
        )
    return result
