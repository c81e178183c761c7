"""URDF text before Pinocchio: checks, continuous joints on the circle, quiet parsing.

:func:`rewrite_urdf` checks the description and rewrites ``continuous`` joints as
revolute joints on [−π, π] (one coordinate instead of Pinocchio's cos/sin
pair). The rules (each broken one is a :class:`~smm_pin.exceptions.MalformedUrdf`
naming the joint or link):

- the URDF is a tree: no two joints or links share a name, no link is the child of
  two joints (a closed chain);
- a joint axis is three finite numbers, not all zero;
- a ``revolute`` or ``prismatic`` joint has a ``<limit>`` (the URDF spec requires one;
  a free rotation is a ``continuous`` joint) with lower < upper (missing ``lower`` /
  ``upper`` attributes are 0, as the spec says); a joint with lower == upper cannot
  move: it is refused unless locked (make it ``fixed``, or lock it);
- a ``<mimic>`` joint follows another joint, which smm_pin does not model: it is
  refused unless both it and the joint it mimics are locked (each then rests at its
  reference value); a mimic naming a joint the URDF does not have is refused;
- xacro (``xacro:`` elements, ``${…}`` or ``$(…)`` substitutions; a ``.xacro`` file
  name, in :func:`~smm_pin.kinematics.catalog.load_robot`) is refused with a hint to
  run ``xacro`` first.

:func:`captured_stderr` keeps the URDF parser's console messages (urdfdom
prints them on file descriptor 2) off the terminal, so a malformed URDF is one
line on the command line.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence

from ..exceptions import InvalidParameter, MalformedUrdf

__all__ = ["XACRO_HINT", "captured_stderr", "rewrite_urdf"]

#: The message for a xacro file (URDF macros, not a URDF).
XACRO_HINT = (
    "it is a xacro file (URDF with macros): expand it first, "
    "e.g. `xacro robot.urdf.xacro > robot.urdf`, and give the .urdf"
)
_XACRO_NS = "{http://www.ros.org/wiki/xacro}"


def rewrite_urdf(
    xml: str, source: str, locked: Sequence[str] = ()
) -> tuple[str, dict[str, str], dict[str, str]]:
    """Check joint limits and axes; turn continuous joints into revolute joints on [−π, π].

    A locked joint that has the name of a link (so100's joint ``gripper`` moves
    link ``jaw`` and hangs from link ``gripper``) is renamed: Pinocchio's reduced
    model would otherwise have two frames of that name and refuse to build.

    Returns:
        The rewritten URDF, the original type of every movable joint, and the
        renamed locked joints (user name → name in the rewritten URDF).

    Raises:
        MalformedUrdf: not XML, not a robot, xacro, or a broken rule of the module's list
            (names, closed chains, axes, limits, mimic joints).
        InvalidParameter: a locked joint the URDF does not have (among its movable joints).
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        raise MalformedUrdf(source, f"not well-formed XML ({err})") from err
    if any(_is_xacro(e) for e in root.iter()):
        raise MalformedUrdf(source, XACRO_HINT)
    if root.tag != "robot":
        raise MalformedUrdf(source, f"root element is <{root.tag}>, expected <robot>")
    _check_tree(root, source)
    links = {link.get("name", "") for link in root.iter("link")}
    joint_names = {j.get("name", "") for j in root.iter("joint")}
    kinds: dict[str, str] = {}
    renamed: dict[str, str] = {}
    movable: list[tuple[ET.Element, str]] = []
    for joint in root.iter("joint"):
        kind = joint.get("type", "")
        name = joint.get("name", "")
        if kind == "fixed" or joint.find("parent") is None:  # skip transmission joints
            continue
        kinds[name] = kind
        movable.append((joint, name))
        _check_axis(joint, name, source)
        if kind in ("revolute", "prismatic"):
            _check_limits(joint, name, kind, name in locked, source)
        if name in locked and name in links:
            new = f"{name}_joint"
            while new in joint_names or new in links:
                new += "_"
            joint.set("name", new)
            renamed[name] = new
        if kind == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-math.pi))
            limit.set("upper", repr(math.pi))
    unknown = [j for j in locked if j not in kinds]  # before the mimic rule, which locks
    if unknown:
        raise InvalidParameter("locked joint", unknown[0], f"one of {list(kinds)}")
    for joint, name in movable:
        _check_mimic(joint, name, joint_names, locked, source)
    return ET.tostring(root, encoding="unicode"), kinds, renamed


