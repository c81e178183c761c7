"""Options and output shared by the subcommands."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import TYPE_CHECKING, Any

from ..exceptions import InvalidParameter

if TYPE_CHECKING:  # the modules below import Pinocchio: loaded when a command runs
    from ..kinematics.robot import Robot
    from ..kinematics.tasks import Task
    from ..manifold import ManifoldSet

__all__ = [
    "DEFAULT_ROBOT",
    "DEFAULT_TARGETS",
    "TASK_CHOICES",
    "add_collision_args",
    "add_output_args",
    "add_robot_args",
    "add_task_args",
    "build_task",
    "check_outputs",
    "collision_settings",
    "emit",
    "finish",
    "input_files",
    "load_robot_from_args",
    "nonnegative_float",
    "nonnegative_int",
    "positive_float",
    "positive_int",
    "robot_name",
]

#: Task kinds ``--task`` offers (the keys of :data:`smm_pin.kinematics.tasks.TASK_KINDS`, kept
#: here so that building the parser does not import Pinocchio; a test checks both agree).
TASK_CHOICES = ("axis", "pose", "position")
#: The robot of commands whose ROBOT is optional (``smm sweep``, ``smm compare``).
DEFAULT_ROBOT = "dh5"

#: Default target per (robot, task kind): the paper's target for dh5.
DEFAULT_TARGETS: dict[tuple[str, str], list[float]] = {("dh5", "position"): [0.2, 0.0, 0.3]}


def positive_float(text: str) -> float:
    """Argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from err
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return v


def nonnegative_float(text: str) -> float:
    """Argparse type: a finite number ≥ 0 (``--clearance``)."""
    try:
        v = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from err
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number ≥ 0")
    return v


def _int_at_least(text: str, low: int) -> int:
    """Parse an integer ≥ ``low`` for argparse, with a one-line message otherwise."""
    try:
        v = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from err
    if v < low:
        raise argparse.ArgumentTypeError(f"{text!r} must be an integer ≥ {low}")
    return v


def positive_int(text: str) -> int:
    """Argparse type: an integer ≥ 1."""
    return _int_at_least(text, 1)


def nonnegative_int(text: str) -> int:
    """Argparse type: an integer ≥ 0 (random seeds)."""
    return _int_at_least(text, 0)


