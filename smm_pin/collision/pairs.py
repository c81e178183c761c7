"""Which geometry pairs a collision model checks, and why the others are left out.

Rules, in order, for a pair of geometries A, B:

1. Both fixed to the same joint (the same link, links joined by fixed joints,
   locked joints, or obstacles and the robot's base, which sit on the universe):
   their relative pose never changes, so the pair is not checked ("fixed").
2. Robot–robot pairs (only when self-collision is on):

   - with an SRDF (the robot's own, e.g. example-robot-data's
     ``panda_description/srdf/panda.srdf``, or one the user passes): the SRDF's
     ``<disable_collisions link1= link2= reason=>`` pairs are left out
     ("srdf: <reason>"), every other pair is checked;
   - without an SRDF: adjacent links (one link's joint is the parent of the
     other's in the kinematic tree) are left out ("adjacent").
3. Robot–obstacle pairs are always checked (unless rule 1 applies);
   obstacle–obstacle pairs never.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ..exceptions import InvalidParameter

__all__ = ["read_srdf", "select_pairs"]


def read_srdf(path: str | Path) -> dict[frozenset[str], str]:
    """The disabled link pairs of an SRDF file.

    Args:
        path: the ``.srdf`` file.

    Returns:
        ``{frozenset({link1, link2}): reason}``.

    Raises:
        InvalidParameter: a missing file or one that is not SRDF XML.
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise InvalidParameter("srdf", str(path), "an existing .srdf file")
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as err:
        raise InvalidParameter("srdf", str(path), f"an SRDF (XML) file ({err})") from err
    out: dict[frozenset[str], str] = {}
    for el in root.iter("disable_collisions"):
        a, b = el.get("link1"), el.get("link2")
        if a and b:
            out[frozenset((a, b))] = el.get("reason") or "disabled"
    return out


def select_pairs(
    geometry_joints: list[int],
    geometry_links: list[str],
    is_obstacle: list[bool],
    joint_parents: list[int],
    *,
    self_collision: bool,
    srdf: dict[frozenset[str], str] | None,
) -> tuple[list[tuple[int, int]], list[tuple[int, int, str]]]:
    """Checked and disabled geometry pairs.

    Args:
        geometry_joints: parent joint of each geometry (0: the universe).
        geometry_links: link (body frame) name of each geometry; obstacles: their name.
        is_obstacle: True for scene obstacles.
        joint_parents: parent joint of each joint (Pinocchio ``model.parents``).
        self_collision: check robot–robot pairs.
        srdf: disabled link pairs (:func:`read_srdf`), or None for the adjacency rule.

    Returns:
        ``(checked, disabled)``: index pairs (i < j), and index pairs with the reason
        (``fixed``, ``adjacent``, ``srdf: …``, ``self-collision off``).
    """
    checked: list[tuple[int, int]] = []
    disabled: list[tuple[int, int, str]] = []
    n = len(geometry_joints)
    for i in range(n):
        for j in range(i + 1, n):
            if is_obstacle[i] and is_obstacle[j]:
                continue
            ji, jj = geometry_joints[i], geometry_joints[j]
            reason = None
            if ji == jj:
                reason = "fixed"
            elif not (is_obstacle[i] or is_obstacle[j]):
                if not self_collision:
                    reason = "self-collision off"
                elif srdf is not None:
                    key = frozenset((geometry_links[i], geometry_links[j]))
                    if key in srdf:
                        reason = f"srdf: {srdf[key]}"
                elif joint_parents[ji] == jj or joint_parents[jj] == ji:
                    reason = "adjacent"
            if reason is None:
                checked.append((i, j))
            else:
                disabled.append((i, j, reason))
    return checked, disabled
