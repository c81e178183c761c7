"""A robot's collision or visual geometry, with one-line errors for bad meshes.

Pinocchio (through coal and assimp) reports a missing mesh as ``Mesh X could not be
found`` and an unreadable one as a C++ trace (``From file: …/assimp.cpp``, ``in
function: …``, then the real reason). :func:`build_geometry` turns both into a
:class:`~smm_pin.exceptions.MalformedUrdf` naming the mesh file and the reason, for
every command that builds a collision model (``--scene``, ``--srdf``,
``--clearance``, ``smm info --collisions``) or draws the robot.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import pinocchio as pin

from ..exceptions import MalformedUrdf
from .urdf import captured_stderr

if TYPE_CHECKING:
    from .robot import Robot

__all__ = ["GEOMETRY_KINDS", "build_geometry", "mesh_error"]

#: Geometry kinds of a URDF, and Pinocchio's names for them.
GEOMETRY_KINDS = {"collision": pin.COLLISION, "visual": pin.VISUAL}

_NOT_FOUND = re.compile(r"Mesh (.+?) could not be found")
_UNREADABLE = re.compile(r"Could not load resource (.+?)\s*$", re.M)


def mesh_error(text: str, kind: str, package_dirs: list[str]) -> str:
    """One line from Pinocchio's message about a mesh it could not load.

    Args:
        text: the exception's text (possibly a multi-line C++ trace).
        kind: ``collision`` or ``visual``, for the message.
        package_dirs: the folders searched, for a missing mesh.
    """
    found = _NOT_FOUND.search(text)
    if found:
        where = ", ".join(package_dirs) or "no package folders"
        return f"{kind} mesh {found.group(1)!r} not found (searched {where})"
    unreadable = _UNREADABLE.search(text)
    if unreadable:
        rest = text[unreadable.end() :].strip().splitlines()
        why = rest[0].strip().rstrip(".") if rest else "assimp cannot read it"
        return f"{kind} mesh {unreadable.group(1)!r} cannot be read ({why})"
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    lines = [ln for ln in lines if not ln.startswith(("From file:", "in function:", "at line:"))]
    message = lines[0].removeprefix("message:").strip() if lines else "unknown error"
    return f"{kind} geometry: {message}"


def build_geometry(robot: Robot, kind: str) -> pin.GeometryModel:
    """Pinocchio's geometry model of ``robot``'s URDF.

    Args:
        robot: the robot (its model, URDF text and package folders).
        kind: ``collision`` or ``visual``.

    Raises:
        MalformedUrdf: a mesh that is missing or cannot be read (one line naming it).
    """
    with captured_stderr():
        try:
            return pin.buildGeomFromUrdfString(
                robot.model, robot.urdf, GEOMETRY_KINDS[kind], package_dirs=list(robot.package_dirs)
            )
        except (RuntimeError, ValueError) as err:
            failure = err
    reason = mesh_error(str(failure), kind, list(robot.package_dirs))
    raise MalformedUrdf(robot.source, reason) from failure
