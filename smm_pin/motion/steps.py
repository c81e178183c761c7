"""Step bounds: how far each joint may move between consecutive waypoints.

The planner's ``max_step`` bounds the change of every joint between consecutive
waypoints (wrap-aware) [rad, m for prismatic joints]. When the tool path has times
(the CSV's ``t`` column, :mod:`smm_pin.motion.toolpath`) and the URDF gives joint
velocity limits v_j (Pinocchio's ``model.velocityLimit``; a zero or infinite entry
means no limit), the bound of step k and joint j is ``min(max_step, v_j · Δt_k)`` with
Δt_k = t[k+1] − t[k]. On a cyclic path the closing step (last waypoint back to the
first) has no time in the file; it gets the smallest Δt of the path (the conservative
choice). A planner that takes one number obeys all of them with ``StepBounds.uniform``,
their minimum.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter

__all__ = ["StepBounds", "step_bounds", "velocity_limits"]


@dataclass(frozen=True)
class StepBounds:
    """Per-step, per-joint bounds on the joint change between consecutive waypoints.

    Attributes:
        bounds: shape (S, nq) [rad / m], S = K − 1 steps (K on a cyclic path, the
            last one closing the loop).
        max_step: the scalar ``max_step`` asked for [rad / m].
        uniform: the largest scalar bound no looser than every entry of ``bounds``:
            ``bounds.min()`` — what a planner taking one number must use to obey
            them all [rad / m].
        velocity_limited: True when times and velocity limits made some entry
            smaller than ``max_step``.
        velocity: the velocity limits used, shape (nq,) [rad/s, m/s], inf where the
            URDF gives none; None when the path has no times.
    """

    bounds: NDArray[np.float64]
    max_step: float
    uniform: float
    velocity_limited: bool
    velocity: NDArray[np.float64] | None

    def to_dict(self) -> dict:
        """JSON-ready summary (not the whole array)."""
        return {
            "max_step": float(self.max_step),
            "uniform_step": float(self.uniform),
            "velocity_limited": bool(self.velocity_limited),
            "velocity_limits": None
            if self.velocity is None
            else [None if not math.isfinite(v) else float(v) for v in self.velocity],
            "smallest_bound_per_joint": self.bounds.min(axis=0).tolist()
            if self.bounds.size
            else [],
        }


def velocity_limits(robot: object) -> NDArray[np.float64]:
    """Joint velocity limits from the URDF [rad/s, m/s], inf where none is given.

    Pinocchio stores the URDF's ``<limit velocity=…>`` in ``model.velocityLimit``; zero
    (the attribute left out, or ``velocity="0"``), negative or non-finite entries mean
    no limit.
    """
    v = np.asarray(robot.model.velocityLimit, dtype=float).reshape(-1)  # type: ignore[attr-defined]
    return np.where(np.isfinite(v) & (v > 0), v, np.inf)


def step_bounds(
    robot: object,
    n_waypoints: int,
    *,
    max_step: float,
    times: NDArray[np.float64] | None = None,
    cyclic: bool = False,
) -> StepBounds:
    """The bound of every step and joint: ``min(max_step, v_j · Δt_k)``.

    Args:
        robot: the :class:`~smm_pin.kinematics.robot.Robot` (its ``model.velocityLimit`` is read).
        n_waypoints: K.
        max_step: the bound without times [rad / m], finite and > 0.
        times: waypoint times (K,) [s], strictly increasing, or None.
        cyclic: add the closing step (it gets the smallest Δt).

    Returns:
        The :class:`StepBounds`.
    """
    if not (isinstance(max_step, int | float) and math.isfinite(max_step) and max_step > 0):
        raise InvalidParameter("max_step", max_step, "a finite number > 0 [rad]")
    nq = int(robot.model.nq)  # type: ignore[attr-defined]
    steps = n_waypoints if cyclic else n_waypoints - 1
    bounds = np.full((max(steps, 0), nq), float(max_step))
    vel = None
    if times is not None:
        times = np.asarray(times, dtype=float).reshape(-1)
        if times.shape != (n_waypoints,):
            raise InvalidParameter("times", times.shape, f"({n_waypoints},) waypoint times [s]")
        dt = np.diff(times)
        if cyclic and dt.size:
            dt = np.append(dt, dt.min())
        vel = velocity_limits(robot)
        bounds = np.minimum(bounds, dt[:, None] * vel[None, :])
    uniform = float(bounds.min()) if bounds.size else float(max_step)
    return StepBounds(
        bounds=bounds,
        max_step=float(max_step),
        uniform=uniform,
        velocity_limited=bool(uniform < max_step),
        velocity=vel,
    )
