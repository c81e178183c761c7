"""The ssik sweep of arms without closed-form charts: loops traced from ssik's solutions.

ssik solves three 7R classes without charts (``Manipulator.self_motion`` raises
NotImplementedError there): the approximately-spherical-shoulder and
approximately-SRS classes (closed-form seeds on a nearby exact geometry, then
Levenberg–Marquardt polish to ~1e-12: xArm7, Gen3, …) and the locked-joint class
(one joint fixed at each of a set of samples, every 6R solution of the rest:
Flexiv Rizon, Kassow). For all three ``Manipulator.solve(T, respect_limits=False)``
returns every IK solution it finds at its sampled values of a redundancy
coordinate. :class:`SeededSweep` takes those as *seeds* and traces the
self-motion loop through each (:func:`~.trace.trace_loops`, pseudo-arclength with
joint steps ≤ h), so each loop is traced once, folds included; each loop is cut
into its in-limit runs by the driver's joint-limit filter and labelled by the
grid graph (one axis: the loops' points in order, an empty cell between loops, one
branch slot): each in-limit run of a loop is a component.

Why not a sweep of one joint with ssik at each value: ssik's locked-joint solve
at values other than its baked samples runs its general 6R solver (Husty–Pfurner),
0.1–0.7 s per value here; the polished solvers take no value of their coordinate.

The bound (per class, :attr:`SeededSweep.seeding`): every loop through a seed is
found and sampled with joint steps ≤ h (h = 2π/(N − 1)); a loop that holds no
seed (its range in ssik's sampled coordinate lies between two samples) is
missed. That is not a bound on the manifold, so these sweeps never report
``complete: true`` and are no complete finder (``hybrid`` uses the CA).

One small class per ssik solver (:data:`SEEDED_CLASSES`).
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ...exceptions import InvalidParameter
from ...kinematics.tasks import PoseTask
from ..grid import limit_fixer
from ..plugin import GridSolutions, Solutions, SweepPlugin
from .arms import AnalyticArm
from .densify import refine_arcs, step_sizes
from .near_limits import ACCEPT_ERROR
from .runs import SeededLayout, cut_runs
from .spin import axis_rotation, spins_tool
from .trace import TracedLoops, trace_loops

if TYPE_CHECKING:  # pragma: no cover
    from ...kinematics.robot import Robot
    from ...kinematics.tasks import Task

__all__ = [
    "ACCEPT_ERROR",
    "JointLockSweep",
    "MIN_TRACE_STEP",
    "SEEDED_CLASSES",
    "SeededSweep",
    "SphericalShoulderPolishedSweep",
    "SrsPolishedSweep",
    "TRACE_COARSE",
    "seeded_sweep",
]

#: The trace step h = 2π/(N − 1), but at least this [rad].
MIN_TRACE_STEP = 1e-3
#: The loops are traced with steps up to this many h where they are straight, then
#: densified to h in one batch (:func:`~.densify.refine_arcs`): the trace's time is set
#: by its rounds (on the bench poses 7 / 6 / 10 rounds at 2.5 h against 17 / 14 / 24 at
#: h; 3–5 h gain little more: steps fail more often on curved stretches).
TRACE_COARSE = 2.5


class SeededSweep(SweepPlugin):
    """Pose sweep of an ssik arm without charts: loops traced from ssik's solutions.

    Subclasses name the ssik solver (:attr:`solver`) and how it samples its
    redundancy coordinate (:attr:`seeding`, the seeds' bound).

    Attributes:
        arm: the recognised ssik arm; task: the pose task.
        layout: the last :class:`~.runs.SeededLayout` (None before the grid); ``traced``,
            ``max_chord``, ``max_step`` and ``wide_steps`` are its figures.
    """

    name = "ssik"
    task_kinds = ("pose", "axis")
    complete_task_kinds = ()
    n_joints = 7
    swept = ()
    n_branches = 1
    noise_points = 1
    #: ssik's solver name of the class.
    solver: ClassVar[str]
    #: Where ssik's seeds lie (the class's bound), one phrase.
    seeding: ClassVar[str]

    def __init__(self, arm: AnalyticArm, task: Task) -> None:
        from ...kinematics.batch_task import batch_task

        self.arm = arm
        self.task = task
        self.robot = task.robot
        self.spin_free = task.kind == "axis"
        if self.spin_free and not spins_tool(task):
            raise InvalidParameter(
                "task",
                "axis",
                f"a pose task, or an axis task about the last joint's axis (the ssik sweep "
                f"of {arm.solver} arms; other axis tasks: use smm ca or hybrid)",
            )
        self.free_joints: tuple[int, ...] = (6,) if self.spin_free else ()
        if self.spin_free:  # the loops of the pose at spin 0, the last joint unlimited
            axis = {"x": 0, "y": 1, "z": 2}[task.tool_axis]
            rot = axis_rotation(task.direction, axis)
            self.pose_task = PoseTask(task.robot, pin.SE3(rot, task.position), frame=task.frame)
        else:
            self.pose_task = task
        self.btask = batch_task(self.pose_task)
        self.kin = self.btask.kinematics
        self.description = f"ssik {arm.name} ({arm.solver}), traced from ssik's solutions"
        self.within = limit_fixer(task.robot, skip=self.free_joints)
        self.layout: SeededLayout | None = None
        self._cache: dict[float, SeededLayout] = {}
        self.dropped = 0
        self._seed_q: NDArray[np.float64] | None = None  # ssik is asked on first use

    # -- seeds and loops ---------------------------------------------------------
    @property
    def seeds(self) -> NDArray[np.float64]:
        """The IK solutions ssik finds at the pose, polished (K, 7); computed on first use.

        Lazy: the finder asks a bound plugin whether it is a complete finder, which
        needs no IK (ssik's live locked-joint path takes seconds for an arm it does not
        ship).
        """
        if self._seed_q is None:
            self._seed_q = self._seeds()
        return self._seed_q

    def _seeds(self) -> NDArray[np.float64]:
        """Every IK solution ssik finds at the task pose, polished onto the task (K, 7)."""
        from ...kinematics.batch_task import newton_project

        flange = self.pose_task.placement.homogeneous @ np.linalg.inv(self.arm.tool)
        with warnings.catch_warnings():  # the live jointlock path warns of its speed
            warnings.simplefilter("ignore", UserWarning)
            sols = self.arm.manipulator.solve(flange, respect_limits=False)
        q = np.array([s.q for s in sols], dtype=float).reshape(-1, 7)
        if q.shape[0] == 0:
            return q
        proj = newton_project(
            self.btask, q, tol=1e-13, max_step=1e-2, max_distance=1e-2, clip=False
        )
        good = proj.converged & (self.btask.errors(proj.q) <= ACCEPT_ERROR)
        return proj.q[good]

    def step(self, n: int) -> float:
        """The trace step at N: h = 2π/(N − 1), at least :data:`MIN_TRACE_STEP` [rad]."""
        return max(2.0 * math.pi / max(n - 1, 1), MIN_TRACE_STEP)

    def _layout(self, n: int) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """The points of the one grid axis (C, 7) and their validity (C,), memoised per h.

        The arcs (:func:`~.trace.trace_loops`, each stretch between two seeds once)
        are densified to h and refined near the limits (:func:`~.densify.refine_arcs`),
        then checked by FK and cut into runs inside the limits, runs sharing a seed
        joined into one piece (:func:`~.runs.cut_runs`): the grid graph's components
        are the pieces.
        """
        h = self.step(n)
        if h not in self._cache:
            traced = trace_loops(self.btask, self.seeds, h, coarse=TRACE_COARSE * h)
            keep = traced.one_way()
            dense = refine_arcs(self.btask, [traced.arcs[a] for a in keep], h, self.free_joints)
            q, valid, runs, dropped = cut_runs(self.btask, self.within, traced, keep, dense.arcs)
            self.dropped += dropped
            chord, move = step_sizes(runs)
            inner = np.isfinite(chord)  # not from one run's last point to the next's first
            self._cache[h] = SeededLayout(
                traced,
                q,
                valid,
                runs,
                wide_steps=dense.wide,
                max_chord=float(chord[inner].max()) if inner.any() else 0.0,
                max_step=float(move[inner].max()) if inner.any() else 0.0,
            )
        self.layout = self._cache[h]
        return self.layout.q, self.layout.valid

    @property
    def traced(self) -> TracedLoops | None:
        """The loops of the last layout as traced (None before the grid)."""
        return None if self.layout is None else self.layout.traced

    @property
    def max_chord(self) -> float:
        """The largest distance between consecutive points of a run of the last layout."""
        return 0.0 if self.layout is None else self.layout.max_chord

    @property
    def max_step(self) -> float:
        """The largest joint change between consecutive points of a run of the last layout."""
        return 0.0 if self.layout is None else self.layout.max_step

    @property
    def wide_steps(self) -> int:
        """Steps of the last layout still wider than h after densifying."""
        return 0 if self.layout is None else self.layout.wide_steps

    # -- the plugin API ------------------------------------------------------------
    def grid_axes(self, robot: Robot, n: int):
        """The index of each traced point (loops in turn, an empty cell between).

        A spin-free axis task adds N values of the last joint over its range: the
        manifold is the loops (the last joint standing for the spin) times that range.
        """
        q, _ = self._layout(n)
        index = np.arange(max(q.shape[0], 1), dtype=float)
        if not self.spin_free:
            return [index], [False]
        last = np.linspace(robot.lower[6], robot.upper[6], n)
        return [index, last], [False, bool(robot.periodic[6])]

    def coordinate_names(self, robot: Robot) -> list[str]:
        """Points along the traced loops (and the last joint for a spin-free axis task)."""
        return ["loop point", robot.joint_names[6]] if self.spin_free else ["loop point"]

    def check_target(self, target: NDArray[np.float64]) -> str | None:
        """Empty when ssik finds no IK solution at the pose."""
        if self.seeds.shape[0] == 0:
            return f"ssik ({self.arm.solver}) finds no IK solution at this pose"
        return None

    def forward(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Task-frame positions [m], shape (P, 3) (orientations are checked by FK)."""
        return self.kin.placements(np.asarray(q, dtype=float).reshape(-1, 7))[1]

    def solve(self, target: NDArray[np.float64], params: NDArray[np.float64]) -> Solutions:
        """The traced points at grid parameters ``params`` (M, r) of the last grid.

        Column 0 is the point index; a spin-free axis task's column 1 the last joint.
        """
        q_all, v_all = self._last()
        params = np.asarray(params, dtype=float).reshape(-1, 2 if self.spin_free else 1)
        idx = np.clip(params[:, 0].astype(int), 0, max(len(v_all) - 1, 0))
        q = q_all[idx][:, None, :].copy()
        if self.spin_free:
            q[:, 0, 6] = params[:, 1]
        return Solutions(q, v_all[idx][:, None].copy(), np.zeros((idx.size, 0)))

    def _last(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        if self.layout is not None:
            return self.layout.q, self.layout.valid
        return self._layout(300)  # not asked for a grid yet: the driver's default N

    def solve_grid(self, target, axes, out=None) -> GridSolutions:
        """The traced points of a chunk of the axis (checked by FK when traced).

        Spin-free axis task: each point in every column of last-joint values.
        """
        idx = np.asarray(axes[0], dtype=float).astype(int)
        last = np.asarray(axes[1], dtype=float) if self.spin_free else np.zeros(1)
        shape = (idx.size, last.size) if self.spin_free else (idx.size,)
        q_all, v_all = self._last()
        none = np.zeros((0, idx.size * last.size), bool)
        if q_all.shape[0] == 0:
            return GridSolutions(shape, none, idx[:0], np.zeros((0, 1, 7)), np.zeros((0, 1), bool))
        rows = idx[v_all[idx]]
        q = np.repeat(q_all[rows][:, None, :], last.size, axis=1)  # (R, K, 7)
        if self.spin_free:
            q[..., 6] = last[None, :]
        cells = (np.flatnonzero(v_all[idx])[:, None] * last.size + np.arange(last.size)).ravel()
        q = q.reshape(-1, 1, 7)
        return GridSolutions(shape, none, cells, q, np.ones((q.shape[0], 1), dtype=bool))

    def is_complete_finder(self, kind: str) -> bool:
        """Never: a loop without a seed is missed (see :meth:`incomplete_reason`)."""
        return False

    def incomplete_reason(self, kind: str) -> str | None:
        """The seeds' gap: a loop whose range lies between two of ssik's samples."""
        return (
            f"the {self.arm.solver} sweep traces the loops through ssik's solutions, "
            f"{self.seeding}; a self-motion loop between two samples has no seed and "
            "would be missed, so it is no complete finder (use smm ca or hybrid for the count)"
        )

    def completeness_bound(self, kind: str) -> str:
        """What the sweep does find."""
        return (
            "every self-motion loop through one of ssik's solutions "
            f"({self.seeding}), traced with joint steps <= h = 2*pi/(N-1); "
            "in-limit runs cut where a sample leaves the limits"
        )

    def warnings(self, target: NDArray[np.float64]) -> list[str]:
        """Tracks stopped at singular points; points dropped by the FK check."""
        out = []
        if self.traced is not None and self.traced.failed:
            k = self.traced.failed
            out.append(
                f"{k} loop trace{'s' if k > 1 else ''} stopped at a singular point or ran "
                "out of steps: their loops are missing"
            )
        if self.traced is not None and self.traced.unpaired:
            out.append(
                f"{self.traced.unpaired} traced arcs have no reverse (a track failed or left "
                "its loop): the pieces there may be split or joined wrongly"
            )
        if self.wide_steps:
            out.append(
                f"{self.wide_steps} steps of the traced loops stay wider than h in some joint "
                "(their chord points did not project onto the task): the resolution is "
                "coarser there"
            )
        if self.dropped:
            out.append(f"{self.dropped} traced points failed the FK check, dropped")
        if self.arm.name == "model" and self.arm.solver == "jointlock.seven_r":
            out.append(
                "no prebuilt ssik arm matches: ssik's live locked-joint solver "
                "(Husty-Pfurner) gives the seeds, seconds per pose"
            )
        return out


class SphericalShoulderPolishedSweep(SeededSweep):
    """xArm7, Gen72: the spherical-shoulder recipe on a nearly concurrent wrist, polished."""

    solver = "seven_r.spherical_shoulder_polished"
    seeding = "sampled at 16 values of the last joint per reachable interval"


class SrsPolishedSweep(SeededSweep):
    """Gen3, Jaco 2, RM75, YuMi: the SRS recipe on nearly concurrent axes, polished."""

    solver = "seven_r.srs_polished"
    seeding = "sampled at 16 values of the elbow swivel angle (ssik's default)"


class JointLockSweep(SeededSweep):
    """Rizon 4/10, Kassow KR810: one joint locked at each of ssik's samples, 6R solved."""

    solver = "jointlock.seven_r"
    seeding = "sampled at 16 values of the locked joint (the prebuilt arm's lock samples)"


#: The seeded sweep class of each ssik solver.
SEEDED_CLASSES: dict[str, type[SeededSweep]] = {
    c.solver: c for c in (SphericalShoulderPolishedSweep, SrsPolishedSweep, JointLockSweep)
}


def seeded_sweep(arm: AnalyticArm, task: Task) -> SeededSweep:
    """The seeded sweep of ``task`` for an arm of one of :data:`SEEDED_CLASSES`."""
    return SEEDED_CLASSES[arm.solver](arm, task)
