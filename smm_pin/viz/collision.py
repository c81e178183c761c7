"""Collisions in the viewer: scene obstacles as Meshcat objects, the arm coloured by clearance.

- :func:`obstacle_objects`: every obstacle of a :class:`~smm_pin.collision.Scene` as a
  three.js object and its placement (boxes, spheres, cylinders, capsules as a
  cylinder with two spheres, meshes embedded whole), drawn translucent purple.
- :func:`clearance_colors`: per-frame colours (F, 3) from per-frame clearance [m]:
  red at contact (clearance ≤ 0), blending to the visual's own colour at
  :data:`CLEAR_AT` and beyond.
- :func:`clearance_of`: the clearance of each configuration of a result:
  ``arrays["clearance"]`` when the result has it, else computed with the robot's
  collision model (or None when there is none).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .scene import box, cylinder, mesh_object, sphere

if TYPE_CHECKING:
    from ..collision import CollisionModel, Obstacle, Scene
    from ..kinematics.robot import Robot
    from ..manifold import ManifoldSet

__all__ = [
    "CLEAR_AT",
    "CONTACT_RGB",
    "OBSTACLE_RGBA",
    "clearance_colors",
    "clearance_of",
    "collision_model_of",
    "obstacle_objects",
]

#: Obstacle colour: translucent purple (hue 275°), unlike the arm, target and sky.
OBSTACLE_RGBA = (0.55, 0.3, 0.85, 0.6)
#: Colour of an arm in contact.
CONTACT_RGB = (1.0, 0.0, 0.0)
#: Clearance [m] from which the arm keeps its own colour.
CLEAR_AT = 0.05


def _shape_objects(ob: Obstacle, rgba: ArrayLike) -> list[tuple[str, dict, NDArray]]:
    """(suffix, object, placement in the obstacle frame) pieces of one obstacle."""
    eye = np.eye(4)
    if ob.shape == "box":
        return [("", box(ob.dimensions, rgba), eye)]
    if ob.shape == "sphere":
        return [("", sphere(ob.dimensions[0], rgba), eye)]
    if ob.shape == "cylinder":
        return [("", cylinder(*ob.dimensions, rgba), eye)]
    if ob.shape == "capsule":
        radius, length = ob.dimensions
        ends = []
        for k, z in enumerate((-length / 2, length / 2)):
            m = np.eye(4)
            m[2, 3] = z
            ends.append((f"/end{k}", sphere(radius, rgba), m))
        return [("/body", cylinder(radius, length, rgba), eye), *ends]
    return [("", mesh_object(ob.file, rgba, ob.dimensions), eye)]


def obstacle_objects(
    scene: Scene, rgba: ArrayLike = OBSTACLE_RGBA
) -> list[tuple[str, dict, NDArray[np.float64]]]:
    """Meshcat objects of a scene's obstacles.

    Args:
        scene: the scene.
        rgba: colour (4,) in [0, 1].

    Returns:
        ``(node name, three.js object, world placement (4, 4))`` per drawn piece;
        node names are the obstacle names (capsules: ``name/body``, ``name/end0`` …).
    """
    out = []
    for ob in scene.obstacles:
        for suffix, obj, local in _shape_objects(ob, rgba):
            out.append((f"{ob.name}{suffix}", obj, ob.pose @ local))
    return out


def clearance_colors(
    clearance: ArrayLike, base_rgb: ArrayLike, clear_at: float = CLEAR_AT
) -> NDArray[np.float64]:
    """Per-frame colours: red at contact, ``base_rgb`` from ``clear_at`` on.

    Args:
        clearance: per-frame clearance (F,) [m] (≤ 0 in contact; inf when no pair).
        base_rgb: the visual's own colour (3,) in [0, 1].
        clear_at: clearance [m] > 0 at which the colour is fully ``base_rgb``.

    Returns:
        Colours (F, 3) in [0, 1].
    """
    c = np.asarray(clearance, dtype=float).reshape(-1)
    w = np.clip(np.nan_to_num(c, nan=clear_at, posinf=clear_at) / clear_at, 0.0, 1.0)[:, None]
    base = np.asarray(base_rgb, dtype=float)[:3]
    return (1.0 - w) * np.asarray(CONTACT_RGB) + w * base


def collision_model_of(result: ManifoldSet | None, robot: Robot) -> CollisionModel | None:
    """The robot's collision model, else the one a result recorded, else None."""
    if robot.collisions is not None:
        return robot.collisions
    settings = (getattr(result, "info", {}) or {}).get("collisions")
    if not settings:
        return None
    from ..collision import CollisionModel

    return CollisionModel.from_dict(robot, settings)


def clearance_of(result: ManifoldSet, model: CollisionModel | None) -> NDArray[np.float64] | None:
    """Clearance [m] of each configuration of a result, or None without collisions.

    ``result.arrays["clearance"]`` when the result recorded it, else computed
    with ``model`` (coal's distance, per configuration), else None.
    """
    arrays = getattr(result, "arrays", {}) or {}
    if "clearance" in arrays:
        return np.asarray(arrays["clearance"], dtype=float)
    if model is None:
        return None
    qs = np.asarray(result.q, dtype=float).reshape(-1, model.robot.nq)  # type: ignore[attr-defined]
    return model.distance(qs)[0] if len(qs) else np.zeros(0)
