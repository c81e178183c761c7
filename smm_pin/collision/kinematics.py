"""World placements of every joint of a robot, for a block of configurations.

The collision check needs every link's placement (not one tool frame as
:class:`smm_pin.kinematics.batch.BatchKinematics` computes), for many
configurations at once. ``oMi[k] = oMi[parent(k)] · M_k · exp(q_k S_k)``,
with ``M_k`` the joint's constant placement and ``S_k`` its axis, vectorised
over the block. As in ``BatchKinematics``, each joint frame is re-oriented so
that its axis is z (``E_k``, constant), so a revolute joint costs one small
BLAS product and six elementwise operations; rotations are stored by columns
with the batch axis last. The numbers equal Pinocchio's ``forwardKinematics``
(tested to 1e-12).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..exceptions import UnsupportedJoint
from ..kinematics.pin_data import new_data

__all__ = ["JointPlacements"]


def _frame_with_z(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A rotation whose third column is the unit vector u."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


class JointPlacements:
    """Batched forward kinematics of all joints of a Pinocchio model.

    Args:
        model: the Pinocchio model (every joint one coordinate).

    Attributes:
        njoints: number of joints including the universe (index 0).
        basis: ``E_k`` per joint, shape (njoints, 3, 3): the re-oriented joint frame
            is ``oMi[k].rotation · E_k`` (what :meth:`soa` returns).
    """

    def __init__(self, model: object) -> None:
        import pinocchio as pin

        data = new_data(model)  # type: ignore[arg-type]
        pin.forwardKinematics(model, data, pin.neutral(model))
        self.njoints = int(model.njoints)  # type: ignore[attr-defined]
        self.basis = np.broadcast_to(np.eye(3), (self.njoints, 3, 3)).copy()
        steps = []
        for k in range(1, self.njoints):
            joint = model.joints[k]  # type: ignore[attr-defined]
            if joint.nq != 1 or joint.nv != 1:
                raise UnsupportedJoint(model.names[k], joint.shortname())  # type: ignore[attr-defined]
            s = np.array(data.joints[k].S).reshape(6)
            prismatic = bool(np.linalg.norm(s[3:]) < 1e-12)
            u = s[:3] if prismatic else s[3:]
            u = u / np.linalg.norm(u)
            parent = int(model.parents[k])  # type: ignore[attr-defined]
            placement = model.jointPlacements[k]  # type: ignore[attr-defined]
            e_par = self.basis[parent]
            if not prismatic:
                self.basis[k] = _frame_with_z(u)
            c = e_par.T @ np.array(placement.rotation) @ self.basis[k]
            t = e_par.T @ np.array(placement.translation)
            w = self.basis[k].T @ u  # prismatic axis in the re-oriented frame
            steps.append((parent, int(joint.idx_q), prismatic, c, t, w))
        self._steps = steps

    def soa(self, qt: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Re-oriented joint frames, batch axis last.

        Args:
            qt: configurations, shape (n, B).

        Returns:
            ``cols`` (njoints, 3, 3, B): ``cols[k, c]`` is column c of
            ``oMi[k].rotation · E_k``; ``pos`` (njoints, 3, B) [m].
        """
        b = qt.shape[1]
        cols = np.empty((self.njoints, 3, 3, b))
        pos = np.empty((self.njoints, 3, b))
        cols[0] = np.eye(3)[:, :, None]
        pos[0] = 0.0
        x = np.empty((2, 3, b))  # the first two columns of parent · C (the third: cols[k, 2])
        tmp = np.empty((3, b))
        cq_all, sq_all = np.cos(qt), np.sin(qt)
        for k, (parent, iq, prismatic, c, t, w) in enumerate(self._steps, start=1):
            if parent == 0:  # the universe: parent · C = C, the same for the whole block
                x[...] = c.T[:2, :, None]
                cols[k, 2] = c[:, 2, None]
                pos[k] = t[:, None]
            else:
                g = cols[parent].reshape(3, 3 * b)  # rows: columns of the parent frame
                np.matmul(c.T[:2], g, out=x.reshape(2, 3 * b))
                np.matmul(c.T[2], g, out=cols[k, 2].reshape(3 * b))
                np.matmul(t, g, out=pos[k].reshape(3 * b))
                pos[k] += pos[parent]
            if prismatic:
                cols[k, :2] = x
                pos[k] += qt[iq] * (w @ cols[k].reshape(3, 3 * b)).reshape(3, b)
                continue
            cq, sq = cq_all[iq], sq_all[iq]
            c0, c1 = cols[k, 0], cols[k, 1]
            np.multiply(cq, x[0], out=c0)  # in place: no temporaries of 3 B values
            c0 += np.multiply(sq, x[1], out=tmp)
            np.multiply(cq, x[1], out=c1)
            c1 -= np.multiply(sq, x[0], out=tmp)
        return cols, pos

    def __call__(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Placements of every joint, batch first.

        Args:
            q: configurations, shape (B, n) [rad / m].

        Returns:
            Rotations (B, njoints, 3, 3) and positions (B, njoints, 3) [m] in the
            world; joint 0 is the universe (identity).
        """
        cols, pos = self.soa(np.ascontiguousarray(np.asarray(q, dtype=float).T))
        rot = np.einsum("kcrb,kdc->bkrd", cols, self.basis)  # (F E) Eᵀ
        return rot, np.moveaxis(pos, 2, 0).copy()
