"""Standalone HTML animations of self-motions, playable with no server.

Meshcat's own ``static_html`` asks a running Meshcat server for its scene. This
module builds the page itself instead:

1. The scene is a list of Meshcat commands (``set_object``, ``set_transform``,
   ``set_property``, ``set_animation``) as plain dicts — the same messages the
   Python ``meshcat`` package sends over ZeroMQ and its server forwards to the
   browser over a websocket. Robot visuals come from :class:`~smm_pin.viz.scene.RobotScene`;
   the motion is one Meshcat animation with a position and a quaternion track
   per visual (one keyframe per path frame), binary arrays packed as msgpack
   typed-array extensions (float32).
2. Each command is msgpack-encoded (``umsgpack``, as meshcat does), the
   length-prefixed messages are concatenated and base64-embedded in the page,
   next to the Meshcat viewer bundle
   (``meshcat/viewer/dist/main.min.js`` of the installed ``meshcat`` package)
   inlined in a ``<script>``. On load, the page decodes each command and hands
   it to ``viewer.handle_command_bytearray`` — exactly what the websocket
   handler of a live viewer does — so the browser needs nothing but the file.
   Large scenes (embedded meshes) are gzip-compressed and inflated by the
   browser's ``DecompressionStream``.
3. A URL fragment freezes the animation for screenshots and figures:
   ``page.html#frame=K`` shows path frame K, ``#t=S`` the time S [s];
   ``#still`` (with either) also hides the controls.

The page keeps the viewer's controls (orbit, the "Animations" panel with
play / pause / time scrubber).
"""

from __future__ import annotations

import base64
import functools
import gzip
import html as html_escape
import importlib.util
import json
import struct
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import umsgpack
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter
from ..files import atomic_write_text
from ..kinematics.robot import Robot
from ..manifold import ManifoldSet

if TYPE_CHECKING:
    from ..collision import Scene
from .camera import camera_commands
from .collision import clearance_colors, clearance_of, collision_model_of, obstacle_objects
from .commands import (
    f32,
    pose_clip,
    set_object,
    set_property,
    set_transform,
    target_position,
    translation,
)
from .scene import RobotScene, line_segments, overlay, target_marker

__all__ = [
    "animation_commands",
    "animation_html",
    "meshcat_js",
    "standalone_html",
    "write_animation_html",
]

_LOOP_REPEAT = 2201  # THREE.LoopRepeat
_LOOP_PINGPONG = 2202  # THREE.LoopPingPong
ROOT = "/meshcat"
GHOST_RGBA = (0.55, 0.6, 0.7, 0.22)
#: Target marker radius as a share of the framed box's diagonal.
TARGET_SIZE = 0.025
#: The camera frames the visuals' boxes at up to this many frames of a path (evenly
#: picked; frames a path step apart move the boxes by little) plus every frame's origins.
CAMERA_FRAMES = 2000


