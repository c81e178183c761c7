"""``smm path F.npz [--compare G.npz] [--component K] [--from Q --to Q] [--step S] --out P.npz``.

A continuous self-motion on one component of a result (see :mod:`smm_pin.motion.path`).
With ``--compare G.npz`` (a result of the same task, e.g. an atlas beside a
sweep) the same path is taken on both and compared (:mod:`smm_pin.motion.path_compare`):
per path its length, largest step, largest task error and time, and the
discrete Fréchet and Hausdorff distances between them; ``--out`` then writes
both paths in one file for ``smm animate --html``.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from .common import add_output_args, finish, positive_float, positive_int

if TYPE_CHECKING:
    from ..manifold import ManifoldSet

#: Default ``--step`` [rad] (= :data:`smm_pin.motion.path.DEFAULT_STEP`, kept here so that
#: building the parser does not import SciPy; a test checks both agree).
DEFAULT_STEP = 0.05


def add_path_args(p: argparse.ArgumentParser) -> None:
    """``--component``, ``--from``, ``--to``, ``--step``, ``--neighbors`` (shared with animate)."""
    p.add_argument(
        "--component",
        type=int,
        default=None,
        metavar="K",
        help="component label (default: the one nearest --from, else the largest)",
    )
    p.add_argument(
        "--from",
        dest="start",
        nargs="+",
        type=float,
        default=None,
        metavar="Q",
        help="start configuration, n joint values [rad] (alone: a loop through it)",
    )
    p.add_argument(
        "--to",
        dest="goal",
        nargs="+",
        type=float,
        default=None,
        metavar="Q",
        help="goal configuration, n joint values [rad] (needs --from)",
    )
    p.add_argument(
        "--step",
        type=positive_float,
        default=DEFAULT_STEP,
        help=f"largest joint-space distance between frames [rad] (default {DEFAULT_STEP})",
    )
    p.add_argument(
        "--neighbors",
        type=_at_least_two,
        default=10,
        help="k ≥ 2 of the nearest-neighbour graph when the result stores none (default 10)",
    )
    p.add_argument(
        "--loop",
        action="store_true",
        help="a closed self-motion that makes a full turn of a periodic joint (the first one "
        "a loop of the component winds around; says so when none does)",
    )
    p.add_argument(
        "--turn",
        default=None,
        metavar="JOINT",
        help="with --loop: the joint to turn (name or index; default: any)",
    )


def _at_least_two(text: str) -> int:
    """Argparse type of ``--neighbors``: a 1-NN graph has no loop (MIN_NEIGHBORS = 2)."""
    value = positive_int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be an integer ≥ 2 (a 1-NN graph has no loop)"
        )
    return value


def compute_path(
    args: argparse.Namespace, result: ManifoldSet, *, max_frames: int | None = None
) -> ManifoldSet:
    """Run :func:`self_motion_path` with the parsed options.

    With ``--loop`` on a result that stores no neighbour graph (a sweep), the
    graph is the 1-skeleton of the result's topology complex
    (:func:`smm_pin.topology.complex_edges`: across seams and folds), so that a
    loop around the whole component exists in it.

    Args:
        args: the parsed options.
        result: the result to take the path on.
        max_frames: the caller's frame budget (``smm animate``'s ``--max-frames``), or
            None for the path module's own :data:`~smm_pin.motion.path.MAX_FRAMES`.
    """
    from ..exceptions import InvalidParameter
    from ..motion.path import result_edges, self_motion_path

    turn = None
    if getattr(args, "loop", False) or getattr(args, "turn", None) is not None:
        if args.goal is not None:
            raise InvalidParameter("--loop", "with --to", "a loop (no --to)")
        turn = (
            "any" if args.turn is None else (int(args.turn) if args.turn.isdigit() else args.turn)
        )
        if result_edges(result) is None:
            from ..topology import complex_edges

            result.arrays["grid_edges"] = complex_edges(result)
    options = {} if max_frames is None else {"max_frames": max_frames}
    try:
        return self_motion_path(
            result,
            component=args.component,
            start=args.start,
            goal=args.goal,
            step=args.step,
            neighbors=args.neighbors,
            turn=turn,
            **options,
        )
    except InvalidParameter as err:
        if err.name != "step" or max_frames is None:
            raise
        raise InvalidParameter("--step", err.value, f"{err.valid}; or raise --max-frames") from None


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``path`` subcommand."""
    p = sub.add_parser(
        "path",
        help="a continuous self-motion on one component (loop, or between two configurations)",
    )
    p.add_argument("result", metavar="F.npz", help="a result file (sweep, atlas, ca, …)")
    p.add_argument(
        "--compare",
        metavar="G.npz",
        default=None,
        help="a second result of the same task: take the same path on it and compare",
    )
    add_path_args(p)
    add_output_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute the path, save it with ``--out``, print its summary."""
    from ..manifold import ManifoldSet

    result = ManifoldSet.load(args.result)
    if args.compare:
        return _compare(args, result)
    path = compute_path(args, result)
    path.params["source"] = str(args.result)
    return finish(path, args)


def _compare(args: argparse.Namespace, result: ManifoldSet) -> int:
    """``--compare``: the same path on both results, the table (or JSON), ``--out`` both."""
    from pathlib import Path

    from ..manifold import ManifoldSet
    from ..motion.path_compare import compare_paths
    from .common import emit

    other = ManifoldSet.load(args.compare)
    cmp = compare_paths(
        result,
        other,
        start=args.start,
        goal=args.goal,
        component=args.component,
        step=args.step,
        neighbors=args.neighbors,
        names=(Path(args.result).name, Path(args.compare).name),
    )
    summary = cmp.to_dict()
    if args.out:
        cmp.to_manifold_set().save(args.out)
        summary["out"] = str(args.out)
    lines = [cmp.table()] + ([f"out: {args.out}"] if args.out else [])
    emit(summary, args.json, lines)
    return 0
