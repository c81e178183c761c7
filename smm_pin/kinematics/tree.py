"""The kinematic tree of a model: which joints move a frame, its tips, the default tool frame.

Rules (each refusal an :class:`~smm_pin.exceptions.InvalidParameter` naming the frame):

- a **task frame** (checked when a task is built: kinematics of any frame stay
  available) must be moved by *every* movable joint of the model. A frame that no
  joint moves (``universe``, a link fixed to the base) has no self-motion to compute; a
  joint off the frame's support chain (the other arm of a branched tree, the joints past
  a mid-chain frame) would only add a free direction to every manifold, so it is refused
  with the joints to lock (``--lock``) named, never silently counted;
- the **default tool frame** of a chain (one leaf joint) is the last frame, in the
  model's order, that its last joint carries (the tip link or a tool frame fixed to it);
  a **branched** tree (two or more leaf joints, after locking) has no default: the
  robot is refused with its tip frames listed, to be chosen with ``--frame``.
"""

from __future__ import annotations

import pinocchio as pin

from ..exceptions import InvalidParameter

__all__ = ["check_task_frame", "default_tool_frame", "leaf_joints", "support_joints", "tip_frames"]


def support_joints(model: pin.Model, frame_id: int) -> list[int]:
    """Indices (≥ 1) of the joints that move frame ``frame_id``, from the base outwards."""
    parent = int(model.frames[frame_id].parentJoint)
    return [int(j) for j in model.supports[parent] if j != 0]


def leaf_joints(model: pin.Model) -> list[int]:
    """Indices of the joints that no other joint hangs from (one for a serial chain)."""
    parents = {int(p) for p in list(model.parents)[1:]}
    return [j for j in range(1, model.njoints) if j not in parents]


def tip_frames(model: pin.Model) -> list[str]:
    """Names of the frames at the tips of the tree: carried by a leaf joint, parent of none."""
    has_child = {int(f.parentFrame) for i, f in enumerate(model.frames) if i != 0}
    leaves = set(leaf_joints(model))
    return [
        f.name
        for i, f in enumerate(model.frames)
        if i not in has_child and int(f.parentJoint) in leaves
    ]


def default_tool_frame(model: pin.Model) -> str:
    """The default tool frame by the module's rule.

    Raises:
        InvalidParameter: the tree branches (the message lists its tip frames).
    """
    leaves = leaf_joints(model)
    if len(leaves) != 1:
        tips = ", ".join(tip_frames(model))
        raise InvalidParameter(
            "frame",
            None,
            f"a tool frame given with --frame (frame=…): the kinematic tree branches into "
            f"{len(leaves)} chains, so there is no single tool; tip frames: {tips}",
        )
    carried = [f.name for f in model.frames if int(f.parentJoint) == leaves[0]]
    return carried[-1]


def check_task_frame(model: pin.Model, frame_id: int) -> None:
    """Refuse a task frame that some movable joint does not move (see the module's rule).

    Raises:
        InvalidParameter: no joint moves the frame, or some joints do not.
    """
    name = model.frames[frame_id].name
    moving = set(support_joints(model, frame_id))
    if not moving:
        tips = ", ".join(tip_frames(model)[:12])
        raise InvalidParameter(
            "frame",
            name,
            f"a frame the joints move; no joint moves {name!r} (it is fixed to the base); "
            f"tip frames: {tips}",
        )
    off = [model.names[j] for j in range(1, model.njoints) if j not in moving]
    if off:
        listing = " ".join(off[:12]) + (" …" if len(off) > 12 else "")
        raise InvalidParameter(
            "frame",
            name,
            f"a frame every joint moves; {len(off)} joint(s) do not move {name!r} (off its "
            f"chain, they would only add free directions): lock them (--lock {listing}) "
            "or choose a frame they move",
        )