@functools.lru_cache(maxsize=1)
def meshcat_js() -> str:
    """The Meshcat viewer bundle shipped inside the installed ``meshcat`` package.

    Located with ``importlib.util.find_spec`` so the ``meshcat`` package (and its
    ZeroMQ server module) is never imported.
    """
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:  # pragma: no cover - a dependency
        raise InvalidParameter("meshcat", None, "the installed meshcat package")
    base = Path(next(iter(spec.submodule_search_locations)))
    return (base / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


def animation_commands(
    robot: Robot,
    frames: ArrayLike,
    *,
    target: ArrayLike | None = None,
    fps: float = 30.0,
    ghosts: int = 0,
    closed: bool = True,
    scene: RobotScene | None = None,
    frame_points: ArrayLike | None = None,
    obstacles: Scene | None = None,
    clearance: ArrayLike | None = None,
) -> list[dict]:
    """Meshcat commands that draw the robot and animate it along ``frames``.

    Args:
        robot: the robot.
        frames: configurations (F, n) in order.
        target: task position [m] (3,) marked by a red sphere; None for no marker.
        fps: frames per second of the animation.
        ghosts: number of translucent poses drawn along the path (primitive
            visuals plus a stick figure through the joint origins).
        closed: True repeats the motion (a loop), False plays it back and forth.
        scene: a prebuilt :class:`RobotScene` (built from ``robot`` when None).
        frame_points: more points (K, 3) [m] the camera must frame (a workspace map).
        obstacles: scene obstacles to draw (translucent purple), or None.
        clearance: per-frame clearance (F,) [m]: the arm's primitive and STL visuals
            turn red as it nears contact (:func:`smm_pin.viz.collision.clearance_colors`).

    Returns:
        The commands, in order.
    """
    frames = np.asarray(frames, dtype=float).reshape(-1, robot.nq)
    if len(frames) == 0:
        raise InvalidParameter("frames", 0, "at least one configuration")
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidParameter("fps", fps, "a finite number > 0")
    if isinstance(ghosts, bool) or not isinstance(ghosts, int) or ghosts < 0:
        raise InvalidParameter("ghosts", ghosts, "an integer ≥ 0")
    scene = scene or RobotScene(robot)
    placements = scene.placements(frames)
    cmds: list[dict] = []
    for v in scene.visuals:
        cmds.append(set_object(f"{ROOT}/robot/{v.name}", v.object))
    for k, v in enumerate(scene.visuals):
        cmds.append(set_transform(f"{ROOT}/robot/{v.name}", placements[0, k]))
    for name, obj, pose in obstacle_objects(obstacles) if obstacles is not None else ():
        cmds.append(set_object(f"{ROOT}/obstacles/{name}", obj))
        cmds.append(set_transform(f"{ROOT}/obstacles/{name}", pose))

    joints = scene.joint_positions(frames)
    # everything the camera frames: the swept box of every visual's geometry (not only
    # the link origins: the Panda's meshes reach ~0.1 m past them), the joints, the target
    # and the caller's extra points
    pts = [scene.swept_corners(placements[:: max(1, len(frames) // CAMERA_FRAMES)])]
    pts += [placements[:, :, :3, 3].reshape(-1, 3), joints.reshape(-1, 3)]
    if target is not None:
        target = np.asarray(target, dtype=float).reshape(3)
        pts.append(target[None])
    if frame_points is not None:
        pts.append(np.asarray(frame_points, dtype=float).reshape(-1, 3))
    allpts = np.concatenate(pts)
    lower, upper = allpts.min(axis=0), allpts.max(axis=0)
    extent = float(max(np.linalg.norm(upper - lower), 0.1))

    if target is not None:
        cmds.append(set_object(f"{ROOT}/target", target_marker(TARGET_SIZE * extent)))
        cmds.append(set_transform(f"{ROOT}/target", translation(target)))

    if ghosts and len(frames) > 1:
        picks = np.unique(np.linspace(0, len(frames) - 1, ghosts, endpoint=not closed).astype(int))
        copies = scene.copy_objects(GHOST_RGBA)
        for g, f in enumerate(picks):
            for v in copies:
                k = next(i for i, w in enumerate(scene.visuals) if w.index == v.index)
                cmds.append(set_object(f"{ROOT}/ghosts/{g}/{v.name}", overlay(v.object)))
                cmds.append(set_transform(f"{ROOT}/ghosts/{g}/{v.name}", placements[f, k]))
            chain = joints[f]
            seg = np.repeat(chain, 2, axis=0)[1:-1]
            cmds.append(
                set_object(
                    f"{ROOT}/ghosts/{g}/skeleton", line_segments(seg, (*GHOST_RGBA[:3], 0.6))
                )
            )

    # camera: the whole swept box in view (smm_pin.viz.camera); the grid is hidden (its
    # far edge reads as a false horizon)
    cmds += camera_commands(allpts, (ROOT, "/Grid", "/Axes"))
    cmds.append(set_property("/Grid", "visible", False))

    if len(frames) > 1:
        times = f32(np.arange(len(frames), dtype=float))
        anims = []
        for k, v in enumerate(scene.visuals):
            anims.append(pose_clip(f"{ROOT}/robot/{v.name}", placements[:, k], times, fps))
        if clearance is not None:
            anims += _clearance_clips(scene, clearance, times, fps)
        cmds.append(
            {
                "type": "set_animation",
                "path": "",
                "animations": anims,
                "options": {
                    "play": True,
                    "repetitions": float("inf"),
                    "loopMode": _LOOP_REPEAT if closed else _LOOP_PINGPONG,
                    "clampWhenFinished": True,
                },
            }
        )
    return cmds


def _clearance_clips(
    scene: RobotScene, clearance: ArrayLike, times: umsgpack.Ext, fps: float
) -> list[dict]:
    """Material-colour clips of the visuals with one material (not Collada files)."""
    clips = []
    for v in scene.visuals:
        materials = v.object.get("materials") or []
        if v.object["object"].get("type") != "Mesh" or len(materials) != 1:
            continue
        c = materials[0]["color"]
        rgb = np.array([(c >> 16) & 255, (c >> 8) & 255, c & 255]) / 255.0
        track = {"name": ".material.color", "type": "color", "times": times}
        track["values"] = f32(clearance_colors(clearance, rgb).reshape(-1))
        clip = {"fps": float(fps), "name": "default", "tracks": [track]}
        clips.append({"path": f"{ROOT}/robot/{v.name}/<object>", "clip": clip})
    return clips


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#smm-caption {{ position: absolute; left: 8px; bottom: 8px; padding: 4px 8px;
  font: 13px sans-serif; color: #fff; background: rgba(0, 0, 0, 0.45); border-radius: 4px; }}
body.still .dg, body.still #smm-caption {{ display: none; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="smm-caption">{caption}</div>
<script>{js}</script>
<script id="smm-scene" type="application/octet-stream">{scene}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
window.smm = {meta};
(function () {{
  var smm = window.smm;
  function fromBase64(text) {{
    var raw = atob(text.trim());
    var bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    return bytes;
  }}
  function replay(bytes) {{
    // frames of [uint32 little-endian length][msgpack command], as a websocket would deliver
    var view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    var off = 0;
    while (off < bytes.length) {{
      var n = view.getUint32(off, true);
      off += 4;
      viewer.handle_command_bytearray(bytes.slice(off, off + n));
      off += n;
    }}
  }}
  function freeze() {{
    var params = new URLSearchParams(window.location.hash.replace(/^#/, "").replace(/,/g, "&"));
    if (params.has("still")) document.body.classList.add("still");
    var t = null;
    if (params.has("frame")) t = Number(params.get("frame")) / smm.fps;
    if (params.has("t")) t = Number(params.get("t"));
    if (t !== null && isFinite(t) && viewer.animator.actions.length > 0) {{
      viewer.animator.pause();
      viewer.animator.seek(t);
      viewer.animator.display_progress(t);
    }}
    document.body.dataset.ready = "1";
  }}
  var bytes = fromBase64(document.getElementById("smm-scene").textContent);
  if (smm.gzip) {{
    // inflate with the streams API directly (no Blob or Response: no loader involved)
    var ds = new DecompressionStream("gzip");
    var writer = ds.writable.getWriter();
    writer.write(bytes);
    writer.close();
    var reader = ds.readable.getReader();
    var chunks = [], total = 0;
    var pump = function (res) {{
      if (res.done) {{
        var all = new Uint8Array(total), at = 0;
        for (var k = 0; k < chunks.length; k++) {{
          all.set(chunks[k], at);
          at += chunks[k].length;
        }}
        replay(all);
        freeze();
        return;
      }}
      chunks.push(res.value);
      total += res.value.length;
      return reader.read().then(pump);
    }};
    reader.read().then(pump);
  }} else {{
    replay(bytes);
    freeze();
  }}
}})();
</script>
</body>
</html>
"""

#: Scenes larger than this [bytes] are gzip-compressed in the page (meshes).
GZIP_ABOVE = 2_000_000


def standalone_html(
    commands: list[dict],
    *,
    title: str = "smm_pin",
    caption: str = "",
    meta: dict | None = None,
    compress: bool | None = None,
) -> str:
    """A self-contained page: the Meshcat viewer and ``commands`` replayed on load.

    Args:
        commands: Meshcat commands (dicts as :func:`animation_commands` returns).
        title: page title.
        caption: one line shown in the bottom-left corner (plain text).
        meta: JSON-ready data exposed to the page as ``window.smm``; ``fps``
            (frames per second) is needed by ``#frame=K``.
        compress: gzip the embedded scene (the page inflates it with the
            browser's ``DecompressionStream``: Chrome 80+, Firefox 113+,
            Safari 16.4+); None compresses scenes above :data:`GZIP_ABOVE` bytes.

    Returns:
        The HTML document.
    """
    parts = []
    for c in commands:
        packed = umsgpack.packb(c)
        parts.append(struct.pack("<I", len(packed)))
        parts.append(packed)
    scene = b"".join(parts)
    if compress is None:
        compress = len(scene) > GZIP_ABOVE
    if compress:
        scene = gzip.compress(scene, compresslevel=6, mtime=0)
    meta = {"fps": 30.0, **(meta or {}), "gzip": bool(compress)}
    return _PAGE.format(
        title=html_escape.escape(title),
        caption=html_escape.escape(caption),
        js=meshcat_js(),
        scene=base64.b64encode(scene).decode("ascii"),
        meta=json.dumps(meta).replace("</", "<\\/"),
    )


def animation_html(
    path: ManifoldSet,
    *,
    robot: Robot | None = None,
    fps: float = 30.0,
    ghosts: int = 0,
    title: str | None = None,
) -> str:
    """The standalone page animating a self-motion path.

    Args:
        path: a path result (:func:`smm_pin.motion.path.self_motion_path`) or any
            manifold set whose ``q`` rows are in motion order.
        robot: the robot (loaded from ``path`` when None). Obstacles are drawn and
            the arm coloured by clearance when it has a collision model (then its
            clearance is computed) or the result recorded one (then its
            ``arrays["clearance"]`` is used when present).
        fps: frames per second.
        ghosts: translucent poses drawn along the path.
        title: page title (robot and method when None).

    Returns:
        The HTML document.
    """
    explicit = robot is not None and robot.collisions is not None  # the caller's own model
    robot = robot if robot is not None else path.load_robot()
    closed = bool(path.info.get("closed", True))
    target = target_position(path.task)
    model = collision_model_of(path, robot)
    if explicit and path.points:
        clearance = model.distance(path.q)[0]
    else:
        clearance = clearance_of(path, model)
    cmds = animation_commands(
        robot,
        path.q,
        target=target,
        fps=fps,
        ghosts=ghosts,
        closed=closed,
        obstacles=None if model is None else model.scene,
        clearance=clearance,
    )
    n = path.points
    step = path.params.get("step")
    label = int(path.component[0]) if n else -1
    caption = (
        f"{robot.name}: self-motion on component {label}, {n} frames"
        + (f" (≤ {step:g} rad apart)" if step else "")
        + f", max task error {path.max_residual:.1e}; red sphere: target"
    )
    meta = {
        "fps": float(fps),
        "frames": int(n),
        "duration_s": float(max(n - 1, 0) / fps),
        "robot": robot.name,
        "component": label,
        "closed": closed,
    }
    return standalone_html(
        cmds, title=title or f"smm_pin: {robot.name} self-motion", caption=caption, meta=meta
    )


def write_animation_html(path: ManifoldSet, out: str | Path, **options) -> Path:
    """Write :func:`animation_html` of ``path`` to ``out`` atomically; returns the path."""
    text = animation_html(path, **options)

    return atomic_write_text(out, text)
