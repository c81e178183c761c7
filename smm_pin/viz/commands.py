"""Meshcat commands as plain dicts: the messages a standalone page replays.

The same messages the Python ``meshcat`` package sends over ZeroMQ (and its server
forwards to the browser): ``set_object``, ``set_transform``, ``set_property``, and
animation clips whose binary arrays are msgpack float32 typed-array extensions.
:mod:`smm_pin.viz.html` and :mod:`smm_pin.viz.compare_html` build their pages from them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import umsgpack
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "f32",
    "pose_clip",
    "quaternions",
    "set_object",
    "set_property",
    "set_transform",
    "target_position",
    "translation",
]

_EXT_FLOAT32 = 0x17


def f32(values: ArrayLike) -> umsgpack.Ext:
    """Values as a msgpack float32 typed-array extension (how Meshcat packs arrays)."""
    return umsgpack.Ext(_EXT_FLOAT32, np.ascontiguousarray(values, dtype=np.float32).tobytes())


def set_object(path: str, obj: dict) -> dict:
    """A ``set_object`` command: put a three.js object at a Meshcat path."""
    return {"type": "set_object", "path": path, "object": obj}


def set_transform(path: str, matrix: NDArray[np.float64]) -> dict:
    """A ``set_transform`` command: the node's placement, a (4, 4) homogeneous matrix."""
    return {
        "type": "set_transform",
        "path": path,
        "matrix": f32(np.asarray(matrix, dtype=float).T.reshape(-1)),
    }


def set_property(path: str, prop: str, value: object) -> dict:
    """A ``set_property`` command: one property of a node (``visible``, ``color``, …)."""
    return {"type": "set_property", "path": path, "property": prop, "value": value}


def quaternions(rotations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (F, 3, 3) → quaternions (F, 4) as x, y, z, w, sign-continuous."""
    out = np.array([pin.Quaternion(np.asarray(r)).coeffs() for r in rotations])
    for i in range(1, len(out)):
        if np.dot(out[i], out[i - 1]) < 0:
            out[i] = -out[i]
    return out


def pose_clip(path: str, placements: NDArray[np.float64], times: umsgpack.Ext, fps: float) -> dict:
    """One node's animation clip: position and quaternion tracks.

    Args:
        path: the Meshcat node.
        placements: its placement at each frame, shape (F, 4, 4).
        times: the frame times, packed by :func:`f32`.
        fps: frames per second.
    """
    return {
        "path": path,
        "clip": {
            "fps": float(fps),
            "name": "default",
            "tracks": [
                {
                    "name": ".position",
                    "type": "vector3",
                    "times": times,
                    "values": f32(placements[:, :3, 3].reshape(-1)),
                },
                {
                    "name": ".quaternion",
                    "type": "quaternion",
                    "times": times,
                    "values": f32(quaternions(placements[:, :3, :3]).reshape(-1)),
                },
            ],
        },
    }


def target_position(task: dict) -> NDArray[np.float64] | None:
    """The target point [m] of a result's task dict (its first three numbers), or None."""
    target = task.get("target") or []
    return np.asarray(target[:3], dtype=float) if len(target) >= 3 else None


def translation(p: ArrayLike) -> NDArray[np.float64]:
    """A (4, 4) homogeneous matrix translating by ``p`` [m]."""
    m = np.eye(4)
    m[:3, 3] = np.asarray(p, dtype=float)
    return m
