"""The result of :func:`smm_pin.plan`: a joint path along a tool path, or why there is none."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["PlanResult"]


def _floats(a: NDArray | None) -> list | None:
    return None if a is None else np.asarray(a, dtype=float).tolist()


@dataclass
class PlanResult:
    """A planned joint path along a tool path (one configuration per waypoint).

    Attributes:
        feasible: True when a plan obeying every bound was found.
        q: configurations in path order, shape (K, nq) [rad / m]; (0, nq) when infeasible.
        cost: the plan's cost after refinement (``cost_name``; for ``length`` the
            joint-path length Σ‖wrap(q[k+1] − q[k])‖₂ [rad], with the closing step on a
            cyclic path), None when infeasible.
        grid_cost: the dynamic program's optimum over the sample graph (before
            refinement), same units, None when infeasible.
        waypoints: the task targets, shape (K, m) (position x y z; pose x y z roll
            pitch yaw; axis x y z dx dy dz) [m, rad].
        cyclic: the path is closed and the plan returns to its own start.
        max_step: the largest change of any joint between consecutive waypoints
            (wrap-aware) [rad, m for prismatic joints].
        resolution: the joint-space voxel side the samples were thinned to [rad].
        components_per_waypoint: the number of self-motion components at each waypoint.
        component_changes: waypoint indices k where the plan enters, at k, a component
            other than the continuation of the one it was on at k − 1 (see
            :func:`~smm_pin.motion.plan.graph.component_tracks`).
        infeasible_reason: why there is no plan (the first waypoint where every route
            ends and why: unreachable, limit, collision, needed jump), None when feasible.
        seconds: wall time [s].
        max_residual: the largest task error of the plan's configurations [m / rad].
        midpoint_error: between waypoints, the largest task error of the joint-space
            midpoint of each step against the interpolated target [m / rad] (the tool's
            deviation from the path under joint-linear interpolation).
        midpoint_correction: the largest distance from such a midpoint to its Newton
            projection onto the interpolated target [rad].
        robot: how to load the robot again (``dh5``, a name, or a URDF path).
        task: ``kind``, ``frame`` (and ``tool_axis``) of the task; no target.
        joint_names: names of the nq joints.
        locked_joints: joints locked when the robot was loaded.
        cost_name: the cost's name (``length``).
        weights: per-joint cost weights, None for all ones.
        start: the fixed first configuration, None when the start was free.
        optimality: what this run guarantees, in words (see :mod:`.dp`).
        info: diagnostics: samples and edges per waypoint, finder, timings, refinement
            iterations, ``cost_moved`` (grid cost − refined cost).
        baseline: the local tracker's figures beside the plan, None until computed.
    """

    feasible: bool
    q: NDArray[np.float64]
    cost: float | None
    grid_cost: float | None
    waypoints: NDArray[np.float64]
    cyclic: bool
    max_step: float
    resolution: float
    components_per_waypoint: list[int]
    component_changes: list[int]
    infeasible_reason: str | None
    seconds: float
    max_residual: float
    midpoint_error: float
    robot: str
    task: dict
    joint_names: list[str]
    locked_joints: list[str] = field(default_factory=list)
    midpoint_correction: float = 0.0
    cost_name: str = "length"
    weights: list[float] | None = None
    start: list[float] | None = None
    optimality: str = ""
    info: dict = field(default_factory=dict)
    baseline: dict | None = None

    @property
    def n_waypoints(self) -> int:
        """Number of waypoints K."""
        return int(np.asarray(self.waypoints).shape[0])

    def to_dict(self) -> dict:
        """JSON-ready summary (everything but ``q``; see :meth:`meta` for the file)."""
        return {
            "feasible": bool(self.feasible),
            "cost": None if self.cost is None else float(self.cost),
            "grid_cost": None if self.grid_cost is None else float(self.grid_cost),
            "cost_name": self.cost_name,
            "weights": self.weights,
            "waypoints": self.n_waypoints,
            "cyclic": bool(self.cyclic),
            "max_step": float(self.max_step),
            "resolution": float(self.resolution),
            "components_per_waypoint": [int(c) for c in self.components_per_waypoint],
            "component_changes": [int(k) for k in self.component_changes],
            "infeasible_reason": self.infeasible_reason,
            "seconds": float(self.seconds),
            "max_residual": float(self.max_residual),
            "midpoint_error": float(self.midpoint_error),
            "midpoint_correction": float(self.midpoint_correction),
            "robot": self.robot,
            "task": dict(self.task),
            "joint_names": list(self.joint_names),
            "locked_joints": list(self.locked_joints),
            "start": self.start,
            "optimality": self.optimality,
            "info": self.info,
            "baseline": self.baseline,
        }

    def meta(self) -> dict:
        """:meth:`to_dict` plus the waypoints themselves, for a plan file's ``meta``."""
        from ... import __version__

        return {
            "format": "smm_pin.PlanResult/1",
            "version": __version__,
            **self.to_dict(),
            "waypoint_targets": _floats(self.waypoints),
        }
