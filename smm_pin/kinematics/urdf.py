"""URDF text before Pinocchio: checks, continuous joints on the circle, quiet parsing.

:func:`rewrite_urdf` checks every movable joint (lower limit ≤ upper limit, a
non-zero axis of three finite numbers) and rewrites ``continuous`` joints as
revolute joints on [−π, π] (one coordinate instead of Pinocchio's cos/sin
pair). :func:`captured_stderr` keeps the URDF parser's console messages (urdfdom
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

from ..exceptions import MalformedUrdf

__all__ = ["captured_stderr", "rewrite_urdf"]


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
        MalformedUrdf: not XML, not a robot, a joint with lower limit > upper
            limit, or a joint axis that is zero or not three finite numbers.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as err:
        raise MalformedUrdf(source, f"not well-formed XML ({err})") from err
    if root.tag != "robot":
        raise MalformedUrdf(source, f"root element is <{root.tag}>, expected <robot>")
    links = {link.get("name", "") for link in root.iter("link")}
    joint_names = {j.get("name", "") for j in root.iter("joint")}
    kinds: dict[str, str] = {}
    renamed: dict[str, str] = {}
    for joint in root.iter("joint"):
        kind = joint.get("type", "")
        name = joint.get("name", "")
        if kind == "fixed" or joint.find("parent") is None:  # skip transmission joints
            continue
        kinds[name] = kind
        _check_axis(joint, name, source)
        if kind in ("revolute", "prismatic"):
            _check_limits(joint, name, source)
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
    return ET.tostring(root, encoding="unicode"), kinds, renamed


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


def _check_limits(joint: ET.Element, name: str, source: str) -> None:
    limit = joint.find("limit")
    if limit is None:
        return
    lo, hi = limit.get("lower"), limit.get("upper")
    bounds = _numbers(f"{lo or 0} {hi or 0}", 2)
    if bounds is None:
        raise MalformedUrdf(source, f"joint {name!r} has limits {lo!r}, {hi!r}: need numbers")
    if bounds[0] > bounds[1]:
        raise MalformedUrdf(
            source, f"joint {name!r} has lower limit {bounds[0]:g} > upper limit {bounds[1]:g}"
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
