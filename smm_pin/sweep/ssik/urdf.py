"""URDF text of an arm ssik ships, from ssik's own kinematics (benchmarks, tests, users).

ssik's ``Manipulator.kinbody`` is a product of exponentials: joint i contributes
``T_left_i · Rot(axis_i, q_i) · T_right_i``. A URDF joint's origin is the fixed part
between two rotations (``T_right_{i−1} · T_left_i``), its axis ``axis_i``; a fixed
``tool`` joint carries the last ``T_right``; limits are ssik's (±π where it has
none). No meshes: kinematics only. The tests check the FK equality.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["ssik_arm_urdf"]


def _origin(t: np.ndarray) -> str:
    """A URDF ``<origin>`` of a 4×4 transform (xyz [m], rpy [rad], full precision)."""
    rpy = pin.rpy.matrixToRpy(t[:3, :3])
    xyz = " ".join(f"{v:.17g}" for v in t[:3, 3])
    return f'<origin xyz="{xyz}" rpy="{" ".join(f"{v:.17g}" for v in rpy)}"/>'


def ssik_arm_urdf(name: str) -> tuple[str, object]:
    """The URDF of ssik's prebuilt arm ``name`` (tool frame ``tool``) and its Manipulator.

    Args:
        name: an arm of ``ssik.list_arms()`` (``xarm7_ik``, ``gen3_ik``, …).

    Returns:
        The URDF text (joints ``j1`` … ``jN``, links ``base`` … ``tool``) and the
        ``ssik.Manipulator`` whose ``fk`` it reproduces at ``tool``.
    """
    import ssik

    m = ssik.Manipulator.from_prebuilt(name)
    joints = m.kinbody.joints
    links = ["base", *[f"l{i + 1}" for i in range(len(joints))], "tool"]
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">']
    parts += [f'  <link name="{link}"/>' for link in links]
    carry = np.eye(4)
    for i, j in enumerate(joints):
        origin = carry @ j.T_left
        lo, hi = j.limits if j.limits is not None else (-np.pi, np.pi)
        axis = " ".join(f"{v:.17g}" for v in j.axis)
        parts.append(
            f'  <joint name="j{i + 1}" type="revolute"><parent link="{links[i]}"/>'
            f'<child link="{links[i + 1]}"/>{_origin(origin)}<axis xyz="{axis}"/>'
            f'<limit lower="{lo:.17g}" upper="{hi:.17g}" effort="1" velocity="1"/></joint>'
        )
        carry = j.T_right
    parts.append(
        f'  <joint name="tool_joint" type="fixed"><parent link="{links[-2]}"/>'
        f'<child link="tool"/>{_origin(carry)}</joint>'
    )
    parts.append("</robot>\n")
    return "\n".join(parts), m
