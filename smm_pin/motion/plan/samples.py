"""Per-waypoint samples of the whole self-motion set, thinned to a joint-space resolution.

At each waypoint a *complete finder* (:func:`smm_pin.finder.find_components`: the
analytic sweep where a plugin is a complete finder for the task — dh5 position,
the ssik arms' pose — else the cellular automaton) returns points on every
component of the self-motion set inside the joint box (and in free space when the
robot has a collision model), labelled by component. The points are thinned with a
wrap-aware voxel grid of side ``resolution`` [rad; m on prismatic joints]: one point
per (component, voxel), periodic coordinates binned on the circle [−π, π) so that
−π and π fall in neighbouring voxels. Every finder point then lies within
``resolution`` (largest joint difference, wrap-aware) of a kept point of its own
component: the kept set is a ``resolution``-net of the finder's points.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...kinematics.tasks import Task

__all__ = ["WaypointSamples", "sample_waypoint", "thin"]


@dataclass
class WaypointSamples:
    """Samples of one waypoint's self-motion set.

    Attributes:
        q: configurations on the set, shape (P, n) [rad / m], periodic coordinates wrapped.
        component: the finder's component label of each, shape (P,) (−1: the finder's noise).
        n_components: number of components the finder found (noise excluded).
        finder: the finder's method name (``sweep`` or ``ca``).
        complete: the finder's ``complete`` flag (its stated bound held).
        found: points the finder returned before thinning.
        seconds: wall time of finder and thinning [s].
        info: the finder's diagnostics of note (fallback, incomplete reason).
    """

    q: NDArray[np.float64]
    component: NDArray[np.int64]
    n_components: int
    finder: str
    complete: bool
    found: int
    seconds: float
    info: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of kept samples P."""
        return int(self.q.shape[0])


def thin(
    q: NDArray[np.float64],
    component: NDArray[np.int64],
    resolution: float,
    periodic: NDArray[np.bool_],
    lower: NDArray[np.float64],
) -> NDArray[np.intp]:
    """Indices of one point per (component, voxel): a wrap-aware voxel dedup.

    Args:
        q: points, shape (P, n), periodic coordinates in [−π, π).
        component: labels, shape (P,).
        resolution: voxel side [rad / m].
        periodic: mask (n,) of coordinates on the circle.
        lower: lower joint limits (n,), the voxel origin of bounded coordinates.

    Returns:
        Sorted indices of the kept points (the first point of each voxel).
    """
    if q.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    origin = np.where(periodic, -math.pi, lower)
    keys = np.maximum(np.floor((q - origin) / resolution).astype(np.int64), 0)  # rounding at −π
    if periodic.any():  # on the circle: voxel index modulo the number of voxels per turn
        turns = math.ceil(2.0 * math.pi / resolution)
        keys[:, periodic] %= turns
    keys = np.column_stack([component.astype(np.int64) + 1, keys])  # noise −1 → 0
    spans = keys.max(axis=0) + 1
    if float(np.prod(spans.astype(float))) < 2.0**62:  # one int64 key per voxel: a 1-D unique
        flat = np.ravel_multi_index(keys.T, tuple(int(s) for s in spans))
        _, first = np.unique(flat, return_index=True)
    else:
        _, first = np.unique(keys, axis=0, return_index=True)
    return np.sort(first)


def sample_waypoint(
    task: Task,
    resolution: float,
    *,
    finder: str = "auto",
    sweep_n: int | None = None,
    ca_cell: float | None = None,
) -> WaypointSamples:
    """Sample the whole self-motion set of one waypoint's task.

    Args:
        task: the waypoint's task.
        resolution: voxel side of the thinning [rad / m].
        finder: ``auto``, ``sweep`` or ``ca`` (:func:`smm_pin.finder.find_components`).
        sweep_n: sweep points per swept joint (None: the plugin's ``finder_n``, and at
            least enough for a grid step ≤ ``resolution``).
        ca_cell: CA cell side [rad] (None: ``resolution``).

    Returns:
        The :class:`WaypointSamples`.
    """
    from ...finder import find_components
    from ...sweep import find_plugin

    t0 = time.perf_counter()
    robot = task.robot
    if sweep_n is None and finder in ("auto", "sweep"):
        # the plugin's N without binding it to the task (find_components binds it)
        plugin = find_plugin(robot, task.frame)
        if plugin is not None and task.kind in plugin.task_kinds:
            sweep_n = max(plugin.finder_n, math.ceil(2.0 * math.pi / resolution) + 1)
    found = find_components(
        task,
        finder,
        sweep_n=sweep_n,
        ca_cell=resolution if ca_cell is None else ca_cell,
    )
    q = robot.wrap(found.q) if found.points else np.zeros((0, robot.nq))
    keep = thin(q, found.component, resolution, robot.periodic, robot.lower)
    complete = bool(found.info.get("complete", False))
    wanted = ("finder_fallback", "empty_reason")
    if not complete:  # why the finder's bound did not hold
        wanted += ("incomplete_reason", "complete_bound", "noise_components")
    notes = {k: found.info[k] for k in wanted if found.info.get(k)}
    return WaypointSamples(
        q=q[keep],
        component=found.component[keep],
        n_components=found.n_components,
        finder=found.method,
        complete=complete,
        found=found.points,
        seconds=time.perf_counter() - t0,
        info=notes,
    )
