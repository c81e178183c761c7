"""A standalone Meshcat page of a workspace map: the targets as a coloured point cloud.

The robot stands at its reference configuration; every reachable target is a
point coloured by its number of self-motion manifolds (the colours of
:func:`~smm_pin.workspace.plot.plot_map`: blue 1, orange 2, green 3, …),
targets whose computation failed are dark grey, unreachable targets are left
out (or drawn light grey with ``unreachable=True``). The page embeds the viewer
and the scene (:func:`smm_pin.viz.html.standalone_html`): it opens from disk.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import umsgpack

from ..exceptions import InvalidParameter
from ..files import atomic_write_text

__all__ = ["map_colours", "map_html", "write_map_html"]

_EXT_FLOAT32 = 0x17
_ERROR_RGB = (0.27, 0.27, 0.27)
_UNREACHABLE_RGB = (0.87, 0.87, 0.87)


def map_colours(df) -> np.ndarray:
    """RGB per target (T, 3) in [0, 1]: tab10 by component count; error and unreachable grey."""
    import matplotlib

    tab10 = matplotlib.colormaps["tab10"]
    comps = df["components"].to_numpy(dtype=float, na_value=np.nan)
    err = df["error"].notna().to_numpy()
    out = np.empty((len(df), 3))
    for i, (k, e) in enumerate(zip(comps, err, strict=True)):
        if e:
            out[i] = _ERROR_RGB
        elif not k > 0:
            out[i] = _UNREACHABLE_RGB
        else:
            out[i] = tab10((int(k) - 1) % 10)[:3]
    return out


def _points(positions: np.ndarray, colours: np.ndarray, size: float) -> dict:
    geom = {
        "uuid": str(uuid.uuid4()),
        "type": "BufferGeometry",
        "data": {
            "attributes": {
                name: {
                    "itemSize": 3,
                    "type": "Float32Array",
                    "array": umsgpack.Ext(_EXT_FLOAT32, np.asarray(a, np.float32).tobytes()),
                    "normalized": False,
                }
                for name, a in (("position", positions), ("color", colours))
            }
        },
    }
    mat = {
        "uuid": str(uuid.uuid4()),
        "type": "PointsMaterial",
        "size": float(size),
        "sizeAttenuation": True,
        "vertexColors": True,
    }
    return {
        "metadata": {"version": 4.5, "type": "Object"},
        "geometries": [geom],
        "materials": [mat],
        "object": {
            "uuid": str(uuid.uuid4()),
            "type": "Points",
            "geometry": geom["uuid"],
            "material": mat["uuid"],
            "matrix": [float(v) for v in np.eye(4).reshape(-1)],
        },
    }


def map_html(df, robot=None, *, unreachable: bool = False, point_size: float | None = None) -> str:
    """The standalone page of a map (``read_map(MAP_DIR)``).

    Args:
        df: the map DataFrame (its ``attrs["smm_map"]`` names the robot).
        robot: the robot (loaded from the map's metadata when None).
        unreachable: also draw unreachable targets (light grey).
        point_size: point size [m] (default: 0.3 × the smallest target spacing; three.js
            draws a point about 1.3 × its size wide at the viewer's 75° field of view).

    Returns:
        The HTML document.
    """
    from ..viz.html import ROOT, animation_commands, standalone_html

    spec = df.attrs.get("smm_map", {}).get("spec", {})
    if robot is None:
        from ..kinematics.catalog import load_robot

        if "robot" not in spec:
            raise InvalidParameter("map", "no metadata", "a map read with read_map(MAP_DIR)")
        robot = load_robot(
            spec["robot"], frame=spec.get("frame"), locked_joints=spec.get("locked_joints")
        )
    pos = df[["x", "y", "z"]].to_numpy(dtype=float)
    rgb = map_colours(df)
    keep = np.ones(len(df), bool) if unreachable else ~np.all(rgb == _UNREACHABLE_RGB, axis=1)
    if point_size is None:
        gaps = [np.diff(np.unique(np.round(pos[:, k], 9))) for k in range(3)]
        gaps = [g.min() for g in gaps if g.size]
        point_size = 0.3 * min(gaps) if gaps else 0.01
    cmds = animation_commands(robot, [robot.reference_configuration()], frame_points=pos[keep])
    cmds.append(
        {
            "type": "set_object",
            "path": f"{ROOT}/map",
            "object": _points(pos[keep], rgb[keep], point_size),
        }
    )
    counts = df["components"].dropna().astype(int)
    kinds = ", ".join(f"{k}: {int((counts == k).sum())}" for k in sorted(set(counts)) if k > 0)
    caption = (
        f"{robot.name} {spec.get('task', '')} map ({spec.get('method', '')}), {len(df)} targets; "
        f"colour = number of self-motion manifolds (blue 1, orange 2, green 3; targets {kinds}); "
        "dark grey: error" + ("; light grey: unreachable" if unreachable else "")
    )
    meta = {"targets": len(df), "drawn": int(keep.sum()), "robot": robot.name}
    return standalone_html(cmds, title=f"smm_pin map: {robot.name}", caption=caption, meta=meta)


def write_map_html(df, out: str | Path, **options) -> Path:
    """Write :func:`map_html` of ``df`` to ``out`` atomically; returns the path."""
    text = map_html(df, **options)
    return atomic_write_text(out, text)
