"""Tasks: a residual f(q) ∈ R^m that vanishes on the self-motion manifold.

Three kinds, behind the small base class :class:`Task`:

- :class:`PositionTask` (m = 3): a frame's origin at a point.
- :class:`PoseTask` (m = 6): a frame at a position and orientation.
- :class:`AxisTask` (m = 5): a frame's origin at a point and one of its axes
  along a direction; the tool may spin about that axis (welding, drilling,
  spraying).

Jacobians are exact (Pinocchio frame Jacobians in ``LOCAL_WORLD_ALIGNED``) and
tested against finite differences. The manifold dimension at q is
r = n − rank J(q).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter, InvalidTarget, NotRedundant
from .robot import Robot
from .tree import check_task_frame

__all__ = [
    "AxisTask",
    "MAX_TARGET_MAGNITUDE",
    "PoseTask",
    "PositionTask",
    "TASK_KINDS",
    "Task",
    "make_task",
    "task_from_dict",
]

#: Relative singular-value threshold for the rank of a task Jacobian.
RANK_RTOL = 1e-8
#: Largest target coordinate accepted [m / rad]: squares of residuals must stay finite
#: in float64 (|x| < 1.3e154), with room for sums over coordinates.
MAX_TARGET_MAGNITUDE = 1e150


def _finite_vector(values: ArrayLike, length: int, what: str) -> NDArray[np.float64]:
    try:
        v = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidTarget(values, what) from err
    if v.shape != (length,):
        raise InvalidTarget(_plain(values), f"{what} ({length} numbers, got {v.size})")
    if not np.all(np.isfinite(v)):
        raise InvalidTarget(_plain(values), f"{what} with finite numbers (no NaN or inf)")
    if np.max(np.abs(v)) > MAX_TARGET_MAGNITUDE:
        raise InvalidTarget(
            _plain(values),
            f"{what} with numbers of magnitude ≤ {MAX_TARGET_MAGNITUDE:g} "
            "(beyond, residual norms overflow float64)",
        )
    return v


def _plain(values: ArrayLike) -> object:
    try:
        return [float(x) for x in np.asarray(values, dtype=float).reshape(-1)]
    except (TypeError, ValueError):
        return values


class Task(ABC):
    """A task on one frame of a robot: residual f(q) ∈ R^m and Jacobian J(q) ∈ R^{m×n}.

    Subclasses set ``kind`` and ``dim`` and implement :meth:`residual_and_jacobian`
    and :meth:`target_numbers`.

    Attributes:
        robot: the robot.
        frame: the task frame (the robot's default tool frame when not given).
    """

    kind: ClassVar[str]
    dim: ClassVar[int]
    #: What ``--target`` takes, for messages.
    target_help: ClassVar[str]

    def __init__(self, robot: Robot, frame: str | None = None) -> None:
        if not isinstance(robot, Robot):
            raise InvalidParameter("robot", robot, "a Robot (smm_pin.load_robot('dh5'), …)")
        self.robot = robot
        self.frame = robot.default_frame if frame is None else frame
        self._fid = robot.frame_id(self.frame)
        check_task_frame(robot.model, self._fid)  # every joint moves it (tree.py)
        if robot.nq <= self.dim:
            raise NotRedundant(robot.name, robot.nq, self.kind, self.dim)

    @abstractmethod
    def residual_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Residual (m,) and Jacobian (m, n) at configuration q (n,), one kinematics pass."""

    @abstractmethod
    def target_numbers(self) -> list[float]:
        """The target as the numbers ``--target`` takes."""

    def residual(self, q: ArrayLike) -> NDArray[np.float64]:
        """Residual f(q), shape (m,) [m for positions, rad for angles]."""
        return self.residual_and_jacobian(q)[0]

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Jacobian df/dq, shape (m, n)."""
        return self.residual_and_jacobian(q)[1]

    def error(self, q: ArrayLike) -> float:
        """Distance from satisfying the task: ‖f(q)‖ (subclasses may be stricter)."""
        return float(np.linalg.norm(self.residual(q)))

    def error_given_residual(self, q: ArrayLike, f: NDArray[np.float64]) -> float:
        """:meth:`error` at q when f = f(q) is already known (saves a kinematics pass).

        Args:
            q: configuration (n,).
            f: the residual at q, (m,).
        """
        return float(np.sqrt(f @ f))

    def errors(self, qs: ArrayLike) -> NDArray[np.float64]:
        """:meth:`error` of each row of ``qs`` (P, n), shape (P,)."""
        qs = np.asarray(qs, dtype=float)
        n = self.robot.nq
        if qs.ndim != 2 or qs.shape[1] != n:
            raise InvalidParameter("configurations shape", qs.shape, f"(P, {n})")
        return np.array([self.error(q) for q in qs])

    def rank(self, q: ArrayLike) -> int:
        """Numerical rank of J(q) (singular values above ``RANK_RTOL`` × the largest)."""
        s = np.linalg.svd(self.jacobian(q), compute_uv=False)
        return int(np.sum(s > RANK_RTOL * max(s[0], 1e-300)))

    def manifold_dimension(self, q: ArrayLike) -> int:
        """Local dimension r = n − rank J(q) of the self-motion manifold through q."""
        return self.robot.nq - self.rank(q)

    @property
    def redundancy(self) -> int:
        """Generic manifold dimension n − m."""
        return self.robot.nq - self.dim

    def to_dict(self) -> dict:
        """JSON-ready description, inverted by :func:`task_from_dict`."""
        return {"kind": self.kind, "frame": self.frame, "target": self.target_numbers()}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(frame={self.frame!r}, target={self.target_numbers()})"


class PositionTask(Task):
    """The origin of ``frame`` at a point (m = 3).

    Args:
        robot: the robot.
        target: position [m], shape (3,).
        frame: task frame (default tool frame when None).
    """

    kind = "position"
    dim = 3
    target_help = "a position x y z [m]"

    def __init__(self, robot: Robot, target: ArrayLike, frame: str | None = None) -> None:
        self.position = _finite_vector(target, 3, self.target_help)
        super().__init__(robot, frame)

    def residual_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Residual p(q) − p* [m] (3,) and dp/dq (3, n)."""
        # = robot.frame_jacobian(q, self.frame) without the placement copy (hot path)
        position, jac = self.robot._translation_jacobian(q, self.robot.frame_id(self.frame))
        return position - self.position, jac[:3]

    def target_numbers(self) -> list[float]:
        """``[x, y, z]``."""
        return [float(v) for v in self.position]


class PoseTask(Task):
    """``frame`` at a position and orientation (m = 6).

    The residual is ``[p(q) − p*, log3(R*ᵀ R(q))]``: metres, then radians
    (the rotation error in the tool frame).

    Args:
        robot: the robot.
        target: ``[x, y, z, roll, pitch, yaw]`` ([m], [rad], fixed-axis RPY as in URDF),
            a 4×4 homogeneous matrix, or a ``pinocchio.SE3``.
        frame: task frame (default tool frame when None).
    """

    kind = "pose"
    dim = 6
    target_help = "a pose x y z roll pitch yaw [m, rad]"

    def __init__(self, robot: Robot, target: ArrayLike | pin.SE3, frame: str | None = None) -> None:
        if isinstance(target, pin.SE3):
            self.placement = target.copy()
        else:
            arr = np.asarray(target, dtype=float) if not isinstance(target, str) else None
            if arr is not None and arr.shape == (4, 4) and np.all(np.isfinite(arr)):
                self.placement = pin.SE3(arr[:3, :3], arr[:3, 3])
            else:
                v = _finite_vector(target, 6, self.target_help)
                self.placement = pin.SE3(pin.rpy.rpyToMatrix(*v[3:]), v[:3])
        super().__init__(robot, frame)

    def residual_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Residual (6,) and Jacobian (6, n)."""
        placement, jac = self.robot.frame_jacobian(q, self.frame)
        r = placement.rotation
        r_err = self.placement.rotation.T @ r
        e_rot = pin.log3(r_err)
        # d/dt log3(R*ᵀR) = Jlog3 · ω_local, ω_local = Rᵀ ω_world.
        j_rot = pin.Jlog3(r_err) @ r.T @ jac[3:]
        f = np.concatenate([placement.translation - self.placement.translation, e_rot])
        return f, np.vstack([jac[:3], j_rot])

    def target_numbers(self) -> list[float]:
        """``[x, y, z, roll, pitch, yaw]``."""
        rpy = pin.rpy.matrixToRpy(self.placement.rotation)
        return [float(v) for v in np.concatenate([self.placement.translation, rpy])]


_AXES = {"x": 0, "y": 1, "z": 2}


class AxisTask(Task):
    """Origin of ``frame`` at a point and one tool axis along a direction (m = 5).

    With u(q) the tool axis in the world and d the target direction, the
    residual is ``[p(q) − p*, e1·u, e2·u]`` where (e1, e2, d) is orthonormal.
    It also vanishes at u = −d, so :meth:`error` measures ``‖u − d‖`` and
    configurations with the axis reversed are not on the manifold.

    Args:
        robot: the robot.
        target: ``[x, y, z, dx, dy, dz]``: position [m] and direction (normalised).
        frame: task frame (default tool frame when None).
        tool_axis: which axis of the frame points along d: ``"x"``, ``"y"`` or ``"z"``.
    """

    kind = "axis"
    dim = 5
    target_help = "a position and a direction x y z dx dy dz"

    def __init__(
        self, robot: Robot, target: ArrayLike, frame: str | None = None, tool_axis: str = "z"
    ) -> None:
        v = _finite_vector(target, 6, self.target_help)
        norm = np.linalg.norm(v[3:])
        if norm < 1e-9:
            raise InvalidTarget(_plain(target), "a non-zero direction dx dy dz")
        if tool_axis not in _AXES:
            raise InvalidParameter("tool axis", tool_axis, "one of x, y, z")
        self.position = v[:3]
        self.direction = v[3:] / norm
        self.tool_axis = tool_axis
        # Orthonormal e1, e2 perpendicular to d.
        helper = np.eye(3)[int(np.argmin(np.abs(self.direction)))]
        e1 = np.cross(self.direction, helper)
        e1 /= np.linalg.norm(e1)
        self._perp = np.vstack([e1, np.cross(self.direction, e1)])
        # u × e = Σ_i u_i (e_i × e): the rows u × e1, u × e2 as one product (6, 3) @ u
        self._cross_rows = np.vstack([np.cross(np.eye(3), e).T for e in self._perp])
        self._axis_index = _AXES[tool_axis]
        super().__init__(robot, frame)

    def _axis(self, rotation: NDArray[np.float64]) -> NDArray[np.float64]:
        return rotation[:, _AXES[self.tool_axis]]

    def residual_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Residual (5,) and Jacobian (5, n)."""
        placement, jac = self.robot.frame_jacobian(q, self.frame)
        u = placement.rotation[:, self._axis_index]
        # du/dt = ω × u, so d(e·u)/dt = (u × e) · ω; filled in place (hot path)
        out = np.empty((5, jac.shape[1]))
        out[:3] = jac[:3]
        np.matmul((self._cross_rows @ u).reshape(2, 3), jac[3:], out=out[3:])
        f = np.empty(5)
        np.subtract(placement.translation, self.position, out=f[:3])
        np.matmul(self._perp, u, out=f[3:])
        return f, out

    def error(self, q: ArrayLike) -> float:
        """‖[p(q) − p*, u(q) − d]‖: zero only with the axis pointing along d, not against."""
        placement = self.robot.frame_placement(q, self.frame)
        u = self._axis(placement.rotation)
        e = np.concatenate([placement.translation - self.position, u - self.direction])
        return math.sqrt(e @ e)  # = np.linalg.norm(e) (its 1-D path is sqrt(e·e))

    def error_given_residual(self, q: ArrayLike, f: NDArray[np.float64]) -> float:
        """:meth:`error` (the residual cannot tell a reversed axis, so recompute)."""
        return self.error(q)

    def target_numbers(self) -> list[float]:
        """``[x, y, z, dx, dy, dz]``."""
        return [float(v) for v in np.concatenate([self.position, self.direction])]

    def to_dict(self) -> dict:
        """JSON-ready description, with the tool axis."""
        return {**super().to_dict(), "tool_axis": self.tool_axis}


#: Task kinds by name.
TASK_KINDS: dict[str, type[Task]] = {
    PositionTask.kind: PositionTask,
    PoseTask.kind: PoseTask,
    AxisTask.kind: AxisTask,
}


def make_task(
    robot: Robot,
    kind: str,
    target: Sequence[float] | ArrayLike,
    frame: str | None = None,
    **options: str,
) -> Task:
    """Build a task by kind name.

    Args:
        robot: the robot.
        kind: ``position``, ``pose`` or ``axis``.
        target: the numbers the kind takes (see each class).
        frame: task frame (the robot's default tool frame when None).
        **options: kind-specific options (``tool_axis`` for ``axis``).

    Returns:
        The task.
    """
    cls = TASK_KINDS.get(kind)
    if cls is None:
        raise InvalidParameter("task kind", kind, f"one of {', '.join(sorted(TASK_KINDS))}")
    return cls(robot, target, frame, **options)


def task_from_dict(robot: Robot, spec: dict) -> Task:
    """Rebuild a task from :meth:`Task.to_dict` output."""
    options = {k: v for k, v in spec.items() if k not in ("kind", "frame", "target")}
    return make_task(robot, spec["kind"], spec["target"], spec.get("frame"), **options)