def _is_xacro(element: ET.Element) -> bool:
    """A xacro element (``xacro:…``) or a ``${…}`` / ``$(…)`` substitution in an attribute."""
    if str(element.tag).startswith(_XACRO_NS):
        return True
    return any("${" in v or "$(" in v for v in element.attrib.values())


def _numbers(text: str | None, count: int) -> list[float] | None:
    """``count`` finite numbers from a URDF attribute, or None."""
    try:
        values = [float(v) for v in (text or "").split()]
    except ValueError:
        return None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        return None
    return values


def _check_axis(joint: ET.Element, name: str, source: str) -> None:
    axis = joint.find("axis")
    if axis is None or axis.get("xyz") is None:
        return  # URDF default: (1, 0, 0)
    xyz = _numbers(axis.get("xyz"), 3)
    if xyz is None or math.hypot(*xyz) < 1e-12:
        raise MalformedUrdf(
            source,
            f"joint {name!r} has axis {axis.get('xyz')!r}: need 3 finite numbers, not all 0",
        )


def _check_tree(root: ET.Element, source: str) -> None:
    """Unique joint and link names; every link the child of at most one joint."""
    for tag in ("link", "joint"):
        seen: set[str] = set()
        for e in root.findall(tag):
            name = e.get("name", "")
            if name in seen:
                raise MalformedUrdf(source, f"two {tag}s are named {name!r}; names must differ")
            seen.add(name)
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        child = joint.find("child")
        if child is None or joint.find("parent") is None:
            continue
        link, name = child.get("link", ""), joint.get("name", "")
        if link in parent_of:
            raise MalformedUrdf(
                source,
                f"link {link!r} is the child of joints {parent_of[link]!r} and {name!r}: "
                "a closed chain; a URDF must be a tree (each link has one parent joint)",
            )
        parent_of[link] = name


def _check_mimic(
    joint: ET.Element, name: str, joints: set[str], locked: Sequence[str], source: str
) -> None:
    """A ``<mimic>`` joint: refused unless it and its leader are both locked."""
    mimic = joint.find("mimic")
    if mimic is None:
        return
    leader = mimic.get("joint", "")
    if leader not in joints:
        raise MalformedUrdf(
            source, f"joint {name!r} mimics {leader!r}, which is not a joint of this URDF"
        )
    if name not in locked or leader not in locked:
        raise MalformedUrdf(
            source,
            f"joint {name!r} mimics {leader!r} (<mimic>): coupled joints are not modelled; "
            f"lock both (--lock {leader} {name} …, locked_joints=[...]) or remove the <mimic>",
        )


def _check_limits(joint: ET.Element, name: str, kind: str, locked: bool, source: str) -> None:
    limit = joint.find("limit")
    if limit is None:
        if locked:
            return
        raise MalformedUrdf(
            source,
            f"{kind} joint {name!r} has no <limit>: the URDF spec requires lower and upper "
            'limits for revolute and prismatic joints (a free rotation is type="continuous")',
        )
    lo, hi = limit.get("lower"), limit.get("upper")
    bounds = _numbers(f"{lo or 0} {hi or 0}", 2)
    if bounds is None:
        raise MalformedUrdf(source, f"joint {name!r} has limits {lo!r}, {hi!r}: need numbers")
    if bounds[0] > bounds[1]:
        raise MalformedUrdf(
            source, f"joint {name!r} has lower limit {bounds[0]:g} > upper limit {bounds[1]:g}"
        )
    if bounds[0] == bounds[1] and not locked:
        raise MalformedUrdf(
            source,
            f"joint {name!r} has lower limit == upper limit ({bounds[0]:g}): it cannot move; "
            f"make it fixed or lock it (--lock {name})",
        )


@contextlib.contextmanager
def captured_stderr() -> Iterator[Callable[[], list[str]]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom's console messages).

    Pinocchio's URDF parser prints its diagnostics straight to fd 2, which would
    put several lines on the terminal beside smm's one-line error. Yields a
    function returning the captured lines (after the block).
    """
    lines: list[str] = []
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to capture
        yield lambda: lines
        return
    sys.stderr.flush()
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lambda: lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(tmp.read().decode("utf-8", "replace").splitlines())
