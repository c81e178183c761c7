"""The plan page: the arm playing a plan along its tool path (``smm animate PLAN.npz --html``).

The arm moves through the plan's configurations, one waypoint a frame
(:func:`smm_pin.viz.html.animation_commands`: the same scene, camera and controls
as a self-motion page; a cyclic plan repeats, an open one plays back and forth).
The tool path is drawn as a red polyline through the waypoint positions (closed on
a cyclic plan) with a sphere at the first waypoint; the camera frames arm and path.
The caption gives the plan's cost and the local baseline's outcome; ``window.smm``
carries them (``kind: "plan"``, ``cost``, ``baseline_finished``, ``tool_path_points``)
for scripts and tests. ``#frame=K`` freezes waypoint K as on every page.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import umsgpack
from numpy.typing import NDArray

from ..exceptions import InvalidParameter
from ..files import atomic_write_text
from ..kinematics.robot import Robot
from ..manifold import ManifoldSet
from .collision import clearance_of, collision_model_of
from .html import ROOT, animation_commands, standalone_html
from .scene import line_segments, sphere

__all__ = ["PATH_RGBA", "plan_html", "tool_path_commands", "write_plan_html"]

#: Colour of the tool path (opaque red).
PATH_RGBA = (0.95, 0.1, 0.1, 1.0)
#: msgpack extension type of a Float32Array (as meshcat packs typed arrays).
EXT_FLOAT32 = 0x17


def _translation(p: NDArray[np.float64]) -> umsgpack.Ext:
    """A translation as a Meshcat ``set_transform`` matrix (column-major float32)."""
    m = np.eye(4)
    m[:3, 3] = p
    return umsgpack.Ext(EXT_FLOAT32, np.ascontiguousarray(m.T.reshape(-1), np.float32).tobytes())


def tool_path_commands(points: NDArray[np.float64], closed: bool, radius: float) -> list[dict]:
    """Meshcat commands drawing the tool path (K, 3) [m] and a sphere at its start."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    ends = np.vstack([pts, pts[:1]]) if closed else pts
    seg = np.repeat(ends, 2, axis=0)[1:-1]
    start = {
        "type": "set_transform",
        "path": f"{ROOT}/toolpath/start",
        "matrix": _translation(pts[0]),
    }
    return [
        {
            "type": "set_object",
            "path": f"{ROOT}/toolpath/line",
            "object": line_segments(seg, PATH_RGBA),
        },
        {
            "type": "set_object",
            "path": f"{ROOT}/toolpath/start",
            "object": sphere(radius, PATH_RGBA),
        },
        start,
    ]


def plan_html(
    plan: ManifoldSet,
    *,
    robot: Robot | None = None,
    fps: float = 30.0,
    ghosts: int = 0,
    title: str | None = None,
) -> str:
    """The standalone page playing a plan along its tool path.

    Args:
        plan: a plan file's result (``method == "plan"``).
        robot: the robot (loaded from ``plan`` when None); with a collision model its
            obstacles are drawn and the arm coloured by clearance.
        fps: waypoints per second.
        ghosts: translucent poses drawn along the plan.
        title: page title.

    Returns:
        The HTML document.

    Raises:
        InvalidParameter: not a plan, or an infeasible one (nothing to play).
    """
    if plan.method != "plan" or "tool_path" not in plan.arrays:
        raise InvalidParameter("result", plan.method, "a plan file (smm plan --out PLAN.npz)")
    if plan.points == 0:
        reason = plan.info.get("infeasible_reason") or "no configurations"
        raise InvalidParameter("plan", "infeasible", f"a feasible plan to play ({reason})")
    explicit = robot is not None and robot.collisions is not None
    robot = robot if robot is not None else plan.load_robot()
    closed = bool(plan.info.get("closed", False))
    path = np.asarray(plan.arrays["tool_path"], dtype=float)
    model = collision_model_of(plan, robot)
    clearance = model.distance(plan.q)[0] if explicit else clearance_of(plan, model)
    cmds = animation_commands(
        robot,
        plan.q,
        target=None,
        fps=fps,
        ghosts=ghosts,
        closed=closed,
        frame_points=path,
        obstacles=None if model is None else model.scene,
        clearance=clearance,
    )
    extent = float(max(np.linalg.norm(path.max(axis=0) - path.min(axis=0)), 0.1))
    at = next((i for i, c in enumerate(cmds) if c.get("type") == "set_animation"), len(cmds))
    cmds[at:at] = tool_path_commands(path, closed, 0.02 * extent)
    k = plan.points
    cost = plan.info.get("cost")
    base = plan.info.get("baseline") or {}
    if base:
        outcome = (
            f"finished, {base.get('length', float('nan')):.3f} rad"
            if base.get("finished")
            else f"failed at waypoint {base.get('failed_at')}"
        )
        if closed and base.get("drift_1") is not None:
            outcome += f", drift {base['drift_1']:.3g} rad per loop"
    caption = (
        f"{robot.name}: plan along {k} waypoints{' (cyclic)' if closed else ''}, cost "
        + (f"{cost:.3f} rad" if isinstance(cost, int | float) else "—")
        + (f"; local baseline: {outcome}" if base else "")
        + "; red: tool path"
    )
    meta = {
        "kind": "plan",
        "fps": float(fps),
        "frames": int(k),
        "duration_s": float(max(k - 1, 0) / fps),
        "robot": robot.name,
        "closed": closed,
        "cost": cost if isinstance(cost, int | float) else None,
        "baseline_finished": base.get("finished") if base else None,
        "tool_path_points": len(path),
    }
    return standalone_html(
        cmds, title=title or f"smm_pin: {robot.name} plan", caption=caption, meta=meta
    )


def write_plan_html(plan: ManifoldSet, out: str | Path, **options) -> Path:
    """Write :func:`plan_html` of ``plan`` to ``out`` atomically; returns the path."""
    text = plan_html(plan, **options)

    return atomic_write_text(out, text)
