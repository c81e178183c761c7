"""``smm info ROBOT [--collisions] [--json]``: joints, limits, periodic flags, frames."""

from __future__ import annotations

import argparse

from .common import add_robot_args, emit, load_robot_from_args


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``info`` subcommand."""
    p = sub.add_parser("info", help="describe a robot: joints, limits, frames")
    add_robot_args(p)
    p.add_argument(
        "--collisions",
        action="store_true",
        help="also list the collision geometry, the pairs checked and the pairs disabled (why)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the robot description."""
    robot = load_robot_from_args(args, collisions=args.collisions)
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
    if robot.collisions is not None:
        c = robot.collisions.describe()
        d["collisions"] = c
        lines += _collision_lines(c)
    emit(d, args.json, lines)
    return 0


def _collision_lines(c: dict) -> list[str]:
    """Text lines of :meth:`CollisionModel.describe`."""
    lines = [
        f"collisions: self-collision {'on' if c['self_collision'] else 'off'}, "
        f"clearance {c['clearance']:g} m, scene {c['scene'] or 'none'}, "
        f"srdf {c['srdf'] or 'none (adjacent links excluded)'}",
        f"geometry ({len(c['geometries'])}):",
    ]
    lines += [f"  {g['name']:<28} {g['shape']:<9} on {g['attached_to']}" for g in c["geometries"]]
    lines.append(f"pairs checked ({len(c['pairs_checked'])}):")
    lines += [f"  {a} – {b}" for a, b in c["pairs_checked"]]
    lines.append(f"pairs disabled ({len(c['pairs_disabled'])}):")
    lines += [f"  {a} – {b}  ({why})" for a, b, why in c["pairs_disabled"]]
    return lines
