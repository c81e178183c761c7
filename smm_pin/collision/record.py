"""Collision figures recorded in a result: clearance and closest pair per point.

Every method's result computed with a collision model on the robot
(``robot.collisions``) carries, through :func:`record_collisions`:

- ``arrays["clearance"]``: (P,) float64, per point the smallest distance over the
  checked pairs [m] (≤ 0 in contact; a point a method returns is farther than the
  model's clearance margin);
- ``arrays["closest_pair"]``: (P,) int64, the index of the closest pair in
  ``info["collision_pairs"]`` (−1 when no pair is checked);
- ``info["collision_pairs"]``: the checked pairs as ``[name_a, name_b]`` lists
  (geometry names);
- ``info["collisions"]``: the model's :meth:`CollisionModel.to_dict`, from which
  :meth:`smm_pin.manifold.ManifoldSet.load_robot` loads the same model again;
- ``info["min_clearance"]``: the smallest clearance over the points [m] (None
  when there are no points or no pairs).

Without a collision model nothing is added.

A finder used inside the hybrid or the atlas (:func:`smm_pin.finder.find_components`)
needs no clearance: its points only seed and check the atlas, whose own result
records it. There :func:`record_checked_free` stands in: it records the model
(``info["collisions"]``, ``info["collision_pairs"]``) and ``info["points_free"]``
= True — every point was checked collision-free by that model when the method
kept it (the sweep drops colliding solutions, the CA occupies no cell with a
colliding representative) — so :func:`smm_pin.atlas.cover.free_points` need not
check them again.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidParameter
from ..manifold import ManifoldSet

__all__ = ["CLEARANCE_CHUNK", "record_checked_free", "record_collisions"]

#: Configurations per call of :meth:`CollisionModel.distance`.
CLEARANCE_CHUNK = 1 << 16


def record_collisions(
    result: ManifoldSet,
    robot,
    *,
    known: tuple[np.ndarray, np.ndarray] | None = None,
) -> ManifoldSet:
    """Add the per-point clearance and closest pair of ``robot.collisions`` to a result.

    Args:
        result: a method's result; its points ``q`` (P, n) are configurations of ``robot``.
        robot: the robot the result was computed on (:class:`~smm_pin.kinematics.robot.Robot`).
        known: the clearance [m] and closest pair, each (K,) with K ≤ P, of the first
            K points, already computed by the same model (``CollisionModel.check``);
            only the other points are computed. None: all of them.

    Returns:
        ``result`` itself, with ``arrays["clearance"]`` (P,) [m],
        ``arrays["closest_pair"]`` (P,) int64, ``info["collision_pairs"]``,
        ``info["collisions"]`` and ``info["min_clearance"]`` set (see the module
        docstring); unchanged when ``robot.collisions`` is None.
    """
    model = getattr(robot, "collisions", None)
    if model is None:
        return result
    q = result.q
    clearance = np.full(q.shape[0], np.inf)
    closest = np.full(q.shape[0], -1, dtype=np.int64)
    first = 0
    if known is not None:
        first = len(known[0])
        if len(known[1]) != first or first > q.shape[0]:
            raise InvalidParameter(
                "known", f"{first} / {len(known[1])} values", f"two arrays of ≤ {q.shape[0]}"
            )
        clearance[:first], closest[:first] = known
    if len(model.pair_names):
        for i in range(first, q.shape[0], CLEARANCE_CHUNK):
            d, k = model.distance(q[i : i + CLEARANCE_CHUNK])
            clearance[i : i + CLEARANCE_CHUNK] = d
            closest[i : i + CLEARANCE_CHUNK] = k
    result.arrays["clearance"] = clearance
    result.arrays["closest_pair"] = closest
    result.info["collision_pairs"] = [[str(a), str(b)] for a, b in model.pair_names]
    result.info["collisions"] = model.to_dict()
    finite = clearance[np.isfinite(clearance)]
    result.info["min_clearance"] = float(finite.min()) if finite.size else None
    return result


def record_checked_free(result: ManifoldSet, robot) -> ManifoldSet:
    """Record that every point of ``result`` was checked free by ``robot.collisions``.

    No clearance is computed (no distance query): for a method whose points are
    collision-free by construction, used where only the verdict matters (see the
    module docstring).

    Args:
        result: a method's result whose points ``q`` (P, n) were each checked
            collision-free by ``robot.collisions`` when the method kept them.
        robot: the robot the result was computed on.

    Returns:
        ``result`` itself, with ``info["collisions"]``, ``info["collision_pairs"]``
        and ``info["points_free"]`` (True) set; unchanged without a collision model.
    """
    model = getattr(robot, "collisions", None)
    if model is None:
        return result
    result.info["collision_pairs"] = [[str(a), str(b)] for a, b in model.pair_names]
    result.info["collisions"] = model.to_dict()
    result.info["points_free"] = True
    return result
