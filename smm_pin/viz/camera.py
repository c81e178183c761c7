"""Camera framing of the standalone pages: the whole swept robot and the target in view.

The Meshcat viewer orbits about the world origin and keeps the horizon level
only for an eye in the x-z plane, so the scene (robot, grid, axes) is moved
instead: the middle of everything to frame goes to the origin, turned so that
the view from +x is the view from azimuth 40° (between +x and +y); the eye sits
25° above. Its distance is the smallest at which every point to frame (the
corners of each visual's box at the path's frames, the target) projects inside
the viewer's field of view (75° vertical, the viewer's
default camera) with a margin, for any window at least as wide as it is tall
(the horizontal field is then at least the vertical one; a portrait window may
crop the sides).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .commands import set_property, set_transform, translation

__all__ = [
    "AZIMUTH_DEG",
    "ELEVATION_DEG",
    "FIT_MARGIN",
    "FOV_DEG",
    "camera_commands",
    "camera_distance",
    "scene_placement",
]

#: The Meshcat viewer's default vertical field of view [deg].
FOV_DEG = 75.0
#: Azimuth of the view [deg], from +x towards +y.
AZIMUTH_DEG = 40.0
#: Elevation of the eye above the horizontal [deg].
ELEVATION_DEG = 25.0
#: The framed box fills at most this share of the half field of view.
FIT_MARGIN = 0.9


def scene_placement(lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """The transform (4, 4) that moves the box's centre to the origin and turns the azimuth."""
    centre = 0.5 * (np.asarray(lower, dtype=float) + np.asarray(upper, dtype=float))
    az = np.deg2rad(AZIMUTH_DEG)
    turn = np.eye(4)
    turn[:2, :2] = [[np.cos(az), np.sin(az)], [-np.sin(az), np.cos(az)]]
    return turn @ translation(-centre)


def camera_distance(points: ArrayLike) -> float:
    """Distance [m] of the eye from the origin that frames ``points`` (K, 3) [m].

    The points are in the moved scene's frame (:func:`scene_placement` applied).
    The eye looks at the origin from direction d = (cos el, 0, sin el); a point p
    is at depth D − p·d and must satisfy |p·right| and |p·up| ≤ margin · depth ·
    tan(fov / 2), so D ≥ p·d + max(|p·right|, |p·up|) / (margin · tan(fov / 2)).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    el = np.deg2rad(ELEVATION_DEG)
    d = np.array([np.cos(el), 0.0, np.sin(el)])
    up = np.array([-np.sin(el), 0.0, np.cos(el)])
    right = np.array([0.0, 1.0, 0.0])
    tan = FIT_MARGIN * np.tan(np.deg2rad(FOV_DEG) / 2)
    need = p @ d + np.maximum(np.abs(p @ right), np.abs(p @ up)) / tan
    return float(max(need.max(), 0.1))


def camera_commands(points: ArrayLike, nodes: tuple[str, ...]) -> list[dict]:
    """Commands that place ``nodes`` and the camera so every one of ``points`` is in view.

    Args:
        points: world points (K, 3) [m] to frame (the corners of the swept visuals'
            boxes, the target, …); the middle of their box goes to the view's centre.
        nodes: scene paths moved by :func:`scene_placement` (the robot root, grid, axes).

    Returns:
        ``set_transform`` commands for the nodes, then the camera position
        (``/Cameras/default/rotated/<object>``, in that node's y-up frame).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    place = scene_placement(pts.min(axis=0), pts.max(axis=0))
    moved = pts @ place[:3, :3].T + place[:3, 3]
    dist = camera_distance(moved)
    el = np.deg2rad(ELEVATION_DEG)
    eye = dist * np.array([np.cos(el), np.sin(el), 0.0])  # y-up: x forward, y up
    cmds = [set_transform(node, place) for node in nodes]
    cmds.append(
        set_property("/Cameras/default/rotated/<object>", "position", [float(v) for v in eye])
    )
    return cmds
