"""Robots: a URDF loaded into Pinocchio, with joint limits and periodic joints.

A :class:`Robot` wraps a Pinocchio model whose every coordinate is one joint
angle [rad] (or one length [m] for a prismatic joint). URDF ``continuous``
joints, which Pinocchio would give two coordinates (cos, sin), are rewritten
as revolute joints on the circle before loading. A joint is *periodic* when
it has no limits or its range spans at least 2π; periodic coordinates are
kept in [−π, π) and distances between configurations wrap around.

Robots come from :func:`~smm_pin.kinematics.catalog.load_robot`: the built-in
``dh5`` arm of the paper, a robot of the example-robot-data package by name, a
URDF path, or a URDF string (:meth:`Robot.from_urdf_string`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    FrameNotFound,
    InvalidParameter,
    MalformedUrdf,
    UnsupportedJoint,
)
from .angles import wrap, wrap_to_pi, wrapped_delta
from .pin_data import new_data
from .tree import default_tool_frame
from .urdf import captured_stderr, rewrite_urdf

if TYPE_CHECKING:  # the collision package is imported when a model is asked for
    from ..collision import CollisionModel

__all__ = ["Robot"]

_PERIODIC_RANGE_TOL = 1e-6  # a range of 2π minus this still counts as a full turn


class Robot:
    """A serial robot for self-motion computations.

    Use :func:`~smm_pin.kinematics.catalog.load_robot` or :meth:`from_urdf_string` rather than the
    constructor.

    Attributes:
        name: robot name (``dh5``, an example-robot-data name, or the URDF's).
        model: the Pinocchio model (locked joints removed), nq == nv == n.
        data: Pinocchio data for ``model`` (created on first use, within the memory
            budget: :mod:`smm_pin.kinematics.pin_data`).
        urdf: the URDF text the model was built from (continuous joints rewritten).
        package_dirs: folders that resolve ``package://`` mesh URIs.
        default_frame: the tool frame tasks use when none is given.
        source: how the robot was named (``dh5``, ``panda``, a path); with
            ``locked_joints`` it rebuilds the same robot via
            :func:`~smm_pin.kinematics.catalog.load_robot`.
        locked_joints: names of the locked joints.
        srdf: the robot's own SRDF file (disabled collision pairs), or None.
        collisions: the :class:`~smm_pin.collision.CollisionModel` that
            :meth:`feasible` checks, or None (no collision checks, the default).
    """

    def __init__(
        self,
        name: str,
        urdf: str,
        *,
        source: str,
        package_dirs: Sequence[str] = (),
        default_frame: str | None = None,
        locked_joints: Sequence[str] = (),
    ) -> None:
        locked_joints = _joint_names(locked_joints)
        xml, kinds, renamed = rewrite_urdf(urdf, source, locked_joints)
        with captured_stderr() as said:
            try:
                full = pin.buildModelFromXML(xml)
            except (RuntimeError, ValueError) as err:
                failure = err
            else:
                failure = None
        if failure is not None:  # urdfdom's own first "Error:" line says what is wrong
            said_lines = [ln.strip() for ln in said() if ln.strip().startswith("Error:")]
            reason = said_lines[0][len("Error:") :].strip() if said_lines else ""
            first = str(failure).strip().splitlines()[0]
            raise MalformedUrdf(source, f"{first} ({reason})" if reason else first) from failure
        for jname, kind in kinds.items():
            if kind not in ("revolute", "continuous", "prismatic"):
                if jname not in locked_joints:
                    raise UnsupportedJoint(jname, kind)
        movable = [full.names[i] for i in range(1, full.njoints)]
        user_name = {new: old for old, new in renamed.items()}
        movable = [user_name.get(j, j) for j in movable]
        unknown = [j for j in locked_joints if j not in movable]
        if unknown:
            raise InvalidParameter("locked joint", unknown[0], f"one of {movable}")
        if locked_joints and set(locked_joints) >= set(movable):
            raise InvalidParameter(
                "locked joints",
                list(locked_joints),
                f"at most {len(movable) - 1} of the {len(movable)} movable joints "
                f"({', '.join(movable)}): at least one must move",
            )
        if locked_joints:
            ids = [full.getJointId(renamed.get(j, j)) for j in locked_joints]
            q_ref = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
            self.model = pin.buildReducedModel(full, ids, q_ref)
        else:
            self.model = full
        if self.model.nq != self.model.nv or self.model.nq == 0:
            raise MalformedUrdf(
                source, f"nq={self.model.nq}, nv={self.model.nv}: need nq == nv > 0"
            )
        self._data: pin.Data | None = None  # created on first use (pin_data.new_data)
        self.srdf: str | None = None
        self.collisions: CollisionModel | None = None
        self.name = name
        self.urdf = xml
        self.source = source
        self.package_dirs = [str(p) for p in package_dirs]
        self.locked_joints = tuple(locked_joints)
        self.joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.joint_kinds = [
            "prismatic" if kinds.get(j) == "prismatic" else "revolute" for j in self.joint_names
        ]
        lo = np.array(self.model.lowerPositionLimit, dtype=float)
        hi = np.array(self.model.upperPositionLimit, dtype=float)
        rev = np.array([k == "revolute" for k in self.joint_kinds])
        unlimited = ~np.isfinite(lo) | ~np.isfinite(hi) | (lo >= hi)
        full_turn = (hi - lo) >= 2 * math.pi - _PERIODIC_RANGE_TOL
        self.periodic = rev & (unlimited | full_turn)
        self.continuous = np.array([kinds.get(j) == "continuous" for j in self.joint_names])
        if np.any(~self.periodic & unlimited):
            bad = self.joint_names[int(np.argmax(~self.periodic & unlimited))]
            raise MalformedUrdf(source, f"prismatic joint {bad!r} has no finite limits")
        self._all_periodic = bool(self.periodic.all())
        self._none_periodic = not bool(self.periodic.any())
        self._q_shape = (int(self.model.nq),)
        self.lower = np.where(self.periodic, -math.pi, lo)
        self.upper = np.where(self.periodic, math.pi, hi)
        self.frames = [f.name for f in self.model.frames]
        # A name may belong to several frames (a fixed joint and its child body in some
        # URDFs): prefer the body frame, else the first one.
        self._frame_ids: dict[str, int] = {}
        for i, f in enumerate(self.model.frames):
            if f.name not in self._frame_ids or f.type == pin.FrameType.BODY:
                self._frame_ids.setdefault(f.name, i)
                if f.type == pin.FrameType.BODY:
                    self._frame_ids[f.name] = i
        if default_frame is None:  # the chain's tip, or refused on a branched tree
            default_frame = default_tool_frame(self.model)
        self.default_frame = self._check_frame(default_frame)

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_urdf_string(
        cls,
        urdf: str,
        *,
        frame: str | None = None,
        locked_joints: Sequence[str] = (),
        package_dirs: Sequence[str] = (),
    ) -> Robot:
        """Build a robot from URDF text.

        Args:
            urdf: the URDF document.
            frame: default tool frame (a chain's tip when None; a branched tree needs one:
                :mod:`smm_pin.kinematics.tree`).
            locked_joints: joints to lock at their neutral value (clipped to limits).
            package_dirs: folders that resolve ``package://`` URIs of meshes.

        Returns:
            The robot; its ``source`` is ``"<string>"``.
        """
        name = _robot_name(urdf)
        return cls(
            name,
            urdf,
            source="<string>",
            package_dirs=package_dirs,
            default_frame=frame,
            locked_joints=locked_joints,
        )

    # -- shape ----------------------------------------------------------------------
    @property
    def data(self) -> pin.Data:
        """Pinocchio data for :attr:`model`, created on first use within the memory budget."""
        if self._data is None:
            self._data = new_data(self.model)
        return self._data

    @property
    def nq(self) -> int:
        """Number of joint coordinates n."""
        return int(self.model.nq)

    def frame_id(self, frame: str | None = None) -> int:
        """Pinocchio index of a frame (the default tool frame when None)."""
        return self._frame_ids[self._check_frame(frame or self.default_frame)]

    def _check_frame(self, frame: str) -> str:
        if not isinstance(frame, str):
            raise InvalidParameter("frame", frame, f"a frame name, one of {self.frames[:12]}…")
        if frame not in self._frame_ids:
            raise FrameNotFound(frame, self.frames)
        return frame

    # -- configurations -------------------------------------------------------------
    def wrap(self, q: ArrayLike) -> NDArray[np.float64]:
        """Wrap the periodic coordinates of ``q`` (shape (..., n)) to [−π, π)."""
        if self._all_periodic:  # fast path: no mask indexing (hot in Newton loops)
            return wrap_to_pi(q)
        if self._none_periodic:  # nothing to wrap: a float copy
            return np.array(q, dtype=float)
        return wrap(q, self.periodic)

    def delta(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """Shortest difference ``a − b`` with wrap-around, shapes (..., n)."""
        if self._all_periodic:
            return wrap_to_pi(np.subtract(a, b, dtype=float))
        if self._none_periodic:
            return np.subtract(a, b, dtype=float)
        return wrapped_delta(a, b, self.periodic)

    def distance(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
        """Joint-space distance with wrap-around, shapes (..., n) → (...)."""
        return np.linalg.norm(self.delta(a, b), axis=-1)

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> NDArray[np.bool_]:
        """True where the bounded coordinates of ``q`` (shape (..., n)) are inside limits."""
        q = np.asarray(q, dtype=float)
        ok = (q >= self.lower - tol) & (q <= self.upper + tol)
        return np.all(ok | self.periodic, axis=-1)

    def feasible(self, q: ArrayLike, tol: float = 1e-9) -> NDArray[np.bool_]:
        """True where ``q`` (shape (..., n)) is within limits and collision-free.

        Collision-free means :attr:`collisions` reports it free (clearance
        included); with no collision model only the limits are checked.
        """
        q = np.asarray(q, dtype=float)
        ok = np.asarray(self.within_limits(q, tol))
        if self.collisions is None or not np.any(ok):
            return ok
        flat = q.reshape(-1, self.nq)
        free = np.zeros(len(flat), dtype=bool)
        inside = ok.reshape(-1)
        free[inside] = self.collisions.is_free(flat[inside])
        return free.reshape(ok.shape)

    def random_configurations(self, count: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """Uniform samples of the joint box, shape (count, n)."""
        return rng.uniform(self.lower, self.upper, size=(count, self.nq))

    def reference_configuration(self) -> NDArray[np.float64]:
        """Pinocchio's neutral configuration clipped to limits, shape (n,)."""
        return np.clip(pin.neutral(self.model), self.lower, self.upper)

    # -- kinematics -----------------------------------------------------------------
    def _q(self, q: ArrayLike) -> NDArray[np.float64]:
        q = np.asarray(q, dtype=float)
        if q.shape != self._q_shape:
            raise InvalidParameter("configuration shape", q.shape, f"({self.nq},)")
        return q

    def frame_placement(self, q: ArrayLike, frame: str | None = None) -> pin.SE3:
        """World placement of a frame.

        Args:
            q: configuration, shape (n,) [rad / m].
            frame: frame name (the default tool frame when None).

        Returns:
            The frame's placement in the world (``.translation`` [m], ``.rotation``).
        """
        fid = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return self.data.oMf[fid].copy()

    def frame_position(self, q: ArrayLike, frame: str | None = None) -> NDArray[np.float64]:
        """World position of a frame [m], shape (3,)."""
        return self.frame_placement(q, frame).translation.copy()

    def frame_jacobian(
        self, q: ArrayLike, frame: str | None = None
    ) -> tuple[pin.SE3, NDArray[np.float64]]:
        """Placement and 6×n Jacobian of a frame, in ``LOCAL_WORLD_ALIGNED``.

        Rows 0–2 are dp/dq [m/rad], rows 3–5 the angular velocity in the world
        frame per joint rate [rad/rad]. One kinematics pass computes both.

        Args:
            q: configuration, shape (n,).
            frame: frame name (the default tool frame when None).

        Returns:
            The frame placement and its Jacobian (6, n).
        """
        fid = self.frame_id(frame)
        # computeFrameJacobian runs forward kinematics and one frame Jacobian, much
        # cheaper than all joint Jacobians, and stores the frame placement in
        # data.oMf[fid] (oMi[parent] * placement): copy it rather than recompute it.
        jac = pin.computeFrameJacobian(
            self.model, self.data, self._q(q), fid, pin.LOCAL_WORLD_ALIGNED
        )
        return self.data.oMf[fid].copy(), jac

    def _translation_jacobian(
        self, q: ArrayLike, fid: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`frame_jacobian` for a frame index, returning only the origin [m] (3,).

        The hot path of position tasks: no placement copy. Same kinematics pass
        and values as :meth:`frame_jacobian`.
        """
        jac = pin.computeFrameJacobian(
            self.model, self.data, self._q(q), fid, pin.LOCAL_WORLD_ALIGNED
        )
        return self.data.oMf[fid].translation, jac

    def describe(self) -> dict:
        """Summary for ``smm info``: joints, limits, periodic flags, frames."""
        return {
            "robot": self.name,
            "source": self.source,
            "nq": self.nq,
            "default_frame": self.default_frame,
            "locked_joints": list(self.locked_joints),
            "joints": [
                {
                    "name": j,
                    "kind": k,
                    "lower": float(lo),
                    "upper": float(hi),
                    "periodic": bool(p),
                }
                for j, k, lo, hi, p in zip(
                    self.joint_names,
                    self.joint_kinds,
                    self.lower,
                    self.upper,
                    self.periodic,
                    strict=True,
                )
            ],
            "frames": list(self.frames),
        }

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, frame={self.default_frame!r})"


def _joint_names(names: object) -> tuple[str, ...]:
    """Locked joint names as a tuple of strings, or InvalidParameter."""
    if isinstance(names, str) or not isinstance(names, (list, tuple)):
        raise InvalidParameter("locked_joints", names, "a list of joint names")
    if not all(isinstance(n, str) for n in names):
        raise InvalidParameter("locked_joints", list(names), "a list of joint names (strings)")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InvalidParameter("locked joint", twice[0], "each joint named once (given twice)")
    return tuple(names)


def _robot_name(urdf: str) -> str:
    try:
        return ET.fromstring(urdf).get("name") or "robot"
    except ET.ParseError as err:
        raise MalformedUrdf("<string>", f"not well-formed XML ({err})") from err
