"""Analytic sweeps of real 7-DOF arms, backed by the closed-form IK library ssik.

A 7R arm holding a pose has a one-parameter self-motion. ssik (an optional
extra: ``pip install 'smm_pin[analytic]'``) gives every closed-form branch of
it as a *chart* ``q(t)`` over a redundancy coordinate ``t``: the last joint
for the Franka Panda and FR3 (``seven_r.spherical_shoulder``), the elbow
swivel angle for exactly-concurrent SRS arms (KUKA iiwa, …, ``seven_r.srs``).
That is the paper's sweep, generalised:

- **pose task** (r = 1): the axis is N uniform values of ``t`` plus every
  chart-domain end (folds), every limit crossing of every slot (both sides,
  by bisection) and the values a refinement adds until every joint moves at
  most a grid step between neighbours (:func:`~.analytic_limits.pose_axis`);
  every branch slot at every value is one point. So every in-limit piece is
  sampled at both ends however narrow, and neighbours of a slot are joined
  inside the limits: the sweep is a complete finder for pose tasks. Branch
  slots are the chart labels' sign bits (elbow, shoulder, wrist: 8 slots);
  charts of one slot on disjoint ``t`` intervals share it.
- **axis task** (r = 2): where the tool axis is the last joint's axis line
  (the Panda's tool z, :func:`~.analytic_spin.spins_tool`), the task does not
  depend on that joint: the manifold is the *product* of a curve set (joints
  1–6 of every solution of one spun pose, the last joint running over its
  full circle and standing for the spin) and the last joint's range. The
  sweep is then the pose task's exact axis over that circle (folds, limit
  crossings, refinement; the last joint's limits do not apply to it) times N
  values of the last joint: a complete finder with the pose task's bound
  (:data:`AXIS_BOUND`). Otherwise the grid is (spin about the tool axis) ×
  ``t``, each spin value solved as a pose; not a complete finder (strips
  narrower than a cell come in pieces, joined by the fragment rule).

Folds: where a chart's domain ends inside the range of ``t`` two branch slots
meet (a double root of a subproblem). Each fold is found exactly from the
chart domains of the pose (per spin row for the axis task), and handed to the
driver as a *junction* (:meth:`SweepPlugin.junctions`) with the pair of slots
that meet there, so the grid clustering glues them; ``refine=True`` adds a rib
of points on both slots, spaced as ``t_fold ± D u²``. Joint limits split
components as for every sweep (the driver's filter); a fold whose
configuration is outside the limits glues nothing.

Accuracy: ssik closes FK to ~1e-13 away from folds and to ~1e-7 at a fold
(a double root). Every point is checked with the batched twin of Pinocchio's
FK (:class:`~smm_pin.kinematics.batch_task.BatchTask`); points above
:data:`POLISH_ABOVE` are polished by Newton projection and dropped unless they
reach :data:`ACCEPT_ERROR`. So every configuration returned satisfies the task
to ≤ 1e-10 (m / rad).

Recognition is by kinematics: :meth:`SsikPlugin.matches` compares the robot's
Pinocchio FK at its task frame with the FK of each chart-capable 7-DOF arm
ssik ships (and of ``ssik.Manipulator.from_urdf`` on the robot's own URDF file),
allowing one fixed tool transform between ssik's flange and the task frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...exceptions import InvalidParameter
from ..plugin import Solutions, SweepPlugin
from .arms import (
    INSTALL_HINT,
    AnalyticArm,
    analytic_arm,
    missing_extra_hint,
    ssik_available,
)
from .bound import AXIS_BOUND, POSE_BOUND, BoundSweep
from .gaps import (
    FOLD_TOL,
    N_SLOTS,
)
from .seeded import SEEDED_CLASSES, seeded_sweep

if TYPE_CHECKING:  # pragma: no cover
    from ...kinematics.robot import Robot
    from ...kinematics.tasks import Task


__all__ = [
    "AXIS_BOUND",
    "AnalyticArm",
    "FOLD_TOL",
    "INSTALL_HINT",
    "POSE_BOUND",
    "SsikPlugin",
    "analytic_arm",
    "missing_extra_hint",
    "ssik_available",
]


class SsikPlugin(SweepPlugin):
    """The registered entry for ssik's arms; :meth:`bind` gives the plugin for one task."""

    name = "ssik"
    description = (
        "7-DOF arms ssik solves (charts: Panda, FR3, iiwa, …, pose and axis; "
        "traced: xArm7, Gen3, Rizon, …, pose)"
    )
    task_kinds = ("pose", "axis")
    #: A complete finder for the pose task (its q7 axis holds every fold and limit
    #: crossing, :mod:`.analytic_limits`; checked against CA and frankik on seeded
    #: targets), and for axis tasks whose tool axis is the last joint's axis
    #: (:func:`~.analytic_spin.spins_tool`; decided per task by :meth:`bind`).
    complete_task_kinds = ("pose", "axis")
    n_joints = 7
    #: As a finder: the t axis is exact at any N; N = 150 keeps joint steps ≤ 0.042 rad.
    finder_n = 150

    def completeness_bound(self, kind: str) -> str:
        """The bounds behind pose and (spin-free) axis sweeps: their exact t axis."""
        return {"pose": POSE_BOUND, "axis": AXIS_BOUND}.get(
            kind, SweepPlugin.completeness_bound(self, kind)
        )

    swept = (6,)
    n_branches = N_SLOTS

    def matches(self, robot: Robot, frame: str | None = None) -> bool:
        """True when ssik is installed and one of its chart arms is the robot's kinematics."""
        return analytic_arm(robot, frame) is not None

    def forward(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Not available before :meth:`bind` (the task frame is not known)."""
        raise InvalidParameter("ssik plugin", "unbound", "a plugin bound to a task (bind(task))")

    def solve(self, target: NDArray[np.float64], params: NDArray[np.float64]) -> Solutions:
        """Not available before :meth:`bind`."""
        raise InvalidParameter("ssik plugin", "unbound", "a plugin bound to a task (bind(task))")

    def bind(self, task: Task) -> SweepPlugin:
        """The plugin for ``task``: a pose or axis sweep of the task's robot."""
        arm = analytic_arm(task.robot, task.frame)
        if arm is None:
            raise InvalidParameter("robot", task.robot.source, "an arm ssik solves in closed form")
        if arm.solver in SEEDED_CLASSES:  # no charts: loops traced from ssik's solutions
            return seeded_sweep(arm, task)
        return BoundSweep(arm, task)
