"""The collision model of a robot in a scene: is a configuration free, how close is it.

:class:`CollisionModel` wraps a Pinocchio ``GeometryModel`` — the robot's
collision geometry from the URDF's ``<collision>`` elements plus the scene's
obstacles fixed to the universe (base) frame — and the pairs it checks
(:mod:`smm_pin.collision.pairs` says which and why). Checks use coal (installed
with ``pin``), after a NumPy pass over a block of configurations:

1. every joint's placement, batched (:class:`~smm_pin.collision.kinematics.JointPlacements`);
2. every checked pair's bounding-capsule distance
   (:mod:`smm_pin.collision.bounds`), a lower bound of the true distance;
3. a pair whose bound exceeds ``clearance`` (plus 1e-6 m for rounding) is free
   without coal; sphere and capsule pairs are decided exactly in NumPy; only the
   remaining pairs are checked by coal, closest bound first.

Pruning never changes a verdict: it only skips pairs that are provably apart.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter, SceneError
from .bounds import bounding_capsule, segment_distance
from .kinematics import JointPlacements
from .pairs import read_srdf, select_pairs
from .scene import Obstacle, Scene, load_scene, scene_from_dict

__all__ = ["CollisionModel"]

_MARGIN = 1e-6  # [m] a bound this close to the clearance goes to coal (rounding)
_BLOCK = 4096  # configurations per NumPy block


def _coal_geometry(ob: Obstacle) -> object:
    import coal

    if ob.shape == "box":
        return coal.Box(*ob.dimensions)
    if ob.shape == "sphere":
        return coal.Sphere(ob.dimensions[0])
    if ob.shape == "cylinder":
        return coal.Cylinder(*ob.dimensions)
    if ob.shape == "capsule":
        return coal.Capsule(*ob.dimensions)
    try:
        mesh = coal.MeshLoader().load(ob.file, np.array(ob.dimensions, dtype=float))
    except (RuntimeError, ValueError) as err:
        raise SceneError(f"obstacle {ob.name!r} mesh file", ob.file, "a mesh assimp reads") from err
    return mesh


def _shape_name(geometry: object) -> str:
    name = type(geometry).__name__
    return "mesh" if name.startswith("BVHModel") else name.lower()


class CollisionModel:
    """Self-collision and obstacle checks of one robot.

    Build it with :meth:`from_robot` (or ``load_robot(..., collisions=True)``).

    Attributes:
        robot: the robot.
        geometry_model: the Pinocchio ``GeometryModel`` (robot geometry, then the
            obstacles), with the checked pairs as its collision pairs.
        scene: the scene (None when there are no obstacles).
        srdf: the SRDF file the user gave, or None.
        srdf_used: the SRDF that disabled pairs (the user's or the robot's own), or None.
        self_collision: robot–robot pairs are checked.
        clearance: distance [m] at or below which a pair counts as in contact.
        pair_names: geometry names of the checked pairs, ``((a, b), ...)``.
        disabled_pairs: ``((a, b, reason), ...)`` of pairs not checked.
    """

    def __init__(
        self,
        robot: object,
        geometry_model: object,
        checked: Sequence[tuple[int, int]],
        disabled: Sequence[tuple[int, int, str]],
        *,
        scene: Scene | None,
        srdf: str | None,
        srdf_used: str | None,
        self_collision: bool,
        clearance: float,
    ) -> None:
        self.robot = robot
        self.geometry_model = geometry_model
        self.scene = scene
        self.srdf = srdf
        self.srdf_used = srdf_used
        self.self_collision = self_collision
        self.clearance = clearance
        objs = geometry_model.geometryObjects  # type: ignore[attr-defined]
        self.pair_names = tuple((objs[i].name, objs[j].name) for i, j in checked)
        self.disabled_pairs = tuple((objs[i].name, objs[j].name, r) for i, j, r in disabled)
        self._pairs = np.array(checked, dtype=np.int64).reshape(-1, 2)
        self._kin = JointPlacements(robot.model)  # type: ignore[attr-defined]
        self._nq = int(robot.model.nq)  # type: ignore[attr-defined]
        self._geometry = [o.geometry for o in objs]
        self._joint = np.array([int(o.parentJoint) for o in objs], dtype=np.int64)
        self._rot = np.array([np.array(o.placement.rotation) for o in objs]).reshape(-1, 3, 3)
        self._pos = np.array([np.array(o.placement.translation) for o in objs]).reshape(-1, 3)
        caps = [bounding_capsule(o.geometry) for o in objs]
        # capsule end points in the parent joint frame: placement · local point
        placed = list(zip(self._rot, self._pos, caps, strict=True))
        self._cap_a = np.array([r @ c.a + t for r, t, c in placed]).reshape(-1, 3)
        self._cap_b = np.array([r @ c.b + t for r, t, c in placed]).reshape(-1, 3)
        radius = np.array([c.radius for c in caps], dtype=float)
        exact = np.array([c.exact for c in caps], dtype=bool)
        ia, ib = self._pairs[:, 0], self._pairs[:, 1]
        self._pair_radius = radius[ia] + radius[ib]
        self._pair_exact = exact[ia] & exact[ib]

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_robot(
        cls,
        robot: object,
        *,
        scene: str | Path | Scene | None = None,
        srdf: str | Path | None = None,
        self_collision: bool = True,
        clearance: float = 0.0,
    ) -> CollisionModel:
        """Build the collision model of a robot, optionally in a scene.

        Self-collision pairs are all robot–robot pairs minus the SRDF's disabled
        pairs when there is an SRDF (``srdf``, else the robot's own, e.g. the
        Panda's); without any SRDF, adjacent links (parent and child in the
        kinematic tree) are left out. Geometries fixed to the same joint (links
        joined by fixed or locked joints; the base and the obstacles) are never
        checked against each other. Robot–obstacle pairs are always checked.

        Args:
            robot: the :class:`~smm_pin.robot.Robot`.
            scene: a scene file (YAML), a :class:`~smm_pin.collision.scene.Scene`, or None.
            srdf: an SRDF file whose disabled pairs replace the robot's own.
            self_collision: check robot–robot pairs (False: obstacles only).
            clearance: margin [m] ≥ 0; a pair closer than this counts as in contact.

        Returns:
            The collision model.

        Raises:
            InvalidParameter: a bad clearance, self_collision or SRDF.
            SceneError: a bad scene, or an obstacle named like a robot geometry.
        """
        import pinocchio as pin

        if not isinstance(self_collision, bool):
            raise InvalidParameter("self_collision", self_collision, "True or False")
        if (
            isinstance(clearance, bool)
            or not isinstance(clearance, (int, float))
            or not math.isfinite(clearance)
            or clearance < 0
        ):
            raise InvalidParameter("clearance", clearance, "a finite distance ≥ 0 [m]")
        scene_obj = None if scene is None else load_scene(scene)
        gm = pin.buildGeomFromUrdfString(
            robot.model,  # type: ignore[attr-defined]
            robot.urdf,  # type: ignore[attr-defined]
            pin.COLLISION,
            package_dirs=list(robot.package_dirs),  # type: ignore[attr-defined]
        )
        names = {o.name for o in gm.geometryObjects}
        is_obstacle = [False] * gm.ngeoms
        for ob in scene_obj.obstacles if scene_obj else ():
            if ob.name in names:
                raise SceneError("obstacle name", ob.name, "a name no robot geometry has")
            gm.addGeometryObject(
                pin.GeometryObject(ob.name, 0, 0, ob.placement(), _coal_geometry(ob))
            )
            is_obstacle.append(True)
        srdf_user = None if srdf is None else str(Path(srdf).expanduser().resolve())
        srdf_used = srdf_user or getattr(robot, "srdf", None)
        disabled_links = read_srdf(srdf_used) if srdf_used else None
        frames = robot.model.frames  # type: ignore[attr-defined]
        objs = gm.geometryObjects
        links = [
            o.name if ob else frames[o.parentFrame].name
            for o, ob in zip(objs, is_obstacle, strict=True)
        ]
        checked, disabled = select_pairs(
            [int(o.parentJoint) for o in objs],
            links,
            is_obstacle,
            [int(p) for p in robot.model.parents],  # type: ignore[attr-defined]
            self_collision=self_collision,
            srdf=disabled_links,
        )
        for i, j in checked:
            gm.addCollisionPair(pin.CollisionPair(i, j))
        return cls(
            robot,
            gm,
            checked,
            disabled,
            scene=scene_obj,
            srdf=srdf_user,
            srdf_used=srdf_used,
            self_collision=self_collision,
            clearance=float(clearance),
        )

    @classmethod
    def from_dict(cls, robot: object, data: dict) -> CollisionModel:
        """Rebuild a model from :meth:`to_dict` (a result file's ``info["collisions"]``).

        Args:
            robot: the robot (loaded without collisions).
            data: the dictionary; inline ``obstacles`` win over the ``scene`` path.

        Returns:
            The same collision model.
        """
        if not isinstance(data, dict):
            raise InvalidParameter("collisions", data, "a dictionary from CollisionModel.to_dict")
        scene: str | Scene | None = data.get("scene")
        if data.get("obstacles") is not None:
            scene = scene_from_dict({"obstacles": data["obstacles"]}, path=data.get("scene"))
        return cls.from_robot(
            robot,
            scene=scene,
            srdf=data.get("srdf"),
            self_collision=bool(data.get("self_collision", True)),
            clearance=float(data.get("clearance", 0.0)),
        )

    # -- queries ------------------------------------------------------------------
    def _block(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        arr = np.asarray(q, dtype=float)
        single = arr.ndim == 1
        arr = np.atleast_2d(arr)
        if arr.ndim != 2 or arr.shape[1] != self._nq:
            raise InvalidParameter(
                "configuration shape", np.shape(q), f"({self._nq},) or (M, {self._nq})"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidParameter("configuration", "non-finite values", "finite joint values")
        return arr, single

    def _bounds(self, q: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
        """Joint placements and pair lower bounds (B, P) [m] of a block."""
        rot, pos = self._kin(q)
        j = self._joint
        a = np.einsum("bgij,gj->bgi", rot[:, j], self._cap_a) + pos[:, j]
        b = np.einsum("bgij,gj->bgi", rot[:, j], self._cap_b) + pos[:, j]
        ia, ib = self._pairs[:, 0], self._pairs[:, 1]
        lb = segment_distance(a[:, ia], b[:, ia], a[:, ib], b[:, ib]) - self._pair_radius
        return rot, pos, lb

    def _transform(self, rot: NDArray, pos: NDArray, row: int, g: int) -> object:
        import coal

        rj = rot[row, self._joint[g]]
        return coal.Transform3s(rj @ self._rot[g], rj @ self._pos[g] + pos[row, self._joint[g]])

    def is_free(self, q: ArrayLike) -> bool | NDArray[np.bool_]:
        """True where no checked pair is within ``clearance``.

        Args:
            q: a configuration (n,) or configurations (M, n) [rad / m].

        Returns:
            A bool for one configuration, else shape (M,).
        """
        arr, single = self._block(q)
        out = np.ones(len(arr), dtype=bool)
        if len(self._pairs):
            for start in range(0, len(arr), _BLOCK):
                out[start : start + _BLOCK] = self._free_block(arr[start : start + _BLOCK])
        return bool(out[0]) if single else out

    def _free_block(self, q: NDArray[np.float64]) -> NDArray[np.bool_]:
        import coal

        rot, pos, lb = self._bounds(q)
        exact = self._pair_exact
        free = ~np.any((lb <= self.clearance) & exact, axis=1)
        undecided = (lb <= self.clearance + _MARGIN) & ~exact
        request = coal.CollisionRequest()
        request.security_margin = self.clearance
        for row in np.flatnonzero(free & np.any(undecided, axis=1)):
            ks = np.flatnonzero(undecided[row])
            for k in ks[np.argsort(lb[row, ks])]:
                ga, gb = self._pairs[k]
                result = coal.CollisionResult()
                coal.collide(
                    self._geometry[ga],
                    self._transform(rot, pos, row, ga),
                    self._geometry[gb],
                    self._transform(rot, pos, row, gb),
                    request,
                    result,
                )
                if result.isCollision():
                    free[row] = False
                    break
        return free

    def distance(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Smallest distance over the checked pairs, and which pair.

        Args:
            q: a configuration (n,) or configurations (M, n) [rad / m].

        Returns:
            ``(distance, pair)``: distances [m] (≤ 0 in contact; coal's signed
            distance) and indices into :attr:`pair_names`, shape (M,) or 0-d for
            one configuration; ``inf`` and −1 when no pair is checked.
        """
        arr, single = self._block(q)
        dist = np.full(len(arr), np.inf)
        pair = np.full(len(arr), -1, dtype=np.int64)
        if len(self._pairs):
            for start in range(0, len(arr), _BLOCK):
                sl = slice(start, start + _BLOCK)
                dist[sl], pair[sl] = self._distance_block(arr[sl])
        if single:
            return dist[0].copy(), pair[0].copy()
        return dist, pair

    def _distance_block(self, q: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        import coal

        rot, pos, lb = self._bounds(q)
        exact = self._pair_exact
        masked = np.where(exact, lb, np.inf)
        pair = np.argmin(masked, axis=1)
        best = masked[np.arange(len(q)), pair]
        pair = np.where(np.isfinite(best), pair, -1)
        need = ~exact & (lb < best[:, None])
        request = coal.DistanceRequest()
        for row in np.flatnonzero(np.any(need, axis=1)):
            ks = np.flatnonzero(need[row])
            for k in ks[np.argsort(lb[row, ks])]:
                if lb[row, k] >= best[row]:
                    break
                ga, gb = self._pairs[k]
                d = coal.distance(
                    self._geometry[ga],
                    self._transform(rot, pos, row, ga),
                    self._geometry[gb],
                    self._transform(rot, pos, row, gb),
                    request,
                    coal.DistanceResult(),
                )
                if d < best[row]:
                    best[row], pair[row] = d, k
        return best, pair

    # -- records ------------------------------------------------------------------
    def to_dict(self) -> dict:
        """JSON-ready settings that rebuild this model with :meth:`from_dict`."""
        return {
            "scene": None if self.scene is None else self.scene.path,
            "obstacles": None if self.scene is None else self.scene.to_dict()["obstacles"],
            "srdf": self.srdf,
            "self_collision": self.self_collision,
            "clearance": self.clearance,
        }

    def describe(self) -> dict:
        """Geometry, checked pairs and disabled pairs with reasons, for ``smm info``."""
        gm = self.geometry_model
        frames = self.robot.model.frames  # type: ignore[attr-defined]
        obstacles = {o.name for o in self.scene.obstacles} if self.scene else set()
        geometries = []
        for o in gm.geometryObjects:  # type: ignore[attr-defined]
            geometries.append(
                {
                    "name": o.name,
                    "shape": _shape_name(o.geometry),
                    "attached_to": "scene" if o.name in obstacles else frames[o.parentFrame].name,
                }
            )
        return {
            "self_collision": self.self_collision,
            "clearance": self.clearance,
            "scene": None if self.scene is None else self.scene.path,
            "srdf": self.srdf_used,
            "geometries": geometries,
            "pairs_checked": [list(p) for p in self.pair_names],
            "pairs_disabled": [list(p) for p in self.disabled_pairs],
        }

    def __repr__(self) -> str:
        n_obs = len(self.scene.obstacles) if self.scene else 0
        return (
            f"CollisionModel({self.robot!r}, pairs={len(self.pair_names)}, obstacles={n_obs}, "
            f"clearance={self.clearance:g})"
        )
