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
   without coal (:mod:`~smm_pin.collision.prune`); sphere, capsule and
   sphere–cylinder pairs are decided exactly in NumPy; only the remaining pairs
   are checked by coal, closest bound first (:mod:`~smm_pin.collision.exact`).

Pruning never changes a verdict: it only skips pairs that are provably apart
(or, by an inner bound more than 1e-6 m below the clearance, provably in
contact). A configuration is free exactly when :meth:`CollisionModel.distance`
exceeds the clearance: both read the same numbers. :meth:`CollisionModel.check`
gives the verdict and the distance of the free configurations from one pass.
Up to :data:`~smm_pin.collision.direct.DIRECT_MAX` configurations skip the NumPy
pass (its cost per call dominates): :mod:`~smm_pin.collision.direct`, same rule.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter, SceneError
from ..kinematics.geometry import build_geometry
from .direct import DIRECT_MAX, DirectPairs
from .exact import CoalPairs
from .kinematics import JointPlacements
from .pairs import read_srdf, select_pairs
from .prune import PairBounds
from .scene import Scene, load_scene, scene_from_dict

__all__ = ["CollisionModel"]

_MARGIN = 1e-6  # [m] a bound this close to the clearance goes to coal (rounding)
_BLOCK = 4096  # configurations per NumPy block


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
        self._bounds = PairBounds(objs, self._pairs, self._kin)
        self._coal = CoalPairs(objs, self._pairs, self._bounds)
        self._direct = DirectPairs(robot, geometry_model, self._pairs, self._coal.mesh_pair)
        self._inexact = np.flatnonzero(~self._bounds.exact)  # bounds, then coal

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
            robot: the :class:`~smm_pin.kinematics.robot.Robot`.
            scene: a scene file (YAML), a :class:`~smm_pin.collision.scene.Scene`, or None.
            srdf: an SRDF file whose disabled pairs replace the robot's own.
            self_collision: check robot–robot pairs (False: obstacles only).
            clearance: margin [m] ≥ 0; a pair closer than this counts as in contact.

        Returns:
            The collision model.

        Raises:
            InvalidParameter: a bad clearance, self_collision or SRDF.
            SceneError: a bad scene, or an obstacle named like a robot geometry.
            MalformedUrdf: a collision mesh that is missing or cannot be read.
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
        gm = build_geometry(robot, "collision")  # type: ignore[arg-type]
        names = {o.name for o in gm.geometryObjects}
        is_obstacle = [False] * gm.ngeoms
        for ob in scene_obj.obstacles if scene_obj else ():
            if ob.name in names:
                raise SceneError("obstacle name", ob.name, "a name no robot geometry has")
            gm.addGeometryObject(
                pin.GeometryObject(ob.name, 0, 0, ob.placement(), ob.coal_geometry())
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

    def is_free(self, q: ArrayLike) -> bool | NDArray[np.bool_]:
        """True where no checked pair is within ``clearance``.

        The verdict is ``distance(q) > clearance`` (the same numbers decide both:
        NumPy's exact distances for sphere, capsule and sphere–cylinder pairs, coal's
        distance for the rest), found with fewer coal calls; the only shortcut, an
        inner-capsule distance ≤ clearance − 1e-6 m taken as contact without coal,
        agrees unless coal's distance is off by more than 1e-6 m. Up to
        :data:`~smm_pin.collision.direct.DIRECT_MAX` configurations are checked
        directly (:mod:`~smm_pin.collision.direct`: coal's distance for every pair
        its capsule bounds leave open; on exact pairs it equals NumPy's to rounding).

        Args:
            q: a configuration (n,) or configurations (M, n) [rad / m].

        Returns:
            A bool for one configuration, else shape (M,).
        """
        arr, single = self._block(q)
        out = np.ones(len(arr), dtype=bool)
        if len(self._pairs) and len(arr) <= DIRECT_MAX:  # a few: direct (direct.py)
            out[:] = [self._direct.free(c, self.clearance) for c in arr]
        elif len(self._pairs):
            for start in range(0, len(arr), _BLOCK):
                out[start : start + _BLOCK] = self._free_block(*self._prepare(arr[start:][:_BLOCK]))
        return bool(out[0]) if single else out

    def check(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]]:
        """:meth:`is_free` and the :meth:`distance` of the free configurations, in one pass.

        The kinematics and the NumPy distances are computed once for both (what the
        sweep needs: drop the colliding solutions, record the clearance of the rest).

        Args:
            q: configurations (M, n) [rad / m].

        Returns:
            ``(free, distance, pair)``: ``free`` (M,) as :meth:`is_free`; ``distance``
            [m] and ``pair`` (F,) as :meth:`distance` at ``q[free]`` (F of them, in order).
        """
        arr, _ = self._block(q)
        free = np.ones(len(arr), dtype=bool)
        dist, pair = [np.full(0, np.inf)], [np.full(0, -1, dtype=np.int64)]
        for start in range(0, len(arr), _BLOCK):
            block = arr[start:][:_BLOCK]
            if not len(self._pairs):
                dist.append(np.full(len(block), np.inf))
                pair.append(np.full(len(block), -1, dtype=np.int64))
                continue
            prepared = self._prepare(block)
            ok = self._free_block(*prepared)
            free[start : start + len(block)] = ok
            cols, pos, pts, exact = prepared
            if not ok.all():  # only the free rows (coal needs the frames of inexact pairs)
                if len(self._inexact):
                    cols, pos = cols[..., ok], pos[..., ok]
                    pts = {k: v[..., ok] for k, v in pts.items()}
                exact = (exact[0][ok], exact[1][ok])
            d, k = self._distance_block(cols, pos, pts, exact)
            dist.append(d)
            pair.append(k)
        return free, np.concatenate(dist), np.concatenate(pair)

    def _prepare(self, q: NDArray[np.float64]) -> tuple[NDArray, NDArray, dict, tuple]:
        """Joint frames, capsule end points and the closest exact pair of a block."""
        cols, pos = self._kin.soa(np.ascontiguousarray(q.T))
        pts = self._bounds.points(cols, pos, inner=len(self._inexact) > 0)
        return cols, pos, pts, self._bounds.nearest_exact(pts)

    def _free_block(self, cols: NDArray, pos: NDArray, pts: dict, exact: tuple) -> NDArray:
        """Free flags of a block: the exact pairs, then bounds and coal for the rest."""
        free = exact[0] > self.clearance
        if not len(self._inexact):
            return free
        pk, row = self._bounds.near(pts, self.clearance + _MARGIN, self._inexact)
        keep = free[row]
        pk, row = pk[keep], row[keep]
        if not len(pk):
            return free
        lower, upper = self._bounds.bracket(pts, pk, row, self.clearance + _MARGIN)
        # an upper bound at or below the clearance decides contact without coal, unless
        # within the margin of it (there coal's own number decides, as in distance)
        contact = upper <= self.clearance - _MARGIN
        free[row[contact]] = False
        todo = ~contact & (lower <= self.clearance + _MARGIN) & free[row]
        if np.any(todo):
            args = (pk[todo], row[todo], lower[todo], free, self.clearance)
            self._coal.mark_collisions(cols, pos, *args)
        return free

    def bounds(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """NumPy lower and upper bounds of every checked pair's distance (no coal).

        Args:
            q: configurations (M, n) [rad / m].

        Returns:
            ``(lower, upper)``, each (M, P) [m]; ``upper`` is inf where a geometry
            has no inner bound (meshes).
        """
        arr, _ = self._block(q)
        cols, pos = self._kin.soa(np.ascontiguousarray(arr.T))
        p = len(self._pairs)
        pk, row = np.repeat(np.arange(p), len(arr)), np.tile(np.arange(len(arr)), p)
        lower, upper = self._bounds.bracket(self._bounds.points(cols, pos), pk, row)
        return lower.reshape(p, -1).T, upper.reshape(p, -1).T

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
        if len(self._pairs) and len(arr) <= DIRECT_MAX:  # a few: direct (direct.py)
            for i, c in enumerate(arr):
                dist[i], pair[i] = self._direct.nearest(c)
        elif len(self._pairs):
            for start in range(0, len(arr), _BLOCK):
                sl = slice(start, start + _BLOCK)
                dist[sl], pair[sl] = self._distance_block(*self._prepare(arr[sl]))
        if single:
            return dist[0].copy(), pair[0].copy()
        return dist, pair

    def _distance_block(
        self, cols: NDArray, pos: NDArray, pts: dict, exact: tuple
    ) -> tuple[NDArray, NDArray]:
        best, pair = exact[0].copy(), exact[1].copy()
        b = len(best)
        if not len(self._inexact) or not b:
            return best, pair
        p = len(self._pairs)
        kk = self._inexact
        pk, row = np.repeat(kk, b), np.tile(np.arange(b), len(kk))
        lower = np.full((p, b), np.inf)
        lo, up = self._bounds.bracket(pts, pk, row)
        lower[kk] = lo.reshape(len(kk), b)
        # the closest pair has lower ≤ min upper: only those can beat `best`
        bound = np.minimum(best, up.reshape(len(kk), b).min(axis=0))
        need = lower <= bound + _MARGIN  # the margin covers lower ≈ upper rounding
        kk, rr = np.nonzero(need)
        self._coal.nearest(cols, pos, kk, rr, lower, best, pair)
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
