"""World placements of every joint of a robot, for a block of configurations.

The collision check needs every link's placement (not one tool frame as
:class:`smm_pin.batch_kinematics.BatchKinematics` computes), for many
configurations at once. ``oMi[k] = oMi[parent(k)] · M_k · exp(q_k S_k)``,
with ``M_k`` the joint's constant placement and ``S_k`` its axis (revolute:
Rodrigues' rotation; prismatic: translation), vectorised over the block. The
numbers equal Pinocchio's ``forwardKinematics`` (tested to 1e-12).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..exceptions import UnsupportedJoint

__all__ = ["JointPlacements"]


class JointPlacements:
    """Batched forward kinematics of all joints of a Pinocchio model.

    Args:
        model: the Pinocchio model (every joint one coordinate).

    Attributes:
        njoints: number of joints including the universe (index 0).
    """

    def __init__(self, model: object) -> None:
        import pinocchio as pin

        data = model.createData()  # type: ignore[attr-defined]
        pin.forwardKinematics(model, data, pin.neutral(model))
        self.njoints = int(model.njoints)  # type: ignore[attr-defined]
        self._joints: list[tuple[int, int, bool, NDArray, NDArray, NDArray]] = []
        for k in range(1, self.njoints):
            joint = model.joints[k]  # type: ignore[attr-defined]
            if joint.nq != 1 or joint.nv != 1:
                raise UnsupportedJoint(model.names[k], joint.shortname())  # type: ignore[attr-defined]
            s = np.array(data.joints[k].S).reshape(6)
            lin, ang = s[:3], s[3:]
            prismatic = bool(np.linalg.norm(ang) < 1e-12)
            axis = lin if prismatic else ang
            placement = model.jointPlacements[k]  # type: ignore[attr-defined]
            self._joints.append(
                (
                    int(model.parents[k]),  # type: ignore[attr-defined]
                    int(joint.idx_q),
                    prismatic,
                    axis / np.linalg.norm(axis),
                    np.array(placement.rotation),
                    np.array(placement.translation),
                )
            )

    def __call__(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Placements of every joint.

        Args:
            q: configurations, shape (B, n) [rad / m].

        Returns:
            Rotations (B, njoints, 3, 3) and positions (B, njoints, 3) [m] in the
            world; joint 0 is the universe (identity).
        """
        b = q.shape[0]
        rot = np.empty((b, self.njoints, 3, 3))
        pos = np.empty((b, self.njoints, 3))
        rot[:, 0] = np.eye(3)
        pos[:, 0] = 0.0
        for k, (parent, iq, prismatic, u, r0, p0) in enumerate(self._joints, start=1):
            rp = rot[:, parent]
            base = rp @ r0  # (B, 3, 3)
            pos[:, k] = pos[:, parent] + rp @ p0
            if prismatic:
                rot[:, k] = base
                pos[:, k] += q[:, iq, None] * (base @ u)
                continue
            c, s = np.cos(q[:, iq]), np.sin(q[:, iq])
            kx = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
            uu = np.outer(u, u)
            # Rodrigues: R = c I + s K + (1 - c) u uᵀ
            local = (
                c[:, None, None] * np.eye(3) + s[:, None, None] * kx + (1.0 - c)[:, None, None] * uu
            )
            rot[:, k] = base @ local
        return rot, pos
