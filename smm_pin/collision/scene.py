"""Scene files: obstacles in the robot's base frame, read from YAML.

A scene file is a YAML mapping with one key, ``obstacles``, a list of
obstacles. Each obstacle is a mapping::

    obstacles:
      - name: table                 # optional; default "<shape><index>"
        shape: box                  # box | sphere | cylinder | capsule | mesh
        size: [1.0, 0.8, 0.04]      # box: full edge lengths x, y, z [m]
        pose: [0.4, 0, -0.02, 0, 0, 0]   # x y z roll pitch yaw [m, rad]
      - shape: sphere
        radius: 0.05                # sphere, cylinder, capsule [m]
        xyz: [0.5, 0.2, 0.4]        # the same pose as two lists;
        rpy: [0, 0, 0]              # either key may be left out (zeros)
      - shape: cylinder             # cylinder and capsule: axis along local z,
        radius: 0.03                # ``length`` is the length of the straight
        length: 0.5                 # part [m] (a capsule adds two half-spheres)
      - shape: mesh
        file: meshes/shelf.stl      # relative to the scene file
        scale: 1.0                  # optional: one factor or [sx, sy, sz]

Roll, pitch and yaw are URDF fixed-axis angles: R = Rz(yaw) · Ry(pitch) · Rx(roll).
A missing pose means the identity. Bad files raise
:class:`~smm_pin.exceptions.SceneError` naming the bad value and what is valid.

Bounds (a scene describes a robot's cell, not the planet): positions within
±:data:`MAX_COORDINATE` (1 km) of the base, sizes, radii and lengths at most
:data:`MAX_COORDINATE`, angles within ±:data:`MAX_ANGLE`, mesh scale factors in
[:data:`MIN_SCALE`, :data:`MAX_SCALE`], at most :func:`max_obstacles` obstacles
(:data:`DEFAULT_MAX_OBSTACLES`, or the environment variable ``SMM_MAX_OBSTACLES``:
each obstacle costs every method a distance test per configuration, ≈ 10 ms per
obstacle per dh5 sweep here). The YAML is read strictly
(:mod:`smm_pin.collision.scene_yaml`): duplicate keys refused, ``5e-2`` a number,
nesting and alias use bounded.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..exceptions import SceneError
from .scene_yaml import MAX_DEPTH, scene_loader

if TYPE_CHECKING:
    import pinocchio as pin

__all__ = [
    "DEFAULT_MAX_OBSTACLES",
    "MAX_ANGLE",
    "MAX_COORDINATE",
    "MAX_OBSTACLES_ENV",
    "MAX_SCALE",
    "MIN_SCALE",
    "Obstacle",
    "SHAPES",
    "Scene",
    "load_scene",
    "max_obstacles",
    "scene_from_dict",
]

#: Obstacle shapes a scene file may use.
SHAPES = ("box", "sphere", "cylinder", "capsule", "mesh")
#: Largest |x|, |y|, |z| of a pose and largest size, radius or length [m].
MAX_COORDINATE = 1e3
#: Largest |roll|, |pitch|, |yaw| [rad].
MAX_ANGLE = 1e3
#: Mesh scale factors allowed (a mesh in µm to one in km units).
MIN_SCALE, MAX_SCALE = 1e-6, 1e3
#: Default most obstacles a scene may hold (override: ``SMM_MAX_OBSTACLES``).
DEFAULT_MAX_OBSTACLES = 1000
#: Environment variable overriding :data:`DEFAULT_MAX_OBSTACLES`.
MAX_OBSTACLES_ENV = "SMM_MAX_OBSTACLES"

_OBSTACLE_KEYS = {
    "name",
    "shape",
    "size",
    "radius",
    "length",
    "file",
    "scale",
    "pose",
    "xyz",
    "rpy",
}


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """Rz(yaw) · Ry(pitch) · Rx(roll), shape (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True, eq=False)
class Obstacle:
    """One obstacle fixed in the robot's base (universe) frame.

    Attributes:
        name: unique name (the geometry's name in the collision model).
        shape: one of :data:`SHAPES`.
        dimensions: box (x, y, z) full edge lengths; sphere (radius,); cylinder and
            capsule (radius, length); mesh (sx, sy, sz) scale factors [m].
        xyz_rpy: the pose as (x, y, z, roll, pitch, yaw) [m, rad].
        file: the mesh file (absolute path) for a mesh, else None.
    """

    name: str
    shape: str
    dimensions: tuple[float, ...]
    xyz_rpy: tuple[float, float, float, float, float, float] = (0.0,) * 6
    file: str | None = None

    @property
    def pose(self) -> NDArray[np.float64]:
        """Homogeneous transform base ← obstacle, shape (4, 4) [m]."""
        t = np.eye(4)
        t[:3, :3] = _rpy_matrix(*self.xyz_rpy[3:])
        t[:3, 3] = self.xyz_rpy[:3]
        return t

    def placement(self) -> pin.SE3:
        """The pose as a ``pinocchio.SE3``."""
        import pinocchio as pin

        t = self.pose
        return pin.SE3(t[:3, :3], t[:3, 3])

    def coal_geometry(self) -> object:
        """The obstacle's coal collision geometry (a mesh loaded with its scale).

        Raises:
            SceneError: a mesh file that assimp cannot read.
        """
        import coal

        if self.shape == "box":
            return coal.Box(*self.dimensions)
        if self.shape == "sphere":
            return coal.Sphere(self.dimensions[0])
        if self.shape == "cylinder":
            return coal.Cylinder(*self.dimensions)
        if self.shape == "capsule":
            return coal.Capsule(*self.dimensions)
        try:
            return coal.MeshLoader().load(self.file, np.array(self.dimensions, dtype=float))
        except (RuntimeError, ValueError) as err:
            raise SceneError(
                f"obstacle {self.name!r} mesh file", self.file, "a mesh assimp reads"
            ) from err

    def to_dict(self) -> dict:
        """The obstacle as a scene-file entry (JSON / YAML ready)."""
        d: dict = {"name": self.name, "shape": self.shape}
        if self.shape == "box":
            d["size"] = list(self.dimensions)
        elif self.shape == "sphere":
            d["radius"] = self.dimensions[0]
        elif self.shape in ("cylinder", "capsule"):
            d["radius"], d["length"] = self.dimensions
        else:
            d["file"] = self.file
            d["scale"] = list(self.dimensions)
        d["pose"] = list(self.xyz_rpy)
        return d


