"""Which ssik arm a robot is: recognition by kinematics, and the optional-extra hint.

ssik (``pip install 'smm_pin[analytic]'``) ships closed-form solvers for many
arms; :func:`analytic_arm` finds the one whose forward kinematics equal the
robot's at its task frame (up to one fixed tool transform), among the 7-DOF
prebuilt arms ssik solves (:data:`SOLVERS`), then an ssik arm built from the
robot's own Pinocchio model (``ssik.Manipulator.from_axes``: joint axes and
origins at q = 0). ``Manipulator.from_urdf`` is not used: it needs the package
``urchin`` (ssik's ``urdf`` extra), which the ``analytic`` extra does not install,
and it re-parses a file Pinocchio has already loaded. :func:`ssik_reason` says in
one line why a robot has no ssik sweep.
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
    "SOLVERS",
    "TRACE_SOLVERS",
    "analytic_arm",
    "missing_extra_hint",
    "ssik_arm_from_model",
    "ssik_available",
    "ssik_reason",
]

#: How to get the optional library.
INSTALL_HINT = "pip install 'smm_pin[analytic]'"
#: ssik solvers whose branches are closed-form charts.
CHART_SOLVERS = ("seven_r.spherical_shoulder", "seven_r.srs")
#: ssik solvers without charts, whose ``solve`` returns every IK solution at sampled values
#: of a redundancy coordinate: the self-motion loops are traced from those seeds
#: (:mod:`smm_pin.sweep.ssik.trace`).
TRACE_SOLVERS = (
    "seven_r.spherical_shoulder_polished",
    "seven_r.srs_polished",
    "jointlock.seven_r",
)
#: Every ssik solver the sweep handles.
SOLVERS = CHART_SOLVERS + TRACE_SOLVERS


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
        name: ssik's arm name (``franka_panda_ik``, ``iiwa14_ik``; ``model`` when built
            from the robot's Pinocchio model, :func:`ssik_arm_from_model`).
        manipulator: the ``ssik.Manipulator``.
        tool: 4×4 transform from ssik's flange to the task frame.
        parameter: ssik's redundancy coordinate, ``q6`` (the last joint) or ``swivel``.
    """

    name: str
    manipulator: Any
    tool: NDArray[np.float64]

    @property
    def solver(self) -> str:
        """The ssik solver class of the arm (one of :data:`SOLVERS`)."""
        return str(self.manipulator.solver_name)

    @property
    def parameter(self) -> str:
        """``q6`` for spherical-shoulder arms, ``swivel`` for SRS arms."""
        return "q6" if self.manipulator.solver_name == "seven_r.spherical_shoulder" else "swivel"

    def charts(self, pose: NDArray[np.float64]) -> Any:
        """The self-motion manifold (ssik's charts) at a task-frame pose (4×4)."""
        return self.manipulator.self_motion(pose @ np.linalg.inv(self.tool))


_ARMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def ssik_arm_from_model(robot: Robot, frame: str | None = None) -> Any:
    """An ``ssik.Manipulator`` with the robot's kinematics up to the task frame.

    Built by ``ssik.Manipulator.from_axes`` from the Pinocchio model at q = 0:
    each joint's axis (world frame) and origin, and the offset from the last
    joint's origin to ``frame``. Its flange is ``frame``'s origin with the base's
    orientation; :func:`analytic_arm` fits the fixed tool rotation.

    Raises:
        ValueError: ssik's dispatcher rejects the chain (its message says why).
    """
    import pinocchio as pin
    import ssik

    model, data = robot.model, robot.model.createData()
    q0 = np.zeros(robot.nq)
    pin.computeJointJacobians(model, data, q0)
    pin.framesForwardKinematics(model, data, q0)
    axes, origins = [], []
    for i in range(1, model.njoints):
        jac = pin.getJointJacobian(model, data, i, pin.ReferenceFrame.WORLD)
        w = jac[3:, model.joints[i].idx_v]
        axes.append(w / np.linalg.norm(w))
        origins.append(np.array(data.oMi[i].translation))
    tip = np.array(data.oMf[robot.frame_id(frame)].translation)
    points = np.array([np.zeros(3), *origins, tip])
    limits = np.stack([robot.lower, robot.upper], axis=1)
    return ssik.Manipulator.from_axes(np.array(axes), np.diff(points, axis=0), limits=limits)


def _candidates(robot: Robot, frame: str | None):
    """The ssik manipulators to try: the 7-DOF prebuilt arms, then the robot's own model."""
    import ssik

    for arm in ssik.list_arms():
        if arm.dof == 7:
            m = ssik.Manipulator.from_prebuilt(arm.name)
            if m.solver_name in SOLVERS:
                yield arm.name, m
    try:
        m = ssik_arm_from_model(robot, frame)
    except ValueError:  # ssik's dispatcher refuses the chain: ssik_reason says why
        return
    if m.solver_name in SOLVERS:
        yield "model", m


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
    for name, m in _candidates(robot, frame):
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


def ssik_reason(robot: Robot, frame: str | None = None) -> str | None:
    """Why ssik gives no sweep of ``robot`` at ``frame``, in one line (None: it does).

    The tests in order: ssik installed; 7 joints, all revolute; ssik's dispatcher
    accepts the chain; its class is one the sweep handles (:data:`SOLVERS`); the FK of
    ssik's arm equals the robot's up to one tool transform (:data:`MATCH_TOL`).
    """
    if not ssik_available():
        return f"the analytic sweep of 7-DOF arms needs the optional library ssik: {INSTALL_HINT}"
    if robot.nq != 7:
        return f"ssik's sweep solves 7-joint arms; this robot has {robot.nq} joints"
    kinds = sorted({k for k in robot.joint_kinds if k != "revolute"})
    if kinds:
        return f"ssik's sweep solves 7R arms; this robot has {', '.join(kinds)} joints"
    if analytic_arm(robot, frame) is not None:
        return None
    try:
        m = ssik_arm_from_model(robot, frame)
    except ValueError as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        return f"ssik's dispatcher refuses this 7R chain: {first}"
    if m.solver_name not in SOLVERS:
        return (
            f"ssik classifies this arm as {m.solver_name!r}, which the sweep does not handle "
            f"(handled: {', '.join(SOLVERS)})"
        )
    return (
        f"ssik classifies this arm as {m.solver_name!r}, but its FK does not equal the "
        f"robot's at frame {frame or robot.default_frame!r} within MATCH_TOL = {MATCH_TOL:g}"
    )
