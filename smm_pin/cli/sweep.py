"""``smm sweep [ROBOT] --target X Y Z [--n N] [--cluster grid|dbscan|none] [--refine]``.

The analytic sweep (paper §3) for a robot with a closed-form plugin. Output as
every method's (docs/formats.md): the summary (``--json``: one object on stdout)
and ``--out F.npz``.
An unreachable target is not an error: zero points, exit 0, and the reason in
``empty_reason``. A target on the base axis, or a robot no plugin models, is
bad input (exit 2, one line). ROBOT defaults to dh5; ``--robot NAME`` is the
deprecated spelling.
"""

from __future__ import annotations

import argparse
import sys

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
    """Add the ``sweep`` subcommand."""
    p = sub.add_parser(
        "sweep",
        help="analytic sweep with a closed-form IK plugin (dh5; 7-DOF arms with [analytic])",
        description="Grid the redundant joints (N per axis, both ends included), solve all "
        "closed-form IK branches, cluster into disjoint self-motion manifolds.",
    )
    add_robot_args(p, optional=True)
    add_task_args(p)
    p.add_argument("--n", type=positive_int, default=300, help="grid points per axis (300)")
    p.add_argument(
        "--cluster",
        choices=("grid", "dbscan", "none"),
        default="grid",
        help="grid-graph connectivity (default, linear), DBSCAN with wrap-around, or none",
    )
    ref = p.add_mutually_exclusive_group()
    ref.add_argument(
        "--refine",
        action="store_true",
        default=None,
        help="add points along the folds (default with --cluster dbscan)",
    )
    ref.add_argument(
        "--no-refine",
        dest="refine",
        action="store_false",
        help="no fold points, even with --cluster dbscan (its count is then unreliable)",
    )
    p.add_argument("--eps", type=positive_float, default=None, help="DBSCAN radius [rad]")
    p.add_argument(
        "--check",
        choices=("sample", "all"),
        default="sample",
        help="residual check: closed form on about 2,000 points (default) or on all",
    )
    p.add_argument("--progress", action="store_true", help="progress bar on stderr")
    add_output_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the sweep and print its summary."""
    from ..sweep import sweep

    robot = load_robot_from_args(args)
    task = build_task(robot, args)
    if args.n < 2:
        from ..exceptions import InvalidParameter

        raise InvalidParameter("--n", args.n, "an integer >= 2")
    progress = bool(args.progress) or (not args.json and sys.stderr.isatty() and args.n >= 2000)
    result = sweep(
        task,
        n=args.n,
        cluster=args.cluster,
        refine=args.refine,
        progress=progress,
        eps=args.eps,
        check=args.check,
    )
    return finish(result, args)