@dataclass(frozen=True)
class Scene:
    """A set of obstacles, and the file it came from.

    Attributes:
        obstacles: the obstacles, in file order.
        path: the scene file (absolute), or None for a scene built in code.
    """

    obstacles: tuple[Obstacle, ...] = field(default_factory=tuple)
    path: str | None = None

    def to_dict(self) -> dict:
        """``{"obstacles": [...]}``, the scene-file content (paths absolute)."""
        return {"obstacles": [o.to_dict() for o in self.obstacles]}


def _shown(value: object) -> object:
    """A value for a message: itself, or a bounded summary when large or nested.

    YAML aliases can make a small file hold an exponentially large structure.
    """
    if isinstance(value, (list, tuple, dict)) and (
        len(value) > 12 or any(isinstance(v, (list, tuple, dict)) for v in value)
    ):
        import reprlib

        short = reprlib.Repr()
        short.maxlevel, short.maxlist, short.maxdict = 2, 4, 4
        return f"{type(value).__name__} of {len(value)}: {short.repr(value)}"
    return value


def max_obstacles() -> int:
    """The most obstacles a scene may hold: ``SMM_MAX_OBSTACLES`` if set, else 1000.

    Raises:
        SceneError: ``SMM_MAX_OBSTACLES`` is not an integer ≥ 1.
    """
    text = os.environ.get(MAX_OBSTACLES_ENV, "").strip()
    if not text:
        return DEFAULT_MAX_OBSTACLES
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise SceneError(MAX_OBSTACLES_ENV, text, "an integer ≥ 1")
    return value


