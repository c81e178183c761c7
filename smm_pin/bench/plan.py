"""``smm bench`` case of tool-path planning (issue 22), and the paths the benchmarks share.

- ``plan-panda-line``: :func:`smm_pin.plan` of the Panda (fingers locked), pose task,
  along :func:`panda_line` (100 waypoints, max step 0.1 rad, the default resolution;
  the ssik sweep samples every waypoint); target ≤ 5 s.

The dh5 case (position task, r = 2, 50 waypoints, ~20 s a plan) and the resolution
study are in ``benchmarks/bench_plan.py``, which takes its paths from here.
"""

from __future__ import annotations

import numpy as np

from .runner import benchmark

__all__ = ["dh5_line", "panda_line"]


def panda_line(count: int = 100) -> tuple[object, str, np.ndarray]:
    """The Panda, ``"pose"``, and a 0.30 m line along y through its ready tool pose.

    Returns:
        The robot, the task kind, and waypoints (count, 6): x y z [m], roll pitch yaw
        [rad] (orientation fixed, waypoints 0.30/(count − 1) m apart).
    """
    import pinocchio as pin

    from ..kinematics.catalog import load_robot
    from .atlas import PANDA_READY

    robot = load_robot("panda")
    placement = robot.frame_placement(np.array(PANDA_READY))
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    s = np.linspace(-0.15, 0.15, count)
    xyz = placement.translation + s[:, None] * np.array([0.0, 1.0, 0.0])
    return robot, "pose", np.column_stack([xyz, np.tile(rpy, (count, 1))])


def dh5_line(count: int = 50) -> tuple[object, str, np.ndarray]:
    """The paper's dh5 arm, ``"position"``, and a 0.15 m line (waypoints (count, 3) [m])."""
    from ..kinematics.catalog import load_robot

    robot = load_robot("dh5")
    s = np.linspace(0.0, 1.0, count)[:, None]
    a, b = np.array([0.2, -0.05, 0.3]), np.array([0.2, 0.1, 0.3])
    return robot, "position", a + s * (b - a)


@benchmark("plan-panda-line", description="Panda pose, plan along a 0.30 m line, 100 waypoints")
def _panda_line():
    from ..motion.plan import plan

    robot, kind, waypoints = panda_line()
    plan(robot, kind, waypoints[:3])  # warm-up: imports, the ssik arm

    def work():
        return plan(robot, kind, waypoints, max_step=0.1)

    def report(result) -> dict:
        return {
            "feasible": result.feasible,
            "cost_rad": result.cost,
            "max_residual": result.max_residual,
            "component_changes": result.component_changes,
        }

    return work, report
