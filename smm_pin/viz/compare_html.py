"""The side-by-side page: two self-motion paths of one task played together.

``smm animate BOTH.npz --html`` on a file written by ``smm path A --compare B
--out BOTH.npz`` (:meth:`smm_pin.motion.path_compare.PathComparison.to_manifold_set`)
draws path A's arm in its own colours and path B's arm as a translucent green
ghost on the same base, so where the two motions differ the ghost separates
from the arm. Both paths are resampled to one frame count (frame k of the page
is frame round(k (F_a − 1)/(F − 1)) of A, likewise for B: each path plays over
the same duration, no frame is interpolated, so every pose shown satisfies the
task). The page shows a frame counter (updated from the animation clock) and
both paths' lengths; ``#frame=K`` freezes page frame K as for one path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ..exceptions import InvalidParameter
from ..files import atomic_write_text
from ..kinematics.robot import Robot
from ..manifold import ManifoldSet
from .commands import f32, pose_clip, set_object, set_transform, target_position
from .html import ROOT, animation_commands, standalone_html
from .scene import RobotScene, overlay

__all__ = ["COMPARE_RGBA", "comparison_html", "resample_indices", "write_comparison_html"]

#: Colour of path B's arm (a translucent green ghost).
COMPARE_RGBA = (0.1, 0.8, 0.2, 0.5)

_COUNTER = """<div id="smm-counter" style="position:absolute;left:8px;top:8px;padding:4px 8px;
font:14px monospace;color:#fff;background:rgba(0,0,0,0.55);border-radius:4px">frame 1 / {frames}
</div>
<script>
(function () {{
  var el = document.getElementById("smm-counter");
  function tick() {{
    var acts = viewer.animator && viewer.animator.actions;
    var t = acts && acts.length ? acts[0].time : 0;
    var f = Math.min(smm.frames - 1, Math.max(0, Math.round(t * smm.fps)));
    el.textContent = "frame " + (f + 1) + " / " + smm.frames + "  " + smm.legend;
    requestAnimationFrame(tick);
  }}
  tick();
}})();
</script>
</body>"""


def resample_indices(count: int, frames: int) -> NDArray[np.intp]:
    """Indices into a path of ``count`` frames for ``frames`` evenly spaced page frames."""
    if frames <= 1 or count <= 1:
        return np.zeros(max(frames, 1), dtype=np.intp)
    return np.round(np.linspace(0, count - 1, frames)).astype(np.intp)


def _ghost_geometry(robot: Robot) -> tuple[pin.GeometryModel, list[tuple[int, dict]]]:
    """Recolourable geometry for the ghost: the visuals, else the collision shapes.

    Collada meshes keep their own materials in the viewer, so a robot whose
    visuals are Collada files (the Panda) gets its collision meshes (STL) as
    the ghost; shapes that cannot be recoloured are left out.
    """
    best: tuple[pin.GeometryModel, list[tuple[int, dict]]] | None = None
    for kind in (pin.VISUAL, pin.COLLISION):
        try:
            gm = pin.buildGeomFromUrdfString(
                robot.model, robot.urdf, kind, package_dirs=list(robot.package_dirs)
            )
        except (RuntimeError, ValueError):
            continue
        objs = []
        for i, g in enumerate(gm.geometryObjects):
            if str(g.meshPath).lower().endswith(".dae"):
                continue
            obj = RobotScene._object(g, COMPARE_RGBA)
            if obj is not None:
                objs.append((i, overlay(obj)))  # no z-fighting where the two paths coincide
        if best is None or len(objs) > len(best[1]):
            best = (gm, objs)
        if objs and len(objs) == len(gm.geometryObjects):
            break
    if best is None:  # pragma: no cover - RobotScene already parsed the visuals
        raise InvalidParameter("robot geometry", robot.source, "a URDF with visual geometry")
    return best


def _ghost_arm(robot: Robot, frames: NDArray[np.float64], fps: float) -> tuple[list, list]:
    """Commands drawing a translucent copy of the arm at frame 0, and its animation tracks."""
    gm, objs = _ghost_geometry(robot)
    gd = pin.GeometryData(gm)
    placements = np.empty((len(frames), len(objs), 4, 4))
    for f, q in enumerate(frames):
        pin.forwardKinematics(robot.model, robot.data, q)
        pin.updateGeometryPlacements(robot.model, robot.data, gm, gd)
        for k, (i, _) in enumerate(objs):
            placements[f, k] = gd.oMg[i].homogeneous
    times = f32(np.arange(len(frames), dtype=float))
    cmds, anims = [], []
    for k, (i, obj) in enumerate(objs):
        node = f"{ROOT}/compare/{k}_{gm.geometryObjects[i].name}"
        cmds.append(set_object(node, obj))
        cmds.append(set_transform(node, placements[0, k]))
        anims.append(pose_clip(node, placements[:, k], times, fps))
    return cmds, anims


def comparison_html(
    both: ManifoldSet, *, robot: Robot | None = None, fps: float = 30.0, title: str | None = None
) -> str:
    """The standalone page playing the two paths of a ``path-compare`` file together.

    Args:
        both: a result with method ``path-compare`` (``arrays["frames_a"]``, ``["frames_b"]``).
        robot: the robot (loaded from ``both`` when None).
        fps: page frames per second.
        title: page title.

    Returns:
        The HTML document.
    """
    if "frames_a" not in both.arrays or "frames_b" not in both.arrays:
        raise InvalidParameter(
            "result", both.method, "a path comparison file (smm path A --compare B --out F.npz)"
        )
    robot = robot if robot is not None else both.load_robot()
    qa, qb = both.arrays["frames_a"], both.arrays["frames_b"]
    n = max(len(qa), len(qb))
    qa, qb = qa[resample_indices(len(qa), n)], qb[resample_indices(len(qb), n)]
    closed = bool(both.info.get("closed", False))
    scene = RobotScene(robot)
    cmds = animation_commands(
        robot, qa, target=target_position(both.task), fps=fps, closed=closed, scene=scene
    )
    if n > 1:
        extra, anims = _ghost_arm(robot, qb, fps)
        at = next(i for i, c in enumerate(cmds) if c.get("type") == "set_animation")
        cmds[at]["animations"].extend(anims)
        cmds[at:at] = extra
    names = list(both.params.get("names") or ["A", "B"])
    paths = both.info.get("paths") or [{}, {}]
    lengths = [float(p.get("length_rad", float("nan"))) for p in paths]
    legend = (
        f"{names[0]} (solid) {lengths[0]:.3f} rad | {names[1]} (green ghost) {lengths[1]:.3f} rad"
    )
    caption = (
        f"{robot.name}: {names[0]} path {lengths[0]:.3f} rad ({len(both.arrays['frames_a'])} "
        f"frames) vs {names[1]} path {lengths[1]:.3f} rad ({len(both.arrays['frames_b'])} frames);"
        f" Fréchet {both.info.get('frechet_rad', float('nan')):.3f} rad, Hausdorff "
        f"{both.info.get('hausdorff_rad', float('nan')):.3f} rad; red sphere: target"
    )
    meta = {
        "fps": float(fps),
        "frames": int(n),
        "duration_s": float(max(n - 1, 0) / fps),
        "robot": robot.name,
        "names": names,
        "lengths_rad": lengths,
        "legend": legend,
        "closed": closed,
    }
    page = standalone_html(
        cmds,
        title=title or f"smm_pin: {robot.name}, two self-motion paths",
        caption=caption,
        meta=meta,
    )
    head, _, tail = page.rpartition("</body>")  # the last one: the page's own
    return head + _COUNTER.format(frames=n) + tail


def write_comparison_html(both: ManifoldSet, out: str | Path, **options) -> Path:
    """Write :func:`comparison_html` of ``both`` to ``out`` atomically; returns the path."""
    text = comparison_html(both, **options)

    return atomic_write_text(out, text)
