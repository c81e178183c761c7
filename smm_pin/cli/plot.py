"""``smm plot F.npz [G.npz ...] --out FIG.png [--axes q4 q5 q1]``.

3-D projections of results coloured by component (the paper's Fig. 6), side by side.
A plan file (``smm plan --out``) is drawn as joint trajectories instead
(:func:`smm_pin.viz.plan_plot.plot_plan`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_collision_args, collision_settings, emit, positive_float, positive_int

#: Default ``--max-points`` (= :data:`smm_pin.viz.plot.DEFAULT_MAX_POINTS`, kept here so
#: that building the parser does not import Matplotlib; a test checks both agree).
DEFAULT_MAX_POINTS = 30_000


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plot`` subcommand."""
    p = sub.add_parser(
        "plot", help="3-D projections of results coloured by component (side by side)"
    )
    p.add_argument(
        "results", nargs="+", metavar="F.npz", help="result files, one panel each; or a MAP_DIR"
    )
    p.add_argument(
        "--out", required=True, metavar="FIG.png", help="image file (MAP_DIR: .png or .html)"
    )
    p.add_argument("--slice-axis", choices=("x", "y", "z"), default="z", help="MAP_DIR slices")
    p.add_argument("--slices", type=positive_int, default=4, help="MAP_DIR: slices drawn (4)")
    p.add_argument(
        "--axes", nargs=3, default=None, metavar="AXIS", help="three joints: q4 q5 q1 or names"
    )
    p.add_argument(
        "--overlay", action="store_true", help="draw all files in one panel (e.g. a set and a path)"
    )
    p.add_argument(
        "--max-points",
        type=positive_int,
        default=DEFAULT_MAX_POINTS,
        help=f"points drawn per result, subsampled beyond (default {DEFAULT_MAX_POINTS:,})",
    )
    p.add_argument(
        "--size", nargs=2, type=positive_float, default=None, metavar=("W", "H"), help="[inch]"
    )
    p.add_argument("--dpi", type=positive_int, default=100, help="dots per inch (default 100)")
    p.add_argument(
        "--color",
        choices=("component", "clearance", "free"),
        default="component",
        help="colour points by component (default), by clearance (red at contact), or "
        "free/colliding; clearance comes from the result or the collision options",
    )
    p.add_argument(
        "--topology",
        action="store_true",
        help="name each component by its shape in the legend (closed, genus, full turns; "
        "see smm topology)",
    )
    add_collision_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run, file_outputs=("out",))


def run(args: argparse.Namespace) -> int:
    """Load the files and draw them."""
    if len(args.results) == 1 and Path(args.results[0]).is_dir():
        from .map import plot_map_dir

        return plot_map_dir(args)
    from ..manifold import ManifoldSet
    from ..viz.plot import plot_manifolds

    results = [ManifoldSet.load(f) for f in args.results]
    if any(r.method == "plan" for r in results):
        return _plot_plan(args, results)
    panels = [results] if args.overlay else [[r] for r in results]
    summary = plot_manifolds(
        panels,
        args.out,
        axes=args.axes,
        max_points=args.max_points,
        size=tuple(args.size) if args.size else None,
        dpi=args.dpi,
        color=args.color,
        collisions=collision_settings(args),
        topology=args.topology,
    )
    lines = [f"wrote {summary['out']} ({summary['width']}×{summary['height']} px)"]
    for f, panel in zip(
        args.results if not args.overlay else ["+".join(args.results)],
        summary["panels"],
        strict=True,
    ):
        total = sum(panel["points"])
        note = "" if panel["drawn"] >= total else " (subsampled for display)"
        lines.append(f"{f}: {panel['drawn']:,} of {total:,} points drawn{note}")
    emit(summary, args.json, lines)
    return 0


def _plot_plan(args: argparse.Namespace, results: list) -> int:
    """One plan file: its joint trajectories, the baseline dashed."""
    from ..exceptions import InvalidParameter
    from ..viz.plan_plot import plot_plan

    if len(results) != 1:
        raise InvalidParameter(
            "results", len(results), "one plan file alone (a plan is drawn as joint trajectories)"
        )
    summary = plot_plan(
        results[0], args.out, size=tuple(args.size) if args.size else None, dpi=args.dpi
    )
    lines = [
        f"wrote {summary['out']} ({summary['width']}×{summary['height']} px): "
        f"{summary['joints']} joints over {summary['waypoints']} waypoints"
        + (
            f", baseline {summary['baseline_frames']} waypoints (dashed)"
            if summary["baseline_frames"]
            else ""
        )
    ]
    emit(summary, args.json, lines)
    return 0
