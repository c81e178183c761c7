"""The sweep with a collision model: which solutions are kept, and what is reported.

With ``robot.collisions`` set (:func:`smm_pin.load_robot` with ``collisions=True``
or a ``scene``), the sweep keeps a closed-form solution only when it is within the
joint limits *and* collision-free (:meth:`CollisionModel.is_free`: every checked pair
farther apart than the model's clearance [m]). Grid clustering then splits
components where collisions cut them exactly as it does where joint limits cut
them: a (cell, branch) without a kept solution has no node, so no grid link passes
through it. Refinement (:mod:`smm_pin.sweep.refine`) applies the same filter.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["COLLISION_BOUND", "collision_check", "collision_filter", "junction_collisions"]

#: What ``complete`` means with a collision model (appended to ``info["complete_bound"]``).
COLLISION_BOUND = (
    "; with collisions: components of the collision-free set, cut on the grid (a colliding "
    "band narrower than a grid step between two grid points may go unseen and leave them joined)"
)


def collision_filter(robot) -> Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None:
    """A filter keeping the collision-free solutions (None without a collision model).

    The filter takes solutions q (..., n) and returns a mask (...) that is True
    where ``robot.collisions.is_free`` holds (every checked pair farther apart than
    the model's clearance).
    """
    model = getattr(robot, "collisions", None)
    if model is None:
        return None

    def free(q: NDArray[np.float64]) -> NDArray[np.bool_]:
        flat = q.reshape(-1, q.shape[-1])
        out = np.asarray(model.is_free(flat), dtype=bool) if flat.shape[0] else np.zeros(0, bool)
        return out.reshape(q.shape[:-1])

    return free


def collision_check(
    robot,
) -> Callable[[NDArray[np.float64]], tuple[NDArray, NDArray, NDArray]] | None:
    """The filter and the clearance of what it keeps, in one pass (None without a model).

    The function takes solutions q (M, n) and returns ``(free, distance, pair)`` of
    :meth:`CollisionModel.check`: the mask (M,) of :func:`collision_filter`, and the
    clearance [m] and closest pair (F,) of ``q[free]``, as ``record_collisions`` records.
    """
    model = getattr(robot, "collisions", None)
    return None if model is None else model.check


def junction_collisions(plugin, target, junctions, free) -> list[str]:
    """Warnings for junction circles (dh5: the q3 circle at a' = 0) that collide in part.

    Args:
        plugin: the sweep plugin (its :meth:`~SweepPlugin.junction_points`).
        target: the task target.
        junctions: the plugin's :meth:`~SweepPlugin.junctions` at ``target``.
        free: the :func:`collision_filter` of the robot.

    Returns:
        One sentence per junction whose circle (64 points per group) has a colliding point.
    """
    out = []
    for par, _groups in junctions:
        circles = plugin.junction_points(target, par, 64).reshape(-1, plugin.n_joints)
        circles = circles[np.isfinite(circles).all(axis=1)]  # ssik: NaN where a rib failed
        if circles.size and not np.all(free(circles)):
            out.append(
                f"the junction circle over swept values {np.round(par, 4).tolist()} collides "
                "in part; the grid clustering still joins the branches that meet there"
            )
    return out
