"""Robot geometry as Meshcat scene objects, and their placements along a path.

:class:`RobotScene` reads a robot's URDF visuals through Pinocchio's geometry
model (``pin.buildGeomFromUrdfString(..., pin.VISUAL, package_dirs=...)``):
primitives (box, cylinder, sphere — the ``dh5`` arm) become three.js
geometries, mesh files (``.dae`` with their own materials, ``.stl``, ``.obj``
— example-robot-data robots) are embedded whole, so a page needs no file
server. Objects are described in the three.js JSON the Meshcat viewer
consumes (``set_object`` commands); :meth:`RobotScene.placements` gives each
visual's world transform per configuration, which :mod:`smm_pin.viz.html`
turns into Meshcat animation tracks.
"""

from __future__ import annotations

import base64
import itertools
import uuid
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import umsgpack
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter
from ..kinematics.geometry import build_geometry
from ..kinematics.robot import Robot

__all__ = [
    "RobotScene",
    "TARGET_RGBA",
    "Visual",
    "box",
    "color_int",
    "cylinder",
    "line_segments",
    "mesh_object",
    "overlay",
    "sphere",
    "target_marker",
]

_EXT_UINT8 = 0x12
_EXT_FLOAT32 = 0x17
#: Three.js cylinders run along y; URDF ones along z: rotate +90° about x.
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


def color_int(rgb: ArrayLike) -> int:
    """An RGB triple in [0, 1] as the 0xRRGGBB integer three.js uses."""
    c = np.clip(np.asarray(rgb, dtype=float)[:3], 0.0, 1.0)
    r, g, b = (round(255 * float(v)) for v in c)
    return (r << 16) | (g << 8) | b


def _uuid() -> str:
    return str(uuid.uuid4())


def _material(rgba: ArrayLike, kind: str = "MeshPhongMaterial") -> dict:
    rgba = np.asarray(rgba, dtype=float)
    opacity = float(rgba[3]) if rgba.size > 3 else 1.0
    return {
        "uuid": _uuid(),
        "type": kind,
        "color": color_int(rgba),
        "transparent": opacity < 1.0,
        "opacity": opacity,
        "depthWrite": opacity >= 1.0,
        "side": 2,
    }


def _column_major(matrix: NDArray[np.float64]) -> list[float]:
    return [float(v) for v in np.asarray(matrix, dtype=float).T.reshape(-1)]


def _object(geometry: dict, material: dict, matrix: NDArray | None = None, kind="Mesh") -> dict:
    """A three.js JSON object (the ``object`` of a Meshcat ``set_object`` command)."""
    return {
        "metadata": {"version": 4.5, "type": "Object"},
        "geometries": [geometry],
        "materials": [material],
        "object": {
            "uuid": _uuid(),
            "type": kind,
            "geometry": geometry["uuid"],
            "material": material["uuid"],
            "matrix": _column_major(np.eye(4) if matrix is None else matrix),
        },
    }


def box(size: ArrayLike, rgba: ArrayLike, matrix: NDArray | None = None) -> dict:
    """A box of edge lengths ``size`` [m] (3,) centred on its frame."""
    x, y, z = (float(v) for v in size)
    geom = {"uuid": _uuid(), "type": "BoxGeometry", "width": x, "height": y, "depth": z}
    return _object(geom, _material(rgba), matrix)


def sphere(radius: float, rgba: ArrayLike, matrix: NDArray | None = None) -> dict:
    """A sphere of ``radius`` [m]."""
    geom = {
        "uuid": _uuid(),
        "type": "SphereGeometry",
        "radius": float(radius),
        "widthSegments": 24,
        "heightSegments": 16,
    }
    return _object(geom, _material(rgba), matrix)


def cylinder(radius: float, length: float, rgba: ArrayLike, matrix: NDArray | None = None) -> dict:
    """A cylinder along its frame's z axis (URDF convention), centred."""
    geom = {
        "uuid": _uuid(),
        "type": "CylinderGeometry",
        "radiusTop": float(radius),
        "radiusBottom": float(radius),
        "height": float(length),
        "radialSegments": 32,
    }
    m = _Y_TO_Z if matrix is None else np.asarray(matrix) @ _Y_TO_Z
    return _object(geom, _material(rgba), m)


#: Colour of the target marker (red, mostly opaque).
TARGET_RGBA = (0.9, 0.05, 0.05, 0.85)


def target_marker(radius: float, rgba: ArrayLike = TARGET_RGBA) -> dict:
    """The task target: a sphere of ``radius`` [m] drawn on top of everything.

    Its material neither tests nor writes depth and it renders last
    (``renderOrder``), so the arm never hides it (at the Panda's targets the
    tool is inside the wrist's shell, and so would be a depth-tested marker).
    """
    obj = sphere(radius, rgba)
    obj["materials"][0].update(depthTest=False, depthWrite=False, transparent=True)
    obj["object"]["renderOrder"] = 10
    return obj


