"""``smm info ROBOT [--json]``: joints, limits, periodic flags, frames."""

from __future__ import annotations

import argparse

from .common import add_robot_args, emit, load_robot_from_args


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``info`` subcommand."""
    p = sub.add_parser("info", help="describe a robot: joints, limits, frames")
    add_robot_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot description."""
    robot = load_robot_from_args(args)
    d = robot.describe()
    lines = [
        f"robot: {d['robot']}  (source: {d['source']})",
        f"nq: {d['nq']}   default tool frame: {d['default_frame']}",
        f"locked joints: {', '.join(d['locked_joints']) or 'none'}",
        "joints:",
    ]
    for j in d["joints"]:
        span = "periodic [-pi, pi)" if j["periodic"] else f"[{j['lower']:.4g}, {j['upper']:.4g}]"
        unit = "rad" if j["kind"] == "revolute" else "m"
        lines.append(f"  {j['name']:<28} {j['kind']:<10} {span} {unit}")
    lines.append(f"frames ({len(d['frames'])}): {', '.join(d['frames'])}")
    emit(d, args.json, lines)
    return 0
