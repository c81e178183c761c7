"""``smm compare``: the paper's Table 2 beside this machine's figures, methods matched.

``smm compare [ROBOT] [--target X Y Z] [--repeat R] [--full] [--json] [--report OUT.md]``
runs, on one target, the sweep (N = 300; with ``--full`` also N = 6000 and the
refined sweep) when a plugin models the robot, the cellular automaton, the
atlas on all components seeded by random starts only, and the hybrid; prints
the median runtime over R runs, points, components, coverage of each method
by the reference and of the reference by it, and the largest residual. A
disagreement between methods is printed, and makes the exit status 1. ROBOT
defaults to dh5; ``--robot NAME`` is the deprecated spelling.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from .common import (
    add_robot_args,
    add_task_args,
    build_task,
    emit,
    input_files,
    load_robot_from_args,
    positive_float,
    positive_int,
)

if TYPE_CHECKING:
    from ..compare import Comparison


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` subcommand."""
    p = sub.add_parser("compare", help="run every method on one target and compare them")
    add_robot_args(p, optional=True)
    add_task_args(p)
    add_compare_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--report", default=None, metavar="OUT.md", help="write a Markdown report")
    p.set_defaults(func=run, file_outputs=("report",))


def add_compare_args(p: argparse.ArgumentParser) -> None:
    """``--repeat``, ``--full``, ``--ca-cell`` (shared with ``smm demo``)."""
    p.add_argument("--repeat", type=positive_int, default=1, help="runs per method (median)")
    p.add_argument(
        "--full",
        action="store_true",
        help="also the sweep at N = 6000 and the refined sweep: about 4 GB of memory "
        "(measured peak 4.0 GB on the paper's case, whatever --repeat; docs/limits.md); "
        "refused up front when the estimate exceeds the memory budget (8 GiB, or "
        "SMM_MEMORY_BUDGET)",
    )
    p.add_argument(
        "--ca-cell",
        type=positive_float,
        default=0.05,
        help="cellular-automaton cell side [rad] (default 0.05)",
    )


def report_markdown(comparison: Comparison, title: str) -> str:
    """A Markdown report: machine, the table, matches, disagreements."""
    from ..bench.runner import machine

    info = machine()
    lines = [
        f"# {title}",
        "",
        f"Machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}. "
        "Paper: i7-9700F, Python (its Table 2). Times are medians of the runs given; "
        "coverage is the largest wrap-around distance [rad] between matched components.",
        "",
        comparison.table(),
        "",
        f"Methods agree: {'yes' if comparison.agree else 'NO'}",
    ]
    if comparison.disagreements:
        lines += ["", "Disagreements:", *[f"- {d}" for d in comparison.disagreements]]
    return "\n".join(lines) + "\n"


def run_comparison(args: argparse.Namespace) -> tuple[Comparison, str]:
    """Build the task from ``args``, run the comparison, return it with a title."""
    from ..compare import compare_methods

    # memory hints: only --full's N = 6000 sweep has a way out here (smm demo shares this)
    args.param_flags = {"n": "leave out --full"} if getattr(args, "full", False) else {}
    robot = load_robot_from_args(args)
    task = build_task(robot, args)

    def say(line: str) -> None:
        if not args.json:
            print(line, file=sys.stderr, flush=True)

    comparison = compare_methods(
        task, repeat=args.repeat, progress=say, full=args.full, ca_cell=args.ca_cell
    )
    title = f"{robot.name}, {task.kind} task at {task.target_numbers()}"
    return comparison, title


def run(args: argparse.Namespace) -> int:
    """Run the comparison; exit 1 when the methods disagree."""
    from ..bench.runner import machine
    from ..files import atomic_write_text

    comparison, title = run_comparison(args)
    text = report_markdown(comparison, title)
    if args.report:
        atomic_write_text(args.report, text, inputs=input_files(args))
    summary = {"title": title, "machine": machine(), **comparison.to_dict()}
    if args.report:
        summary["report"] = args.report
    emit(summary, args.json, [text])
    return 0 if comparison.agree else 1
