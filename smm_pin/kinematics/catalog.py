"""The robots smm_pin loads by name, and :func:`load_robot`, the one way in.

:func:`load_robot` takes the built-in ``dh5`` arm of the paper (its URDF ships in
:data:`ROBOTS_DIR`, generated from its DH table), a robot of the example-robot-data
package by name (:data:`KNOWN_ROBOTS`: its URDF, tool frame, locked joints and
SRDF), a URDF path, or an already loaded :class:`~smm_pin.kinematics.robot.Robot`;
with ``collisions``, ``scene`` or ``srdf`` it also builds the collision model.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from ..exceptions import InvalidParameter, MalformedUrdf, RobotFileNotFound, UnknownRobot
from .robot import Robot
from .urdf import XACRO_HINT

if TYPE_CHECKING:  # the collision package is imported when a model is asked for
    from ..collision import Scene

__all__ = ["KNOWN_ROBOTS", "ROBOTS_DIR", "RobotSpec", "known_robots", "load_robot"]

#: Folder of the robots that ship with smm_pin (``dh5.urdf`` and its DH table).
ROBOTS_DIR = Path(__file__).resolve().parent.parent / "robots"


@dataclass(frozen=True)
class RobotSpec:
    """Where a named robot's URDF lives and how it is set up.

    Attributes:
        urdf: path of the URDF relative to example-robot-data's ``robots`` folder
            (or to :data:`ROBOTS_DIR` for built-in robots).
        frame: default tool frame.
        locked: joints locked at their reference value (fingers, grippers).
        builtin: True for robots shipped with smm_pin.
        srdf: the robot's SRDF (disabled collision pairs), relative like ``urdf``, or None.
    """

    urdf: str
    frame: str
    locked: tuple[str, ...] = ()
    builtin: bool = False
    srdf: str | None = None


#: Robots known by name. example-robot-data arms with their default tool frames.
KNOWN_ROBOTS: dict[str, RobotSpec] = {
    "dh5": RobotSpec("dh5.urdf", "ee", builtin=True),
    "panda": RobotSpec(
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        ("panda_finger_joint1", "panda_finger_joint2"),
        srdf="panda_description/srdf/panda.srdf",
    ),
    "ur3": RobotSpec("ur_description/urdf/ur3_robot.urdf", "tool0"),
    "ur5": RobotSpec(
        "ur_description/urdf/ur5_robot.urdf", "tool0", srdf="ur_description/srdf/ur5.srdf"
    ),
    "ur10": RobotSpec("ur_description/urdf/ur10_robot.urdf", "tool0"),
    "xarm7": RobotSpec("xarm_description/urdf/xarm7.urdf", "link_eef"),
    "kinova": RobotSpec("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    "z1": RobotSpec("z1_description/urdf/z1.urdf", "gripperStator", ("jointGripper",)),
    # so100 has no tool-centre frame: the tool is the body of link "gripper" (the fixed
    # jaw, on the wrist-roll axis). Its joint "gripper" (moving the jaw) has the same
    # name; locking it renames it (smm_pin.kinematics.urdf.rewrite_urdf), so the frame name
    # stays unambiguous.
    "so100": RobotSpec("so_arm_description/urdf/so100.urdf", "gripper", ("gripper",)),
    "so101": RobotSpec("so_arm_description/urdf/so101.urdf", "gripper_frame_link", ("gripper",)),
}


def known_robots() -> list[str]:
    """Names accepted by :func:`load_robot`, sorted."""
    return sorted(KNOWN_ROBOTS)


def _erd_share() -> Path:
    """The ``share`` folder of the installed example-robot-data distribution.

    example-robot-data ≥ 4.4 ships its data as ``cmeel.prefix/share/
    example-robot-data/robots``; meshes are referenced as
    ``package://example-robot-data/...``, so ``share`` is the package directory.
    """
    from importlib import metadata  # ≈ 30 ms of imports: only for example-robot-data names

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as err:  # pragma: no cover - a core dependency
        raise UnknownRobot("example-robot-data", ["dh5"]) from err
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "share" in parts:
            share = Path(str(dist.locate_file(f))).resolve()
            while share.name != "share":
                share = share.parent
            return share
    raise MalformedUrdf("example-robot-data", "installed distribution has no robots folder")


def load_robot(
    robot: str | Path | Robot,
    *,
    frame: str | None = None,
    locked_joints: Sequence[str] | None = None,
    collisions: bool = False,
    scene: str | Path | Scene | None = None,
    srdf: str | Path | None = None,
    self_collision: bool = True,
    clearance: float = 0.0,
) -> Robot:
    """Load a robot by name or URDF path, optionally with a collision model.

    Args:
        robot: ``dh5``, an example-robot-data name (see :func:`known_robots`),
            a path to a ``.urdf`` file, or an already loaded :class:`Robot`
            (returned as is).
        frame: default tool frame (the robot's known tool frame, or a chain's tip,
            when None; a branched tree needs one: :mod:`smm_pin.kinematics.tree`).
        locked_joints: joints to lock; None uses the robot's defaults (panda's
            fingers, grippers), an empty list locks none.
        collisions: build :attr:`Robot.collisions` (see
            :meth:`smm_pin.collision.CollisionModel.from_robot`); implied by ``scene``
            or ``srdf``. For a :class:`Robot` given, a shallow copy gets the model.
        scene: obstacles: a scene file (YAML) or a :class:`~smm_pin.collision.Scene`.
        srdf: an SRDF file whose disabled pairs replace the robot's own.
        self_collision: check robot–robot pairs (False: obstacles only).
        clearance: distance [m] ≥ 0 at or below which a pair counts as in contact.

    Returns:
        The loaded robot.

    Raises:
        UnknownRobot: a name that is neither known nor an existing path.
        RobotFileNotFound: a path ending in ``.urdf`` that does not exist.
        MalformedUrdf: a file that is not a usable URDF (a ``.xacro`` file, broken
            limits, mimic or closed chains: :mod:`smm_pin.kinematics.urdf`; a bad mesh).
        FrameNotFound: an unknown tool frame.
        SceneError: a bad scene file.
        InvalidParameter: a bad collision option.
    """
    if not isinstance(collisions, bool):
        raise InvalidParameter("collisions", collisions, "True or False")
    if not (collisions or scene is not None or srdf is not None):
        return _load(robot, frame, locked_joints)
    from ..collision import CollisionModel

    if isinstance(robot, Robot):
        import copy

        loaded = copy.copy(robot)
    else:
        loaded = _load(robot, frame, locked_joints)
    loaded.collisions = CollisionModel.from_robot(
        loaded, scene=scene, srdf=srdf, self_collision=self_collision, clearance=clearance
    )
    return loaded


def _load(
    robot: str | Path | Robot, frame: str | None, locked_joints: Sequence[str] | None
) -> Robot:
    """:func:`load_robot` without the collision model."""
    if isinstance(robot, Robot):
        return robot
    key = str(robot)
    spec = KNOWN_ROBOTS.get(key)
    if spec is not None:
        if spec.builtin:
            folder = ROBOTS_DIR
            package_dirs: list[str] = [str(ROBOTS_DIR)]
        else:
            share = _erd_share()
            folder = share / "example-robot-data" / "robots"
            package_dirs = [str(share)]
        path = folder / spec.urdf
        locked = spec.locked if locked_joints is None else locked_joints
        loaded = Robot(
            key,
            path.read_text(),
            source=key,
            package_dirs=package_dirs,
            default_frame=frame or spec.frame,
            locked_joints=locked,
        )
        if spec.srdf is not None:
            loaded.srdf = str(folder / spec.srdf)
        return loaded
    path = Path(key).expanduser()
    if path.suffix.lower() == ".xacro":  # macros, not a URDF: xacro expands them
        raise MalformedUrdf(key, XACRO_HINT)
    if path.suffix.lower() in (".urdf", ".xml") or path.exists():
        if not path.is_file():
            raise RobotFileNotFound(key)
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise MalformedUrdf(key, f"cannot read ({err})") from err
        return Robot(
            _robot_name_or(text, path.stem),
            text,
            source=str(path.resolve()),
            package_dirs=[str(path.resolve().parent)],
            default_frame=frame,
            locked_joints=() if locked_joints is None else locked_joints,
        )
    raise UnknownRobot(key, known_robots())


def _robot_name_or(text: str, fallback: str) -> str:
    try:
        return ET.fromstring(text).get("name") or fallback
    except ET.ParseError:
        return fallback