def _number(
    value: object,
    what: str,
    *,
    positive: bool = False,
    bound: float = MAX_COORDINATE,
    low: float | None = None,
) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    v = float(value) if ok else math.nan  # type: ignore[arg-type]
    lo = low if low is not None else (0.0 if positive else -bound)
    if (
        ok
        and math.isfinite(v)
        and (v > lo if low is None and positive else v >= lo)
        and (v <= bound)
    ):
        return v
    if low is not None:
        valid = f"a number in [{low:g}, {bound:g}]"
    elif positive:
        valid = f"a number > 0 and ≤ {bound:g}"
    else:
        valid = f"a number in [-{bound:g}, {bound:g}]"
    raise SceneError(what, _shown(value), valid)


def _numbers(
    value: object, count: int, what: str, *, positive: bool = False, **bounds: float
) -> tuple:
    if not isinstance(value, (list, tuple)) or len(value) != count:
        extra = " > 0" if positive else ""
        raise SceneError(what, _shown(value), f"a list of {count} finite numbers{extra}")
    return tuple(_number(v, what, positive=positive, **bounds) for v in value)


def _pose(entry: Mapping, where: str) -> tuple[float, ...]:
    if "pose" in entry:
        if "xyz" in entry or "rpy" in entry:
            raise SceneError(
                f"{where} pose", _shown(entry["pose"]), "either pose or xyz/rpy, not both"
            )
        pose = entry["pose"]
        if isinstance(pose, (list, tuple)) and len(pose) == 3:
            pose = [*pose, 0.0, 0.0, 0.0]
        what = f"{where} pose [x, y, z, roll, pitch, yaw]"
        if not isinstance(pose, (list, tuple)) or len(pose) != 6:
            raise SceneError(what, _shown(pose), "a list of 6 finite numbers")
        return _numbers(pose[:3], 3, what) + _numbers(pose[3:], 3, what, bound=MAX_ANGLE)
    xyz = _numbers(entry.get("xyz", [0.0, 0.0, 0.0]), 3, f"{where} xyz [x, y, z]")
    rpy = _numbers(
        entry.get("rpy", [0.0, 0.0, 0.0]), 3, f"{where} rpy [roll, pitch, yaw]", bound=MAX_ANGLE
    )
    return xyz + rpy


def _dimensions(entry: Mapping, shape: str, where: str, base: Path | None) -> tuple:
    def need(key: str, valid: str) -> object:
        if key not in entry:
            raise SceneError(f"{where} ({shape})", f"no '{key}'", valid)
        return entry[key]

    if shape == "box":
        size = need("size", "size: [x, y, z] full edge lengths > 0 [m]")
        return _numbers(size, 3, f"{where} size", positive=True), None
    if shape == "sphere":
        return (_number(need("radius", "radius > 0 [m]"), f"{where} radius", positive=True),), None
    if shape in ("cylinder", "capsule"):
        radius = _number(need("radius", "radius > 0 [m]"), f"{where} radius", positive=True)
        length = _number(need("length", "length > 0 [m]"), f"{where} length", positive=True)
        return (radius, length), None
    file = need("file", "file: the path of a mesh file (STL, OBJ, DAE)")
    if not isinstance(file, str) or not file.strip():
        raise SceneError(f"{where} file", _shown(file), "the path of a mesh file (STL, OBJ, DAE)")
    path = Path(file).expanduser()
    if not path.is_absolute() and base is not None:
        path = base / path
    if not path.is_file():
        raise SceneError(f"{where} mesh file", str(path), "an existing mesh file")
    scale = entry.get("scale", 1.0)
    bounds = {"low": MIN_SCALE, "bound": MAX_SCALE}
    if isinstance(scale, (list, tuple)):
        dims = _numbers(scale, 3, f"{where} scale", **bounds)
    else:
        dims = (_number(scale, f"{where} scale", **bounds),) * 3
    return dims, str(path.resolve())


