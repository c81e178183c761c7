"""Batched kinematics: FK, frame Jacobians and Newton projection for B configurations at once.

Pinocchio evaluates one configuration per call; from Python the call overhead
(about 10 µs for FK + Jacobian) dominates. This module evaluates a block of B
configurations in one vectorised NumPy pass, with the same numbers as Pinocchio
(tested to 1e-12). It is derived once from the Pinocchio model:

- every joint's parent, its constant placement in the parent joint frame
  (``model.jointPlacements``) and its axis (the joint's motion subspace S);
  revolute joints rotate about the axis through the joint origin, prismatic
  joints translate along it; fixed joints are already merged into placements
  by Pinocchio; trees are supported (each frame uses its own support chain);
- the task frame's parent joint and placement (``model.frames``).

Classes and functions (``Q`` is always (B, n), joint coordinates [rad / m]):

- :class:`BatchKinematics` ``(robot, frame=None)``:
  ``placements(Q) -> (R (B, 3, 3), p (B, 3))`` and
  ``frame_jacobian(Q) -> (R, p, J (B, 6, n))`` in ``LOCAL_WORLD_ALIGNED``
  (rows 0–2 dp/dq [m/rad], rows 3–5 world angular velocity per joint rate),
  exactly like :meth:`smm_pin.kinematics.robot.Robot.frame_jacobian` row by row.
- the task residuals, Jacobians and batched Newton projection built on it live in
  :mod:`smm_pin.kinematics.batch_task` (:class:`~smm_pin.kinematics.batch_task.BatchTask`,
  :func:`~smm_pin.kinematics.batch_task.newton_project`).

Cost: one FK + Jacobian is about 0.5 µs per configuration for blocks of
10³–10⁴ (dh5, 5 joints, on a 2-core Xeon); a Newton step with the solve about
1.5 µs.

Layout: inside, arrays keep the batch axis last ("structure of arrays":
rotations (3, 3, B), Jacobians (m, n, B)), so each operation is one long
contiguous NumPy loop; the private ``_soa`` methods take and return that
layout (q as (n, B)) for callers that iterate, like the cellular automaton.

Example:
    >>> import numpy as np
    >>> from smm_pin import PositionTask, load_robot
    >>> from smm_pin.kinematics.batch import BatchKinematics
    >>> from smm_pin.kinematics.batch_task import batch_task, newton_project
    >>> robot = load_robot("dh5")
    >>> task = PositionTask(robot, [0.2, 0.0, 0.3])
    >>> Q = robot.random_configurations(1000, np.random.default_rng(0))
    >>> R, p, J = BatchKinematics(robot).frame_jacobian(Q)   # (1000, 3, 3), (1000, 3), (1000, 6, 5)
    >>> proj = newton_project(batch_task(task), Q, max_step=0.5)   # 1000 projections at once
    >>> on_manifold = proj.q[proj.converged]                     # ‖f‖ ≤ 1e-11 each
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter, UnsupportedJoint
from .pin_data import new_data
from .robot import Robot

__all__ = ["BatchKinematics"]


def _skew(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross-product matrix [u]× of a vector u (3,), shape (3, 3)."""
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def _frame_with_z(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation E whose third column is the unit vector u."""
    helper = np.eye(3)[int(np.argmin(np.abs(u)))]
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def _const_times(c: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-block product F·C for F of shape (3, k, B) and constant C (k, l): (3, l, B)."""
    return c.T @ f  # broadcast: out[i] = Cᵀ F[i] → out[i, j, b] = Σ_l F[i, l, b] C[l, j]


def _as_slice(index: NDArray[np.intp]) -> NDArray[np.intp] | slice:
    """``index`` as a slice when it is a non-empty range a, a+1, …, else unchanged."""
    if index.size and np.array_equal(index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index


class BatchKinematics:
    """Vectorised forward kinematics and frame Jacobian of one frame of a robot.

    Internally every joint frame is re-oriented so that its axis is z (the constant
    change of basis folds into the next placement); a revolute joint then costs
    one small BLAS product and six elementwise operations per block. Arrays are
    kept "structure of arrays" (batch axis last) inside, and returned batch-first.

    Args:
        robot: the robot (its Pinocchio model is read once).
        frame: the frame (the robot's default tool frame when None).

    Attributes:
        robot: the robot.
        frame: the frame name.
        nq: number of coordinates n.
        support: indices of the coordinates that move the frame, root first.
    """

    def __init__(self, robot: Robot, frame: str | None = None) -> None:
        import pinocchio as pin

        model = robot.model
        self.robot = robot
        self.frame = frame or robot.default_frame
        self.nq = robot.nq
        data = new_data(model)
        pin.forwardKinematics(model, data, pin.neutral(model))
        parent, rot, trans, axis, prismatic, iq = [], [], [], [], [], []
        for k in range(1, model.njoints):
            joint = model.joints[k]
            if joint.nq != 1 or joint.nv != 1:
                raise UnsupportedJoint(model.names[k], joint.shortname())
            s = np.array(data.joints[k].S).reshape(6)
            lin, ang = s[:3], s[3:]
            if np.linalg.norm(ang) > 0.5 and np.linalg.norm(lin) < 1e-12:
                axis.append(ang / np.linalg.norm(ang))
                prismatic.append(False)
            elif np.linalg.norm(lin) > 0.5 and np.linalg.norm(ang) < 1e-12:
                axis.append(lin / np.linalg.norm(lin))
                prismatic.append(True)
            else:  # helical or other coupled motion
                raise UnsupportedJoint(model.names[k], joint.shortname())
            placement = model.jointPlacements[k]
            parent.append(int(model.parents[k]) - 1)  # −1: the universe
            rot.append(np.array(placement.rotation))
            trans.append(np.array(placement.translation))
            iq.append(int(joint.idx_q))
        fr = model.frames[robot.frame_id(self.frame)]
        frame_joint = int(fr.parentJoint) - 1
        chain, j = [], frame_joint
        while j >= 0:
            chain.append(j)
            j = parent[j]
        chain.reverse()
        # E_j: joint frame → frame with z along the axis (identity for prismatic joints).
        basis = [
            np.eye(3) if pr else _frame_with_z(u) for u, pr in zip(axis, prismatic, strict=True)
        ]
        self._steps = []  # (parent position in chain or −1, coordinate, prismatic, M (3, 4|5))
        pos = {jj: i for i, jj in enumerate(chain)}
        for jj in chain:
            ep = basis[parent[jj]] if parent[jj] >= 0 else np.eye(3)
            c = ep.T @ rot[jj] @ basis[jj]
            t = ep.T @ trans[jj]
            cols = [c, t[:, None]] + ([(c @ axis[jj])[:, None]] if prismatic[jj] else [])
            self._steps.append((pos.get(parent[jj], -1), iq[jj], prismatic[jj], np.hstack(cols)))
        ef = basis[frame_joint] if frame_joint >= 0 else np.eye(3)
        self._frame_m = np.hstack(
            [
                ef.T @ np.array(fr.placement.rotation),
                (ef.T @ np.array(fr.placement.translation))[:, None],
            ]
        )
        self._frame_on_chain = frame_joint >= 0
        self.support = np.array([iq[jj] for jj in chain], dtype=int)
        # revolute / prismatic steps: chain positions, coordinates, row in the cos table
        kinds = np.array([pr for _, _, pr, _ in self._steps], dtype=bool)
        self._rev_pos = np.flatnonzero(~kinds)
        self._pri_pos = np.flatnonzero(kinds)
        self._rev_q = self.support[self._rev_pos]
        self._pri_q = self.support[self._pri_pos]
        # index arrays as slices where they are ranges (views instead of copies)
        self._rev_sel = _as_slice(self._rev_pos)
        self._rev_cols = _as_slice(self._rev_q)
        self._rev_row = np.cumsum(~kinds) - 1

    def _check(self, q: ArrayLike) -> NDArray[np.float64]:
        q = np.asarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.nq:
            raise InvalidParameter("configuration block shape", q.shape, f"(B, {self.nq})")
        return q

    def _soa(
        self, qt: NDArray[np.float64], jacobian: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
        """Frame rotation (3, 3, B), position (3, B) and Jacobian (6, n, B) of q (n, B).

        The support chain is walked once; cos and sin of every revolute coordinate
        are taken in one call each, the root joint (whose parent frame is the
        identity) skips its product, and the joint origins and world axes are
        stored side by side (3, k, B) so the Jacobian's cross products are three
        operations over all joints at once.
        """
        b = qt.shape[1]
        steps = self._steps
        k = len(steps)
        cos_q, sin_q = np.cos(qt[self._rev_q]), np.sin(qt[self._rev_q])
        origin = np.empty((3, k, b))  # p_j: joint origins [m]
        axis_w = np.empty((3, k, b))  # w_j: world joint axes
        f_par = p_par = None
        for j, (par, col, prismatic, m) in enumerate(steps):
            if par < 0:  # parent frame = identity: the product is the constant (broadcast)
                x = m[:, :, None]
                p = x[:, 3]
            else:
                x = _const_times(m, f_par)  # (3, 4|5, B)
                p = p_par + x[:, 3]
            if prismatic:
                w = x[:, 4]
                f_par, p_par = x[:, :3], p + qt[col] * w
            else:
                c, s = cos_q[self._rev_row[j]], sin_q[self._rev_row[j]]
                g0, g1 = x[:, 0], x[:, 1]
                f = np.empty((3, 3, b))
                np.multiply(c, g0, out=f[:, 0])
                f[:, 0] += s * g1
                np.multiply(c, g1, out=f[:, 1])
                f[:, 1] -= s * g0
                f[:, 2] = w = x[:, 2]
                f_par, p_par = f, p
            origin[:, j] = p_par if prismatic else p
            axis_w[:, j] = w
        if k:
            x = _const_times(self._frame_m, f_par)
            rot, pos = x[:, :3], p_par + x[:, 3]
        else:
            rot, pos = self._frame_m[:, :3, None], self._frame_m[:, 3, None]
        # (3, 3, 1) / (3, 1) when no revolute joint moved them: broadcast to the block
        if rot.shape[2] != b:
            rot = np.broadcast_to(rot, (3, 3, b))
        if pos.shape[1] != b:
            pos = np.broadcast_to(pos, (3, b))
        rot, pos = np.ascontiguousarray(rot), np.ascontiguousarray(pos)
        if not jacobian:
            return rot, pos, None
        jac = np.zeros((6, self.nq, b))
        rev, cols = self._rev_sel, self._rev_cols
        if self._rev_pos.size:
            w, d = axis_w[:, rev], pos[:, None, :] - origin[:, rev]
            jac[0, cols] = w[1] * d[2] - w[2] * d[1]
            jac[1, cols] = w[2] * d[0] - w[0] * d[2]
            jac[2, cols] = w[0] * d[1] - w[1] * d[0]
            jac[3:, cols] = w
        if self._pri_pos.size:
            jac[:3, self._pri_q] = axis_w[:, self._pri_pos]
        return rot, pos, jac

    def placements(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World placements of the frame.

        Args:
            q: configurations, shape (B, n).

        Returns:
            Rotations (B, 3, 3) and positions (B, 3) [m].
        """
        q = self._check(q)
        rot, pos, _ = self._soa(np.ascontiguousarray(q.T), jacobian=False)
        return np.moveaxis(rot, 2, 0), pos.T.copy()

    def frame_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Placements and 6×n frame Jacobians in ``LOCAL_WORLD_ALIGNED``.

        Args:
            q: configurations, shape (B, n).

        Returns:
            Rotations (B, 3, 3), positions (B, 3) [m] and Jacobians (B, 6, n):
            rows 0–2 dp/dq [m/rad or m/m], rows 3–5 world angular velocity.
        """
        q = self._check(q)
        rot, pos, jac = self._soa(np.ascontiguousarray(q.T), jacobian=True)
        return np.moveaxis(rot, 2, 0), pos.T.copy(), np.moveaxis(jac, 2, 0)