def overlay(obj: dict, factor: float = -1.0, units: float = -4.0) -> dict:
    """``obj`` with every material's depth pulled towards the eye (``polygonOffset``).

    A translucent copy of the arm (a ghost) drawn where the arm itself is would
    z-fight it (the two depths are equal, so the depth test passes pixel by pixel
    at random); offset, the ghost passes everywhere it coincides and tints the
    arm evenly. Changes ``obj`` in place and returns it.
    """
    for mat in obj.get("materials") or []:
        mat.update(polygonOffset=True, polygonOffsetFactor=factor, polygonOffsetUnits=units)
    return obj


def line_segments(points: ArrayLike, rgba: ArrayLike) -> dict:
    """Line segments between consecutive pairs of ``points`` (2K, 3) [m]."""
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    geom = {
        "uuid": _uuid(),
        "type": "BufferGeometry",
        "data": {
            "attributes": {
                "position": {
                    "itemSize": 3,
                    "type": "Float32Array",
                    "array": umsgpack.Ext(_EXT_FLOAT32, pts.tobytes()),
                    "normalized": False,
                }
            }
        },
    }
    mat = _material(rgba, "LineBasicMaterial")
    mat["linewidth"] = 2
    return _object(geom, mat, kind="LineSegments")


def mesh_object(path: str | Path, rgba: ArrayLike | None, scale: ArrayLike = (1, 1, 1)) -> dict:
    """A mesh file embedded whole: ``.dae`` keeps its own materials unless ``rgba`` is given.

    Args:
        path: mesh file (``.dae``, ``.stl`` or ``.obj``).
        rgba: colour (4,) in [0, 1]; None keeps a Collada file's materials
            (other formats then get light grey).
        scale: mesh scale (3,) from the URDF.

    Returns:
        The three.js JSON object.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    matrix = np.diag([*np.asarray(scale, dtype=float), 1.0])
    if suffix == ".dae":
        obj = {
            "uuid": _uuid(),
            "type": "_meshfile_object",
            "format": "dae",
            "data": path.read_text(errors="replace"),
            "resources": _dae_images(path),
            "matrix": _column_major(matrix),
        }
        data = {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [], "materials": []}
        if rgba is not None:
            mat = _material(rgba)
            data["materials"].append(mat)
            obj["material"] = mat["uuid"]
        data["object"] = obj
        return data
    if suffix == ".stl":
        payload: object = umsgpack.Ext(_EXT_UINT8, path.read_bytes())
    elif suffix == ".obj":
        payload = path.read_text(errors="replace")
    else:
        raise InvalidParameter("mesh file", str(path), "a .dae, .stl or .obj file")
    geom = {"uuid": _uuid(), "type": "_meshfile_geometry", "format": suffix[1:], "data": payload}
    return _object(geom, _material((0.8, 0.8, 0.8, 1.0) if rgba is None else rgba), matrix)


def _dae_images(path: Path) -> dict[str, str]:
    """Texture images a Collada file names, as data URIs keyed by their reference."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return {}
    out: dict[str, str] = {}
    for elem in root.iter():
        if elem.tag.endswith("init_from") and elem.text and "." in elem.text:
            ref = elem.text.strip()
            img = (path.parent / ref).resolve()
            if img.is_file() and img.suffix.lower() in (".png", ".jpg", ".jpeg"):
                mime = "png" if img.suffix.lower() == ".png" else "jpeg"
                out[ref] = (
                    f"data:image/{mime};base64," + base64.b64encode(img.read_bytes()).decode()
                )
    return out


@dataclass
class Visual:
    """One visual of a robot in the scene.

    Attributes:
        name: scene node name (the Pinocchio geometry object's name).
        object: three.js JSON object, in the visual's own frame.
        index: index of the geometry object in Pinocchio's geometry model.
        is_mesh: True when it embeds a mesh file.
        bounds: the geometry's axis-aligned box in its own frame, (2, 3) [m]
            (lower and upper corner; meshes include their URDF scale).
    """

    name: str
    object: dict
    index: int
    is_mesh: bool
    bounds: NDArray[np.float64] | None = None


