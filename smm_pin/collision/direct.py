"""The direct check of a few configurations: Pinocchio placements, then coal pair by pair.

The NumPy pass of :class:`~smm_pin.collision.model.CollisionModel` (batched
joint frames, capsule and box bounds, :mod:`~smm_pin.collision.prune`) costs
a few milliseconds per call whatever the number of configurations, so it pays
only for a block. For one configuration, or a handful (the atlas checks its
chart candidates one at a time and its collision boundaries eight at a time),
:class:`DirectPairs` does less:

1. Pinocchio's ``updateGeometryPlacements`` (C++) places every geometry;
2. a pair whose bounding capsules
   (:func:`~smm_pin.collision.bounds.bounding_capsule`) are farther apart than
   the clearance (plus 1e-6 m) is provably free — against a box fixed in the
   world the other capsule is measured against the box itself
   (:func:`~smm_pin.collision.bounds.segment_box_distance`), one vectorised
   call per configuration for all pairs;
3. every other pair goes to coal with the same rule as the batched path
   (:class:`~smm_pin.collision.exact.CoalPairs`): in contact when coal's
   distance is ≤ the clearance; on mesh–mesh pairs coal's collision test (with
   the clearance plus :data:`~smm_pin.collision.exact.SCREEN_MARGIN`) screens
   first. So the verdicts are the same.

:meth:`DirectPairs.nearest` takes coal's distance of the pairs in order of
their capsule lower bound, skipping a pair once its bound cannot beat the best.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..kinematics.pin_data import new_data
from .bounds import bounding_capsule, segment_box_distance, segment_distance
from .exact import SCREEN_MARGIN

__all__ = ["DIRECT_MAX", "DirectPairs"]

#: Configurations up to which a query is checked directly (not by the NumPy pass).
#: ``benchmarks/bench_collision_direct.py --repeat 5`` (Panda with the table, 60 pairs,
#: 2-core Xeon VM, random in-limit configurations), median ms per configuration,
#: is_free direct / NumPy pass: 0.52 / 2.9 (M = 1), 0.37 / 0.85 (8), 0.36 / 0.56 (16),
#: 0.36 / 0.35 (32); distance: 0.93 / 13.1 (1), 0.96 / 1.48 (16), 1.04 / 1.06 (32).
DIRECT_MAX = 16

_MARGIN = 1e-6  # [m], as the batched path: a bound this close to the clearance goes to coal


class DirectPairs:
    """Collision and distance queries of one configuration at a time.

    Args:
        robot: the :class:`~smm_pin.kinematics.robot.Robot` (its Pinocchio model).
        geometry_model: the Pinocchio ``GeometryModel`` of the collision model.
        pairs: checked pairs, index array (P, 2).
        mesh_pair: per pair, True when both geometries are meshes (P,).
    """

    def __init__(self, robot, geometry_model, pairs: NDArray[np.int64], mesh_pair) -> None:
        import coal
        import pinocchio as pin

        self._pin = pin
        self._model = robot.model
        self._data = new_data(robot.model)
        self._gm = geometry_model
        self._gd = pin.GeometryData(geometry_model)
        objs = geometry_model.geometryObjects
        self.pairs = pairs
        self.mesh_pair = np.asarray(mesh_pair, dtype=bool)
        self._geometry = [o.geometry for o in objs]
        caps = [bounding_capsule(o.geometry) for o in objs]
        self._cap_a = np.array([c.a for c in caps], dtype=float).reshape(-1, 3)  # geometry frame
        self._cap_b = np.array([c.b for c in caps], dtype=float).reshape(-1, 3)
        self._radius = np.array([c.radius for c in caps], dtype=float)
        fixed_box = [isinstance(o.geometry, coal.Box) and int(o.parentJoint) == 0 for o in objs]
        ia, ib = pairs[:, 0], pairs[:, 1]
        box = np.array(fixed_box, dtype=bool)
        self._box_side = np.where(box[ib], 1, np.where(box[ia], 0, -1))
        self._box_side[box[ia] & box[ib]] = -1
        self._half = np.array(
            [
                np.asarray(o.geometry.halfSide) if b else np.zeros(3)
                for o, b in zip(objs, box, strict=True)
            ]
        ).reshape(-1, 3)
        self._collide = coal.CollisionRequest()  # the default request, as CoalPairs
        self._distance = coal.DistanceRequest()

    def _place(self, q: NDArray[np.float64]) -> tuple[list, NDArray[np.float64]]:
        """Placements of every geometry at q (n,), and each pair's lower bound (P,) [m].

        The bound is the signed distance of the pair's bounding capsules (a lower
        bound of coal's signed distance, in contact too: separating the capsules
        separates what they hold); against a box fixed in the world, the larger of
        that and the capsule segment's exact distance to the box less its radius
        when positive (the capsule is then outside the box).
        """
        pin = self._pin
        pin.updateGeometryPlacements(self._model, self._data, self._gm, self._gd, q)
        placements = list(self._gd.oMg)
        rot = np.array([m.rotation for m in placements])
        pos = np.array([m.translation for m in placements])
        a = np.einsum("gij,gj->gi", rot, self._cap_a) + pos  # (G, 3) world
        b = np.einsum("gij,gj->gi", rot, self._cap_b) + pos
        ia, ib = self.pairs[:, 0], self.pairs[:, 1]
        gap = segment_distance(a[ia].T, b[ia].T, a[ib].T, b[ib].T)
        lower = gap - self._radius[ia] - self._radius[ib]
        k = np.flatnonzero(self._box_side >= 0)
        if len(k):  # world boxes: the other capsule against the box itself, in its frame
            bx = self.pairs[k, self._box_side[k]]
            g = self.pairs[k, 1 - self._box_side[k]]
            rt = np.transpose(rot[bx], (0, 2, 1))
            la = np.einsum("kij,kj->ik", rt, a[g] - pos[bx])
            lb = np.einsum("kij,kj->ik", rt, b[g] - pos[bx])
            d = segment_box_distance(la, lb, self._half[bx].T) - self._radius[g]
            lower[k] = np.where(d > 0.0, np.maximum(lower[k], d), lower[k])
        return placements, lower

    def _args(self, placements: list, k: int) -> tuple:
        import coal

        a, b = int(self.pairs[k, 0]), int(self.pairs[k, 1])
        ta = coal.Transform3s(placements[a].rotation, placements[a].translation)
        tb = coal.Transform3s(placements[b].rotation, placements[b].translation)
        return self._geometry[a], ta, self._geometry[b], tb

    def free(self, q: NDArray[np.float64], clearance: float) -> bool:
        """True when no checked pair is within ``clearance`` [m] at q (n,)."""
        import coal

        placements, lower = self._place(q)
        self._collide.security_margin = clearance + SCREEN_MARGIN
        near = np.flatnonzero(lower <= clearance + _MARGIN)
        for k in near[np.argsort(lower[near], kind="stable")]:  # closest bound first
            args = self._args(placements, int(k))
            if self.mesh_pair[k]:  # triangles: collide screens (stops early), distance decides
                result = coal.CollisionResult()
                coal.collide(*args, self._collide, result)
                if not result.isCollision():
                    continue
            if coal.distance(*args, self._distance, coal.DistanceResult()) <= clearance:
                return False
        return True

    def nearest(self, q: NDArray[np.float64]) -> tuple[float, int]:
        """Smallest coal distance over the checked pairs at q (n,) [m], and its pair index."""
        import coal

        placements, lower = self._place(q)
        best, pair = np.inf, -1
        for k in np.argsort(lower, kind="stable"):
            if lower[k] >= best:
                break  # sorted: no later pair can beat it
            d = coal.distance(
                *self._args(placements, int(k)), self._distance, coal.DistanceResult()
            )
            if d < best:
                best, pair = float(d), int(k)
        return best, pair
