"""The ssik sweep of one task: :class:`BoundSweep`, what :meth:`SsikPlugin.bind` returns.

:class:`~smm_pin.sweep.ssik.plugin.SsikPlugin` is the registered entry; binding it
to a pose or axis task gives a :class:`BoundSweep` that knows the task's target
frame and sweeps the exact t axis (pose), the spin-free product grid or the spin
× t grid (axis), with every fold and joint-limit crossing (:mod:`.limits`,
:mod:`.gaps`, :mod:`.spin`). The bounds behind its ``complete`` are
:data:`POSE_BOUND` and :data:`AXIS_BOUND`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi
from ..fragments import ALL_COMPONENTS
from ..grid import limit_fixer
from ..plugin import GridSolutions, Solutions, SweepPlugin
from .arms import (
    AnalyticArm,
)
from .gaps import (
    MAX_RIB,
    N_SLOTS,
    cut_limit_crossings,
    fold_points,
    gap_points,
)
from .limits import pose_axis
from .spin import axis_rotation, spin_free_grid, spins_tool

if TYPE_CHECKING:  # pragma: no cover
    from ...kinematics.robot import Robot
    from ...kinematics.tasks import Task


__all__ = [
    "ACCEPT_ERROR",
    "AXIS_BOUND",
    "BoundSweep",
    "FRAGMENT_POINTS",
    "FRAGMENT_RADIUS",
    "MIN_JOINT_STEP",
    "POLISH_ABOVE",
    "POSE_BOUND",
]

#: Points whose task error exceeds this are polished by Newton projection [m / rad].
POLISH_ABOVE = 1e-11
#: Points whose task error still exceeds this after polishing are dropped [m / rad].
ACCEPT_ERROR = 1e-10
#: Axis task: every component is a fragment (:mod:`.fragments`): components closer
#: than :data:`FRAGMENT_RADIUS` are one (strips narrower than a cell come in pieces).
FRAGMENT_POINTS = ALL_COMPONENTS
#: Axis task: components closer than this are one [rad].
FRAGMENT_RADIUS = 0.15
#: Pose task: the refinement's joint step is the q7 grid step, but at least this [rad].
MIN_JOINT_STEP = 1e-3


def _shoulder_dual(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """The other Euler solution of a spherical shoulder: (q1 + π, −q2, q3 + π, q4, …)."""
    out = q.copy()
    out[:, 0] += math.pi
    out[:, 1] = -out[:, 1]
    out[:, 2] += math.pi
    return out


#: What ``complete`` promises for the pose task (``info["complete_bound"]``).
POSE_BOUND = (
    "every in-limit piece of every branch, however narrow, up to excursions into or out of "
    "the limits shallower than the joint step between two axis values: the q7 axis holds "
    "every fold and both sides of every joint-limit crossing (bisection), no noise points"
)
#: What ``complete`` promises for an axis task the last joint does not move.
AXIS_BOUND = (
    "the tool axis is the last joint's axis, so the manifold is a curve set times that "
    "joint's range; the curve set as for a pose: " + POSE_BOUND
)


class BoundSweep(SweepPlugin):
    """The ssik sweep of one task (pose: t; axis: t over its circle × q7, or spin × t).

    Attributes:
        spin_free: an axis task the last joint does not move (:func:`~.analytic_spin.spins_tool`):
            swept as (t over the full circle at spin 0) × the last joint's range.
        free_joints: joints whose limits the t axis ignores (the last joint when
            ``spin_free``: there t stands for the spin, and the grid's own q7
            values are inside the limits).
        unresolved_jumps: places on the t axis where a jump no refinement
            resolves (an exact singularity; see :func:`~.analytic_limits.pose_axis`).
    """

    name = "ssik"
    #: A fold is exact: join only the cells next to it (in its row), not another
    #: sheet of the same branch a few cells away (across a limit cut or a domain gap).
    junction_radius = 1.0
    task_kinds = ("pose", "axis")
    #: Nothing is noise: every point is a checked configuration.
    noise_points = 1
    n_joints = 7
    n_branches = N_SLOTS

    def __init__(self, arm: AnalyticArm, task: Task) -> None:
        from ...kinematics.batch_task import batch_task

        self.arm = arm
        self.task = task
        self.robot = task.robot
        self.description = f"ssik {arm.name} ({arm.manipulator.solver_name}), {task.kind} task"
        self.joint = 6 if arm.parameter == "q6" else None
        self.swept = (6,) if self.joint is not None else ()
        self.btask = batch_task(task)
        self.kin = self.btask.kinematics  # the same frame: one set-up, not two
        self.spin_free = (
            task.kind == "axis" and self.joint == task.robot.nq - 1 and spins_tool(task)
        )
        self.free_joints: tuple[int, ...] = (self.joint,) if self.spin_free else ()
        self.within = limit_fixer(task.robot, skip=self.free_joints)
        self.complete_task_kinds = ("pose", "axis") if self.spin_free else ("pose",)
        self.unresolved_jumps = 0
        self._axes: dict = {}  # (first, last, N) of the uniform grid: its exact t axis
        self._fold_groups: dict[float, tuple] = {}  # spin-free: t of each fold -> slot pairs
        self._ribs: dict = {}  # spin-free: (t of a fold, count) -> its rib at spin 0
        if task.kind == "pose":
            self.base_pose = task.placement.homogeneous
        else:
            rot = axis_rotation(task.direction, task._axis_index)
            self.base_pose = pin.SE3(rot, task.position).homogeneous
        if task.kind == "axis" and not self.spin_free:  # strips narrower than a cell
            self.fragment_points = FRAGMENT_POINTS
            self.fragment_radius = FRAGMENT_RADIUS
        self._junctions: list = []
        self._dual: bool | None = None
        self.cut_cells = 0
        self.polished = 0
        self.dropped = 0

    def is_complete_finder(self, kind: str) -> bool:
        """As the kinds say, unless the t axis holds a jump no refinement resolved."""
        return kind in self.complete_task_kinds and not self.unresolved_jumps

    def incomplete_reason(self, kind: str) -> str | None:
        """Why a kind this plugin is complete for is not complete at this target."""
        if kind not in self.complete_task_kinds or not self.unresolved_jumps:
            return None
        k = self.unresolved_jumps
        return (
            f"{k} place{'s' if k > 1 else ''} on the t axis hold{'' if k > 1 else 's'} a jump "
            "no refinement resolves (an exact singularity such as the shoulder's q2 = 0), "
            "so the sweep is not a complete finder at this target"
        )

    def completeness_bound(self, kind: str) -> str:
        """The pose (or spin-free axis) task's bound is its t axis, not the grid."""
        if kind == "pose":
            return POSE_BOUND
        return AXIS_BOUND if self.spin_free else SweepPlugin.completeness_bound(self, kind)

    # -- the grid -------------------------------------------------------------------
    def t_axis(self, n: int) -> tuple[NDArray[np.float64], bool]:
        """Values of the redundancy coordinate (joint range, or the full circle)."""
        if self.joint is not None and not self.spin_free:
            j = self.joint
            return np.linspace(self.robot.lower[j], self.robot.upper[j], n), bool(
                self.robot.periodic[j]
            )
        return np.linspace(-math.pi, math.pi, n), True

    def grid_axes(self, robot: Robot, n: int):
        """Pose: (t,); spin-free axis: (t over the circle, q7); else (spin, t).

        Spin over [−π, π], both ends included; q7 over its range, N values.
        """
        t, closed = self.t_axis(n)
        # per grid, not the memory estimate's coarse one: counters, and junctions (the
        # (spin, t) grid adds its rows' as it solves them)
        self.polished = self.dropped = self.cut_cells = 0
        self._junctions = []
        if self.task.kind == "pose":
            return [self._pose_axis(t)], [closed]
        if self.spin_free:
            j = self.joint
            q7 = np.linspace(robot.lower[j], robot.upper[j], n)
            u = self._pose_axis(t)
            # without collisions every q7 column is the same, and the columns are joined: one
            # junction per fold is enough; with them a column may collide there, so all
            columns = q7 if robot.collisions is not None else q7[:1]
            folds = self._folds(self._u_charts, ())
            self._fold_groups = {float(par[0]): groups for par, groups in folds}
            self._ribs = {}
            self._junctions = [
                (np.array([*par, v]), groups) for par, groups in folds for v in columns
            ]
            return [u, q7], [closed, bool(robot.periodic[j])]
        return [np.linspace(-math.pi, math.pi, n), t], [True, closed]

    def _pose_axis(self, grid: NDArray[np.float64]) -> NDArray[np.float64]:
        """The exact t axis of pose and spin-free axis tasks (at spin 0).

        The uniform grid plus every fold, limit crossing and refinement value.
        See :func:`~.analytic_limits.pose_axis`: between consecutive values every
        joint of every slot moves by at most the grid step; the slots on the axis
        are kept for :meth:`solve_grid`, and the axis per grid (memoised).
        """
        key = (float(grid[0]), float(grid[-1]), int(grid.size))
        if key not in self._axes:  # the memory estimate and the sweep ask for the same N
            step = float(grid[-1] - grid[0]) / max(grid.size - 1, 1)
            manifold = self.arm.charts(self.pose())
            t, q = pose_axis(self, manifold, grid, max_step=max(step, MIN_JOINT_STEP))
            self._axes[key] = (manifold, t, q, self.unresolved_jumps)
        self._u_charts, t, q, self.unresolved_jumps = self._axes[key]
        self._pose_samples = (t, q)
        self.axis_values = int(t.size)
        return t

    def coordinate_names(self, robot: Robot) -> list[str]:
        """Names of the grid axes (spin-free: t is the last joint's angle at spin 0)."""
        t = robot.joint_names[self.joint] if self.joint is not None else "swivel"
        if self.spin_free:
            return [f"{t} at spin 0", t]
        return [t] if self.task.kind == "pose" else ["spin", t]

    def pose(self, spin: float = 0.0) -> NDArray[np.float64]:
        """The task-frame pose at a spin about the tool axis (4×4)."""
        if self.task.kind == "pose":
            return self.base_pose
        axis = np.zeros(3)
        axis[self.task._axis_index] = spin
        out = self.base_pose.copy()
        out[:3, :3] = out[:3, :3] @ pin.exp3(axis)
        return out

    # -- evaluation -----------------------------------------------------------------
    @staticmethod
    def _slot(label: tuple[int, ...]) -> int:
        """Slot of a chart label: its three sign bits (0/1 or ±1; ``1`` sets a bit)."""
        e, s, w = (int(v) == 1 for v in label[:3])
        return 4 * e + 2 * s + w

    def _evaluate(self, manifold, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """All slots at values ``t`` (M,): shape (M, 8, 7), NaN where a slot has no point.

        When the arm's shoulder is an exact Euler triple (checked once, see
        :meth:`_check_dual`), the slots whose last bit is set are computed as
        the shoulder duals of their partners instead of by ssik (half the cost).
        """
        q = np.full((t.size, N_SLOTS, 7), np.nan)
        labels = self._labels(manifold)
        if self._dual is None:
            self._dual = self._check_dual(manifold, labels)
        for label in labels:
            slot = self._slot(label)
            if self._dual and slot & 1:
                continue
            chart = manifold.by_label(label)
            inside = np.zeros(t.size, dtype=bool)
            for a, b in chart.domain:  # evaluate only where the branch exists
                inside |= (t >= a) & (t <= b)
            if not inside.any():
                continue
            rows = np.flatnonzero(inside)
            v = np.asarray(chart.q(t[rows]), dtype=float).reshape(rows.size, 7)
            for s, values in (
                ((slot, v), (slot | 1, _shoulder_dual(v))) if self._dual else ((slot, v),)
            ):
                fill = np.isnan(q[rows, s, 0]) & ~np.isnan(values).any(axis=1)
                q[rows[fill], s] = values[fill]
        return q

    def _labels(self, manifold) -> list:
        """``manifold.labels()``, cached for the last manifold (ssik recomputes them)."""
        if getattr(self, "_labels_of", (None,))[0] is not manifold:
            self._labels_of = (manifold, manifold.labels())
        return self._labels_of[1]

    def _check_dual(self, manifold, labels) -> bool:
        """True when each slot with its last bit set is its partner's shoulder dual.

        Checked on ssik's own charts at up to three values inside each domain
        (to 1e-9 rad); any mismatch keeps ssik for every slot.
        """
        compared = 0
        for label in labels:
            slot = self._slot(label)
            if slot & 1:
                continue
            partner = next(
                (p for p in labels if self._slot(p) == slot | 1 and p[3:] == label[3:]), None
            )
            if partner is None:
                return False
            for a, b in manifold.by_label(label).domain:
                t = np.linspace(a, b, 5)[1:-1]
                qa = np.asarray(manifold.by_label(label).q(t), dtype=float).reshape(-1, 7)
                qb = np.asarray(manifold.by_label(partner).q(t), dtype=float).reshape(-1, 7)
                ok = ~(np.isnan(qa).any(axis=1) | np.isnan(qb).any(axis=1))
                if np.abs(wrap_to_pi(_shoulder_dual(qa[ok]) - qb[ok])).max(initial=0.0) > 1e-9:
                    return False
                compared += int(ok.sum())
        return compared > 0

    def _accept(self, q: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Wrap, shift into limits, check by FK, polish; True where a point is kept (in place)."""
        flat = q.reshape(-1, 7)
        ok = ~np.isnan(flat).any(axis=1)
        flat[ok] = wrap_to_pi(flat[ok])
        if self.within is not None:
            sub = flat[ok]
            inside = self.within(sub)
            flat[ok] = sub
            ok[np.flatnonzero(ok)[~inside]] = False
        idx = np.flatnonzero(ok)
        if idx.size:
            err = self.btask.errors(flat[idx])
            bad = idx[err > POLISH_ABOVE]
            if bad.size:
                ok[bad] = self._polish(flat, bad)
        return ok.reshape(q.shape[:-1])

    def _polish(self, flat: NDArray[np.float64], rows: NDArray[np.intp]) -> NDArray[np.bool_]:
        """Newton-project ``flat[rows]`` onto the task; True where a point is kept (in place).

        A free joint's value (the t of a spin-free axis task, which may lie outside
        the joint's limits) is moved inside them for the projection, which would
        clip it there, and put back after: the task does not depend on it.
        """
        from ...kinematics.batch_task import newton_project

        start = flat[rows].copy()
        free = list(self.free_joints)
        start[:, free] = np.clip(start[:, free], self.robot.lower[free], self.robot.upper[free])
        proj = newton_project(self.btask, start, tol=1e-13, max_step=1e-3, max_distance=1e-3)
        good = proj.converged & (self.btask.errors(proj.q) <= ACCEPT_ERROR)
        good &= self.robot.within_limits(proj.q)
        proj.q[:, free] = flat[rows][:, free]
        flat[rows[good]] = proj.q[good]
        self.polished += int(good.sum())
        self.dropped += int((~good).sum())
        return good

    def forward(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Task-frame positions [m], shape (P, 3) (the orientation is checked by FK in solve)."""
        return self.kin.placements(np.asarray(q, dtype=float).reshape(-1, 7))[1]

    def solve(self, target: NDArray[np.float64], params: NDArray[np.float64]) -> Solutions:
        """Every slot at M grid values: (t,) for a pose task, (spin, t) for an axis task.

        A spin-free axis task takes the grid's (t, q7) instead (see :meth:`grid_axes`).
        """
        params = np.asarray(params, dtype=float).reshape(-1, 1 if self.task.kind == "pose" else 2)
        if self.spin_free:
            j = self.joint
            q = self._evaluate(self.arm.charts(self.pose()), params[:, 0])
            valid = self._accept(q)
            q[..., j] = params[:, 1:]
            inside = (params[:, 1] >= self.robot.lower[j]) & (params[:, 1] <= self.robot.upper[j])
            return Solutions(q, valid & inside[:, None], np.zeros((params.shape[0], 0)))
        q = np.full((params.shape[0], N_SLOTS, 7), np.nan)
        spins = np.zeros(params.shape[0]) if self.task.kind == "pose" else params[:, 0]
        for s in np.unique(spins):
            rows = np.flatnonzero(spins == s)
            q[rows] = self._evaluate(self.arm.charts(self.pose(float(s))), params[rows, -1])
        valid = self._accept(q)
        return Solutions(q, valid, np.zeros((params.shape[0], 0)))

    def solve_grid(self, target, axes, out=None) -> GridSolutions:
        """Rows of the grid: the exact t axis, (t, q7) blocks, or spun poses.

        Pose: the exact t axis; spin-free axis: (t, q7) blocks; (spin, t) axis:
        one spun pose and its fold junctions per row.
        """
        if self.spin_free:
            return self._spin_free_grid(axes)
        t = np.asarray(axes[-1], dtype=float)
        spins = [0.0] if self.task.kind == "pose" else [float(s) for s in axes[0]]
        blocks = []
        for s in spins:
            manifold = self.arm.charts(self.pose(s))
            blocks.append(self._on_axis(t) if self.task.kind == "pose" else None)
            if blocks[-1] is None:
                blocks[-1] = self._evaluate(manifold, t)
            if self.task.kind == "axis":
                self._junctions += self._folds(manifold, (s,))
            elif not self._junctions:
                self._junctions = self._folds(manifold, ())
        q = np.concatenate(blocks)
        valid = self._accept(q)
        shape = tuple(len(a) for a in axes)
        if self.task.kind == "axis":  # the pose axis has its limit crossings (pose_axis)
            cut = self._cut_limit_crossings(
                q.reshape(*shape, N_SLOTS, 7), valid.reshape(*shape, N_SLOTS), axes
            )
            valid &= ~cut.reshape(-1, N_SLOTS)  # both cells dropped (docs/methods/sweep.md, bounds)
        cells = np.flatnonzero(valid.any(axis=1))
        return GridSolutions(shape, np.zeros((0, q.shape[0]), bool), cells, q[cells], valid[cells])

    def _spin_free_grid(self, axes) -> GridSolutions:
        """The (t, q7) block of a spin-free axis task (:func:`.analytic_spin.spin_free_grid`)."""
        return spin_free_grid(self, axes, ACCEPT_ERROR)

    def _on_axis(self, t: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The slots :meth:`_pose_axis` computed at values ``t`` (a copy), or None."""
        samples = getattr(self, "_pose_samples", None)
        if samples is None:
            return None
        axis, q = samples
        rows = np.clip(np.searchsorted(axis, t), 0, axis.size - 1)
        if not np.array_equal(axis[rows], t):
            return None
        return q[rows].copy()

    def _cut_limit_crossings(self, q, valid, axes) -> NDArray[np.bool_]:
        """Grid links through the joint limits (:func:`~.analytic_gaps.cut_limit_crossings`)."""
        return cut_limit_crossings(self, q, valid, axes)

    # -- folds ----------------------------------------------------------------------
    def _folds(self, manifold, row: tuple[float, ...]) -> list:
        """Fold points of one pose (:func:`~.analytic_gaps.fold_points`)."""
        return fold_points(self, manifold, row)

    def junctions(self, target):
        """The fold points found while solving the grid, with the slot pairs that meet."""
        return list(self._junctions)

    def junction_points(self, target, params, count):
        """A rib on both slots of each pair at a fold: ``t_fold ± D u²`` (D = 4 spacings).

        Spin-free axis task: the rib at spin 0 is the same in every q7 column (computed
        once per fold), with q7 set to the junction's column.

        Returns:
            Shape (G, count, 7), one set per slot pair of the junction; points
            that fail the FK check are NaN (the refinement drops them).
        """
        params = np.asarray(params, dtype=float)
        if self.spin_free:
            e = float(params[0])
            if (e, count) not in self._ribs:
                self._ribs[e, count] = self._rib(self._u_charts, e, self._fold_groups[e], count)
            out = self._ribs[e, count].copy()
            out[np.isfinite(out).all(axis=-1), self.joint] = params[1]
            return out
        groups = next(gs for p, gs in self._junctions if np.array_equal(p, params))
        spin = float(params[0]) if params.size == 2 else 0.0
        return self._rib(self.arm.charts(self.pose(spin)), float(params[-1]), groups, count)

    def _rib(self, manifold, e: float, groups, count: int) -> NDArray[np.float64]:
        """The rib of :meth:`junction_points` at fold ``e`` of ``manifold``: (G, count, 7)."""
        k = max(1, min(MAX_RIB, count // 2))
        depth = 4.0 * 2.0 * math.pi / max(count, 8)
        u = np.linspace(0.0, 1.0, k) ** 2
        out = np.full((len(groups), count, 7), np.nan)
        for g, pair in enumerate(groups):
            for i, slot in enumerate(pair):
                for sign in (1.0, -1.0):
                    q = self._evaluate(manifold, e + sign * depth * u)[:, slot]
                    if np.isfinite(q[1:]).all() or sign < 0:
                        out[g, i * k : (i + 1) * k] = q
                        break
        ok = self._accept(out.reshape(-1, 1, 7)).reshape(len(groups), count)
        out[~ok] = np.nan
        return out

    def refine_points(self, target, grid, spacing):
        """Pose task: close the gaps along each branch (:func:`~.analytic_gaps.gap_points`)."""
        return gap_points(self, grid, spacing)

    def warnings(self, target: NDArray[np.float64]) -> list[str]:
        """Points polished or dropped near folds; jumps the t axis could not resolve."""
        out = []
        if self.dropped:
            out.append(f"{self.dropped} closed-form points near folds failed FK polishing, dropped")
        if self.unresolved_jumps:
            out.append(
                self.incomplete_reason(self.task.kind) + ": the branches are not glued there"
            )
        return out
