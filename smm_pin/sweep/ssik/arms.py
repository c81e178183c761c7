"""Which ssik arm a robot is: recognition by kinematics, and the optional-extra hint.

ssik (``pip install 'smm_pin[analytic]'``) ships closed-form solvers for many
arms; :func:`analytic_arm` finds the one whose forward kinematics equal the
robot's at its task frame (up to one fixed tool transform), among the 7-DOF
prebuilt arms with closed-form charts and ``ssik.Manipulator.from_urdf`` on
the robot's own URDF file.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..plugin import MATCH_TOL

if TYPE_CHECKING:  # pragma: no cover
    from ...kinematics.robot import Robot

__all__ = [
    "AnalyticArm",
    "CHART_SOLVERS",
    "INSTALL_HINT",
    "analytic_arm",
    "missing_extra_hint",
    "ssik_available",
]

#: How to get the optional library.
INSTALL_HINT = "pip install 'smm_pin[analytic]'"
#: ssik solvers whose branches are closed-form charts.
CHART_SOLVERS = ("seven_r.spherical_shoulder", "seven_r.srs")


def ssik_available() -> bool:
    """True when the optional closed-form IK library ssik imports."""
    try:
        import ssik  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class AnalyticArm:
    """An ssik arm recognised as a robot's kinematics.

    Attributes:
        name: ssik's arm name (``franka_panda_ik``, ``iiwa14_ik``, ``urdf``).
        manipulator: the ``ssik.Manipulator``.
        tool: 4×4 transform from ssik's flange to the task frame.
        parameter: ssik's redundancy coordinate, ``q6`` (the last joint) or ``swivel``.
    """

    name: str
    manipulator: Any
    tool: NDArray[np.float64]

    @property
    def parameter(self) -> str:
        """``q6`` for spherical-shoulder arms, ``swivel`` for SRS arms."""
        return "q6" if self.manipulator.solver_name == "seven_r.spherical_shoulder" else "swivel"

    def charts(self, pose: NDArray[np.float64]) -> Any:
        """The self-motion manifold (ssik's charts) at a task-frame pose (4×4)."""
        return self.manipulator.self_motion(pose @ np.linalg.inv(self.tool))


_ARMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _candidates(robot: Robot):
    """The ssik manipulators to try: the 7-DOF prebuilt chart arms, then the robot's URDF."""
    import ssik

    for arm in ssik.list_arms():
        if arm.dof == 7:
            try:
                m = ssik.Manipulator.from_prebuilt(arm.name)
            except (ValueError, ImportError):  # pragma: no cover - a broken artifact
                continue
            if m.solver_name in CHART_SOLVERS:
                yield arm.name, m
    src = str(robot.source)
    if src.lower().endswith((".urdf", ".xml")):
        try:
            m = ssik.Manipulator.from_urdf(src)
        except Exception:  # any failure means "not an arm ssik solves"
            return
        if m.solver_name in CHART_SOLVERS and not robot.locked_joints:
            yield "urdf", m


def analytic_arm(robot: Robot, frame: str | None = None) -> AnalyticArm | None:
    """The ssik arm whose kinematics are the robot's at ``frame``, or None (cached).

    A match: at six fixed configurations (one the zero configuration) the
    robot's Pinocchio placement of ``frame`` equals ssik's flange placement
    times one fixed tool transform, to :data:`~smm_pin.sweep.plugin.MATCH_TOL`.
    """
    if robot.nq != 7 or any(k != "revolute" for k in robot.joint_kinds) or not ssik_available():
        return None
    frame = frame or robot.default_frame
    known = _ARMS.setdefault(robot, {})
    if frame in known:
        return known[frame]
    qs = np.random.default_rng(20250101).uniform(-math.pi, math.pi, size=(6, 7))
    qs[0] = 0.0
    want = [robot.frame_placement(q, frame).homogeneous for q in qs]
    found = None
    for name, m in _candidates(robot):
        tool = np.linalg.inv(m.fk(qs[0])) @ want[0]
        err = max(np.max(np.abs(m.fk(q) @ tool - w)) for q, w in zip(qs, want, strict=True))
        if err < MATCH_TOL:
            found = AnalyticArm(name, m, tool)
            break
    known[frame] = found
    return found


def missing_extra_hint(robot: Robot) -> str | None:
    """When ssik is missing and the robot is a 7R arm: how to get the analytic sweep."""
    if ssik_available() or robot.nq != 7 or any(k != "revolute" for k in robot.joint_kinds):
        return None
    return f"the analytic sweep of 7-DOF arms needs the optional library ssik: {INSTALL_HINT}"