def _obstacle(entry: object, index: int, base: Path | None) -> Obstacle:
    where = f"obstacle {index}"
    if not isinstance(entry, Mapping):
        raise SceneError(where, _shown(entry), "a mapping with shape, its size and a pose")
    name = entry.get("name", None)
    if name is not None:
        if not isinstance(name, str) or not name.strip():
            raise SceneError(f"{where} name", _shown(name), "a non-empty string")
        where = f"obstacle {name!r}"
    unknown = sorted(set(map(str, entry)) - _OBSTACLE_KEYS)
    if unknown:
        raise SceneError(f"{where} key", unknown[0], f"one of {', '.join(sorted(_OBSTACLE_KEYS))}")
    shape = entry.get("shape")
    if shape not in SHAPES:
        raise SceneError(f"{where} shape", _shown(shape), f"one of {', '.join(SHAPES)}")
    dims, file = _dimensions(entry, shape, where, base)
    return Obstacle(
        name=name if name is not None else f"{shape}{index}",
        shape=shape,
        dimensions=dims,
        xyz_rpy=_pose(entry, where),  # type: ignore[arg-type]
        file=file,
    )


def scene_from_dict(data: object, *, path: str | None = None, base: Path | None = None) -> Scene:
    """Build a scene from its mapping (the parsed YAML).

    Args:
        data: ``{"obstacles": [...]}`` as described in the module docstring.
        path: the file the mapping came from, recorded in the scene.
        base: folder that relative mesh paths are resolved against (the scene
            file's folder; the current folder when None).

    Returns:
        The scene.

    Raises:
        SceneError: a mapping that is not a valid scene.
    """
    where = path or "scene"
    if not isinstance(data, Mapping):
        raise SceneError(f"{where} content", type(data).__name__, "a mapping with 'obstacles:'")
    if set(map(str, data)) - {"obstacles"}:
        extra = sorted(set(map(str, data)) - {"obstacles"})[0]
        raise SceneError(f"{where} key", extra, "obstacles")
    entries = data.get("obstacles", [])
    if entries is None:
        entries = []
    if not isinstance(entries, Sequence) or isinstance(entries, str):
        raise SceneError(f"{where} obstacles", _shown(entries), "a list of obstacles")
    most = max_obstacles()
    if len(entries) > most:  # before any obstacle is built
        raise SceneError(
            f"{where} obstacles",
            f"{len(entries):,} obstacles",
            f"at most {most:,} (each costs every method a distance test per configuration; "
            f"raise it with {MAX_OBSTACLES_ENV}=N)",
        )
    obstacles = tuple(_obstacle(e, i, base) for i, e in enumerate(entries))
    names = [o.name for o in obstacles]
    seen: set[str] = set()
    dup = sorted({n for n in names if n in seen or seen.add(n)})  # type: ignore[func-returns-value]
    if dup:
        raise SceneError(f"{where} obstacle name", dup[0], "names unique within the scene")
    return Scene(obstacles=obstacles, path=path)


def load_scene(path: str | Path | Scene) -> Scene:
    """Read a scene file (YAML).

    Args:
        path: the ``.yaml`` file, or a :class:`Scene` (returned as is).

    Returns:
        The scene, with ``path`` the file's absolute path.

    Raises:
        SceneError: a missing or unreadable file, a file that is not YAML, or
            content that is not a valid scene (unknown shape, missing size,
            bad pose, missing mesh file, …).
    """
    if isinstance(path, Scene):
        return path
    import yaml  # PyYAML: only when a scene is read

    p = Path(path).expanduser()
    if not p.is_file():
        raise SceneError("scene file", str(path), "an existing YAML file")
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError("scene file", str(path), f"a readable text file ({err})") from err
    try:
        data = yaml.load(text, Loader=scene_loader())
    except RecursionError as err:  # a node shape compose_node does not count
        valid = f"YAML nested at most {MAX_DEPTH} levels deep"
        raise SceneError("scene file", str(path), valid) from err
    except yaml.YAMLError as err:
        first = str(err).strip().splitlines()[0]
        raise SceneError("scene file", str(path), f"YAML ({first})") from err
    resolved = p.resolve()
    return scene_from_dict(data, path=str(resolved), base=resolved.parent)