def add_robot_args(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    """ROBOT (first positional argument), ``--frame`` and ``--lock``.

    Args:
        parser: the subcommand's parser.
        optional: ROBOT may be left out (it is then :data:`DEFAULT_ROBOT`); the old
            spelling ``--robot NAME`` is still accepted, with a deprecation note on stderr.
    """
    help_ = "dh5, an example-robot-data name (panda, ur5, …) or a URDF path"
    if optional:
        parser.add_argument(
            "robot", metavar="ROBOT", nargs="?", default=None, help=f"{help_} (default: dh5)"
        )
        parser.add_argument(
            "--robot", dest="robot_option", default=None, help="deprecated: give ROBOT first"
        )
    else:
        parser.add_argument("robot", metavar="ROBOT", help=help_)
    parser.add_argument("--frame", default=None, help="tool frame (default: the robot's)")
    parser.add_argument(
        "--lock",
        nargs="*",
        default=None,
        metavar="JOINT",
        help="joints to lock (default: the robot's fingers/gripper; give none to lock nothing)",
    )
    add_collision_args(parser)


def add_collision_args(parser: argparse.ArgumentParser) -> None:
    """``--scene``, ``--no-self-collision``, ``--clearance`` and ``--srdf``."""
    g = parser.add_argument_group("collisions (off unless one of these is given)")
    g.add_argument(
        "--scene", default=None, metavar="SCENE.yaml", help="obstacles (YAML scene file)"
    )
    g.add_argument(
        "--no-self-collision",
        action="store_true",
        help="check only robot–obstacle pairs (needs --scene)",
    )
    g.add_argument(
        "--clearance",
        type=nonnegative_float,
        default=None,
        metavar="M",
        help="distance [m] at or below which a pair counts as in contact (default 0)",
    )
    g.add_argument(
        "--srdf",
        default=None,
        metavar="FILE",
        help="SRDF whose disabled pairs replace the robot's own (self-collision)",
    )


def add_task_args(parser: argparse.ArgumentParser) -> None:
    """``--task``, ``--target`` and ``--tool-axis``."""
    parser.add_argument(
        "--task",
        choices=TASK_CHOICES,
        default="position",
        help="task kind (default: position)",
    )
    parser.add_argument(
        "--target",
        nargs="+",
        default=None,
        metavar="X",
        help="position: X Y Z [m]; pose: X Y Z ROLL PITCH YAW [m, rad]; axis: X Y Z DX DY DZ "
        "(default for dh5 position: the paper's 0.2 0 0.3)",
    )
    parser.add_argument(
        "--tool-axis",
        choices=("x", "y", "z"),
        default="z",
        help="tool axis of an axis task (default: z)",
    )


def add_output_args(parser: argparse.ArgumentParser) -> None:
    """``--out`` and ``--json``."""
    parser.add_argument("--out", default=None, metavar="F.npz", help="write the result file")
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    parser.set_defaults(file_outputs=("out",))


#: Namespace entries that are never paths a command reads.
_NOT_INPUTS = frozenset({"command", "func", "notes", "file_outputs"})
#: Files of a folder given as input that the command reads (a map folder's chunks and spec).
_MAP_FILE_SUFFIXES = (".parquet", ".json")


def input_files(args: argparse.Namespace) -> list[str]:
    """Every file the command line names that is not one of its outputs: its inputs.

    Outputs are the options listed in ``args.file_outputs`` (set by each subcommand's
    parser). An option value or positional argument that names an existing regular file
    counts (the robot's URDF, ``--scene``, ``--srdf``, result files, …); a folder counts
    with the map files directly inside it (``*.parquet`` chunks and ``*.json`` specs of a
    map folder ``smm plot`` reads; a figure written there earlier may be replaced).
    :func:`smm_pin.files.atomic_write` refuses to write over any of them.
    """
    skip = _NOT_INPUTS | set(getattr(args, "file_outputs", ()))
    found: list[str] = []
    for key, value in vars(args).items():
        if key in skip:
            continue
        values = value if isinstance(value, list | tuple) else [value]
        for v in values:
            if not isinstance(v, str) or not v:
                continue
            if os.path.isfile(v):
                found.append(v)
            elif os.path.isdir(v):
                with os.scandir(v) as entries:
                    found += [
                        e.path
                        for e in entries
                        if e.is_file() and e.name.endswith(_MAP_FILE_SUFFIXES)
                    ]
    return found


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse, before any work, output files :func:`~smm_pin.files.atomic_write` would refuse.

    The outputs are the options named in ``args.file_outputs``; the inputs are
    :func:`input_files`. Called by :func:`smm_pin.cli.main.main` for every command.

    Raises:
        OutputFileError: a folder, device, FIFO, socket, one of the inputs, or a path
            whose folder is missing or read-only.
    """
    from ..files import check_output_path

    names = getattr(args, "file_outputs", ())
    given = [getattr(args, n, None) for n in names]
    if not any(given):
        return
    inputs = input_files(args)
    for value in given:
        if value:
            check_output_path(value, inputs=inputs)


def robot_name(args: argparse.Namespace) -> str:
    """ROBOT from the parsed arguments: positional, else the deprecated ``--robot``, else dh5."""
    old = getattr(args, "robot_option", None)
    if old is not None:
        command = getattr(args, "command", "")
        note = f"smm {command}: note: --robot is deprecated; give the robot first: "
        note += f"smm {command} {old} …"
        notes = getattr(args, "notes", None)  # main() prints them once the command succeeded,
        if notes is None:  # so that bad input still gets exactly one line
            sys.stderr.write(note + "\n")
        else:
            notes.append(note)
        if args.robot is not None and args.robot != old:
            raise InvalidParameter(
                "--robot", old, f"the same robot as ROBOT ({args.robot!r}), or left out"
            )
        return old
    return args.robot if args.robot is not None else DEFAULT_ROBOT


def collision_settings(args: argparse.Namespace) -> dict | None:
    """The collision options as :meth:`CollisionModel.to_dict` settings, or None if none given."""
    scene = getattr(args, "scene", None)
    no_self = bool(getattr(args, "no_self_collision", False))
    clearance = getattr(args, "clearance", None)
    srdf = getattr(args, "srdf", None)
    if no_self and scene is None:
        raise InvalidParameter(
            "--no-self-collision", "without --scene", "--scene SCENE.yaml (obstacles to check)"
        )
    if not (no_self or any(v is not None for v in (scene, clearance, srdf))):
        return None
    return {
        "scene": scene,
        "srdf": srdf,
        "self_collision": not no_self,
        "clearance": 0.0 if clearance is None else clearance,
    }


def load_robot_from_args(args: argparse.Namespace, *, collisions: bool = False) -> Robot:
    """Load ROBOT with ``--frame``, ``--lock`` and the collision options.

    A collision model is built when ``--scene``, ``--clearance``, ``--srdf`` or
    ``--no-self-collision`` is given, or ``collisions`` is True (``smm info --collisions``).
    """
    from ..kinematics.catalog import load_robot

    settings = collision_settings(args)
    if settings is None and not collisions:
        return load_robot(robot_name(args), frame=args.frame, locked_joints=args.lock)
    settings = settings or {}
    return load_robot(
        robot_name(args),
        frame=args.frame,
        locked_joints=args.lock,
        collisions=True,
        scene=settings.get("scene"),
        srdf=settings.get("srdf"),
        self_collision=settings.get("self_collision", True),
        clearance=settings.get("clearance", 0.0),
    )


def build_task(robot: Robot, args: argparse.Namespace) -> Task:
    """Build the task of ``--task`` / ``--target`` / ``--frame`` / ``--tool-axis``."""
    from ..kinematics.tasks import TASK_KINDS, make_task

    target: Any = args.target
    if target is None:
        target = DEFAULT_TARGETS.get((robot.source, args.task))
        if target is None:
            raise InvalidParameter(
                "--target",
                None,
                f"{TASK_KINDS[args.task].target_help} (no default for "
                f"{robot.name} with a {args.task} task)",
            )
    else:
        try:
            target = [float(v) for v in target]
        except ValueError as err:
            raise InvalidParameter("--target", " ".join(args.target), "numbers") from err
    options = {"tool_axis": args.tool_axis} if args.task == "axis" else {}
    return make_task(robot, args.task, target, args.frame, **options)


def emit(summary: dict, as_json: bool, lines: list[str] | None = None) -> None:
    """Print a summary: one JSON object, or ``key: value`` lines (plus ``lines``)."""
    if as_json:
        json.dump(summary, sys.stdout, sort_keys=False, default=_json_default)
        sys.stdout.write("\n")
        return
    for line in lines or []:
        print(line)
    if not lines:
        for key, value in summary.items():
            print(f"{key}: {value}")


def finish(result: ManifoldSet, args: argparse.Namespace, lines: list[str] | None = None) -> int:
    """Save ``result`` when ``--out`` is given, then print its summary. Returns 0."""
    summary = result.summary()
    if getattr(args, "out", None):
        check_outputs(args)  # the inputs, again, just before the write
        result.save(args.out)
        summary["out"] = str(args.out)
    if lines is None:
        lines = [f"{k}: {v}" for k, v in summary.items()]
    emit(summary, args.json, lines)
    return 0


def _json_default(obj: object) -> object:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
