"""``smm hybrid ROBOT --target ... [--finder auto|sweep|ca]``: every component, atlas-covered.

A complete method (the sweep when a plugin models the robot, else the cellular
automaton) finds every component; one atlas per component covers it
(:func:`smm_pin.hybrid.hybrid`). Output as ``smm atlas``.
"""

from __future__ import annotations

import argparse

from .atlas import FINDERS, add_chart_args, chart_options
from .common import (
    add_output_args,
    add_robot_args,
    add_task_args,
    build_task,
    finish,
    load_robot_from_args,
    positive_float,
    positive_int,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``hybrid`` subcommand."""
    p = sub.add_parser(
        "hybrid",
        help="find every component with the sweep or CA, cover each with an atlas",
    )
    add_robot_args(p)
    add_task_args(p)
    p.add_argument(
        "--finder",
        choices=FINDERS,
        default="auto",
        help="method that finds the components (default: sweep if it applies, else ca)",
    )
    p.add_argument(
        "--sweep-n",
        type=positive_int,
        default=None,
        help="sweep grid points (the plugin's finder N: 300 for dh5, 150 for ssik arms)",
    )
    p.add_argument("--ca-cell", type=positive_float, default=0.1, help="CA cell side [rad] (0.1)")
    add_chart_args(p)
    p.add_argument("--progress", action="store_true", help="progress bar on stderr")
    add_output_args(p)
    # the finder's parameters under this command's names (memory hints name these flags)
    p.set_defaults(func=run, param_flags={"n": "--sweep-n", "cell": "--ca-cell"})


def run(args: argparse.Namespace) -> int:
    """Run the hybrid method and print its summary."""
    from ..hybrid import hybrid

    robot = load_robot_from_args(args)
    task = build_task(robot, args)
    result = hybrid(
        task,
        finder=args.finder,
        sweep_n=args.sweep_n,
        ca_cell=args.ca_cell,
        progress=args.progress,
        **chart_options(args),
    )
    return finish(result, args)