class RobotScene:
    """The visual geometry of a robot, ready for Meshcat.

    Args:
        robot: the robot (its URDF and ``package_dirs`` resolve the visuals).

    Attributes:
        robot: the robot.
        geometry_model: Pinocchio's visual geometry model.
        visuals: the supported visuals (unsupported shapes are skipped with a warning).
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.geometry_model = build_geometry(robot, "visual")
        self.geometry_data = pin.GeometryData(self.geometry_model)
        self.visuals: list[Visual] = []
        for i, g in enumerate(self.geometry_model.geometryObjects):
            obj = self._object(g, None)
            if obj is None:
                warnings.warn(f"visual {g.name!r}: unsupported geometry, skipped", stacklevel=2)
                continue
            is_mesh = bool(g.meshPath and _is_file(g))
            self.visuals.append(Visual(g.name, obj, i, is_mesh, _local_bounds(g)))

    @staticmethod
    def _object(g: pin.GeometryObject, rgba: ArrayLike | None) -> dict | None:
        geom = g.geometry
        kind = type(geom).__name__
        color = np.asarray(g.meshColor, dtype=float) if rgba is None else np.asarray(rgba)
        scale = np.asarray(g.meshScale, dtype=float)
        if kind == "Box":
            return box(2.0 * np.asarray(geom.halfSide) * scale, color)
        if kind == "Sphere":
            return sphere(geom.radius * float(scale[0]), color)
        if kind in ("Cylinder", "Capsule"):
            return cylinder(geom.radius * float(scale[0]), 2.0 * geom.halfLength, color)
        if _is_file(g):
            keep = rgba is None and not g.overrideMaterial and g.meshPath.lower().endswith(".dae")
            return mesh_object(g.meshPath, None if keep else color, scale)
        return None

    def copy_objects(self, rgba: ArrayLike, *, meshes: bool = False) -> list[Visual]:
        """The visuals recoloured (e.g. translucent ghosts); mesh visuals only when ``meshes``."""
        out = []
        for v in self.visuals:
            if v.is_mesh and not meshes:
                continue
            obj = self._object(self.geometry_model.geometryObjects[v.index], rgba)
            out.append(Visual(v.name, obj, v.index, v.is_mesh, v.bounds))
        return out

    def swept_corners(self, placements: ArrayLike) -> NDArray[np.float64]:
        """The corners of every visual's own box at every frame, (F · V · 8, 3) [m].

        Each visual's box (:attr:`Visual.bounds`, its origin when coal gives none)
        placed by its transform: points whose hull holds the visual geometry along
        the whole path, not only the frame origins.

        Args:
            placements: visual transforms (F, V, 4, 4), as :meth:`placements` returns.

        Returns:
            World points (F · V · 8, 3) [m].
        """
        t = np.asarray(placements, dtype=float)
        if not self.visuals:  # a robot without visuals: nothing to frame but its joints
            return np.zeros((0, 3))
        none = np.zeros((2, 3))  # a visual coal gives no box for: its origin
        bounds = np.stack([none if v.bounds is None else v.bounds for v in self.visuals])
        pick = np.array(list(itertools.product((0, 1), repeat=3)))  # (8, 3) lower/upper
        corners = bounds[:, pick, [0, 1, 2]]  # (V, 8, 3) in each visual's frame
        world = np.einsum("fvij,vkj->fvki", t[..., :3, :3], corners) + t[..., None, :3, 3]
        return world.reshape(-1, 3)

    @property
    def has_meshes(self) -> bool:
        """True when some visual embeds a mesh file."""
        return any(v.is_mesh for v in self.visuals)

    def placements(self, qs: ArrayLike) -> NDArray[np.float64]:
        """World transforms of every visual for each configuration.

        Args:
            qs: configurations (F, n).

        Returns:
            Homogeneous transforms (F, V, 4, 4), V = ``len(self.visuals)``.
        """
        qs = np.asarray(qs, dtype=float).reshape(-1, self.robot.nq)
        model, data = self.robot.model, self.robot.data
        out = np.empty((len(qs), len(self.visuals), 4, 4))
        for f, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, self.geometry_model, self.geometry_data)
            for k, v in enumerate(self.visuals):
                out[f, k] = self.geometry_data.oMg[v.index].homogeneous
        return out

    def joint_positions(self, qs: ArrayLike, frame: str | None = None) -> NDArray[np.float64]:
        """Origins of the joints and of the tool frame per configuration, (F, J + 1, 3) [m]."""
        qs = np.asarray(qs, dtype=float).reshape(-1, self.robot.nq)
        model, data = self.robot.model, self.robot.data
        fid = self.robot.frame_id(frame)
        out = np.empty((len(qs), model.njoints, 3))
        for f, q in enumerate(qs):
            pin.framesForwardKinematics(model, data, q)
            for j in range(1, model.njoints):
                out[f, j - 1] = data.oMi[j].translation
            out[f, -1] = data.oMf[fid].translation
        return out


def _local_bounds(g: pin.GeometryObject) -> NDArray[np.float64] | None:
    """The geometry's box in its own frame (2, 3) [m] from coal, or None when coal has none."""
    try:
        geom = g.geometry
        geom.computeLocalAABB()
        box = np.array([geom.aabb_local.min_, geom.aabb_local.max_], dtype=float)
    except (AttributeError, RuntimeError, TypeError, ValueError):
        return None
    return box if np.all(np.isfinite(box)) and np.all(box[1] >= box[0]) else None


def _is_file(g: pin.GeometryObject) -> bool:
    return bool(g.meshPath) and Path(g.meshPath).suffix.lower() in (".dae", ".stl", ".obj")
