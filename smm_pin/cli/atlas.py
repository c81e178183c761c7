"""``smm atlas ROBOT --target ...``: continuation (atlas of charts, or a traced curve)."""

from __future__ import annotations

import argparse
import math

from ..exceptions import InvalidParameter
from .common import (
    add_output_args,
    add_robot_args,
    add_task_args,
    build_task,
    finish,
    load_robot_from_args,
    nonnegative_int,
    positive_float,
    positive_int,
)

#: Defaults and choices of the atlas options, kept here so that building the parser
#: imports neither the atlas nor SciPy (a test checks they equal the library's:
#: ``smm_pin.atlas.build.SEEDINGS`` / ``DEFAULT_CA_CELL``, ``smm_pin.atlas.cuts.
#: DEFAULT_ALPHA_MIN``, ``smm_pin.finder.FINDERS``,
#: ``smm_pin.components.unseen.DEFAULT_UNSEEN_BOUND``,
#: ``smm_pin.atlas.collide.COLLISION_RESOLUTION``).
SEEDINGS = ("finder", "random")
DEFAULT_CA_CELL = 0.1
DEFAULT_ALPHA_MIN = 0.01
FINDERS = ("auto", "sweep", "ca")
DEFAULT_UNSEEN_BOUND = 0.01
DEFAULT_COLLISION_RESOLUTION = 1e-3


def add_chart_args(p: argparse.ArgumentParser) -> None:
    """The atlas parameters (shared with ``smm hybrid``); defaults are the paper's."""
    p.add_argument("--sigma", type=positive_float, default=0.3, help="chart radius σ [rad]")
    p.add_argument("--epsilon", type=positive_float, default=0.1, help="C1 tolerance ε [rad]")
    p.add_argument(
        "--theta", type=positive_float, default=math.pi / 6, help="C2 angle θ [rad] (< π/2)"
    )
    p.add_argument("--beta", type=positive_float, default=0.8, help="step reduction β (0..1)")
    p.add_argument(
        "--alpha-min",
        type=positive_float,
        default=DEFAULT_ALPHA_MIN,
        help=f"step floor: smallest step fraction α before a cut (default {DEFAULT_ALPHA_MIN})",
    )
    p.add_argument("--max-charts", type=positive_int, default=100_000, help="stop after K charts")
    p.add_argument(
        "--collision-resolution",
        type=positive_float,
        default=DEFAULT_COLLISION_RESOLUTION,
        metavar="RAD",
        help="with collisions (--scene, self-collision): how closely a chart cut at a "
        f"collision boundary is located along the step [rad] (default "
        f"{DEFAULT_COLLISION_RESOLUTION:g})",
    )


#: The options :func:`add_chart_args` adds, as keyword names of the atlas functions.
CHART_OPTIONS = (
    "sigma",
    "epsilon",
    "theta",
    "beta",
    "alpha_min",
    "max_charts",
    "collision_resolution",
)


def chart_options(args: argparse.Namespace) -> dict:
    """The atlas parameters parsed by :func:`add_chart_args`, as keyword arguments."""
    return {name: getattr(args, name) for name in CHART_OPTIONS}


def completeness_lines(s: dict) -> list[str]:
    """Text lines of the seeding, coverage and completeness figures of a summary ``s``."""
    lines = []
    if "finder_points_checked" in s:
        lines.append(
            f"seeding: {s['finder']} found {s['finder_components']} components "
            f"(complete: {s['finder_complete']}); {s['finder_points_covered']} of "
            f"{s['finder_points_checked']} finder points within σ of a chart"
        )
    if "finder_component_hits" in s:
        lines.append(
            f"seeding: {s['finder']} hits per component {s['finder_component_hits']}, "
            f"unseen mass {s['finder_unseen_mass']:.3g} (bound {s['finder_unseen_bound']:g})"
        )
    if "component_hits" in s:
        lines.append(
            f"seeding: {s['starts_tried']} random starts, hits per component "
            f"{s['component_hits']}, unseen mass {s['unseen_mass']:.3g} "
            f"(bound {s['unseen_bound']:g}, met: {s['unseen_bound_met']})"
        )
    if s.get("collisions") is not None and "cuts_at_collision" in s:
        pairs = ", ".join(f"{k} ×{v}" for k, v in (s.get("collision_cut_pairs") or {}).items())
        lines.append(
            f"collisions: {s['cuts_at_collision']} charts cut at a collision boundary"
            + (f" ({pairs})" if pairs else "")
            + f"; {s.get('finder_points_colliding', 0)} finder points in collision skipped"
            + (f"; min clearance {s['min_clearance']:.3g} m" if s.get("min_clearance") else "")
        )
    if any(s.get("component_singular") or []):
        flags = s["component_singular"]
        lines.append(f"singular components: {[k for k, f in enumerate(flags) if f]}")
    for w in s.get("warnings") or []:
        lines.append(f"warning: {w}")
    for d in s.get("disagreements") or []:
        lines.append(f"disagreement: {d}")
    for d in s.get("finder_decides") or []:
        lines.append(f"finder decides: {d}")
    if s.get("empty_reason"):
        lines.append(f"empty: {s['empty_reason']}")
    return lines


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``atlas`` subcommand."""
    p = sub.add_parser(
        "atlas",
        help="continuation: an atlas of charts (r ≥ 2) or a traced curve (r = 1), any URDF",
        description="Cover a self-motion manifold with charts (Henderson; Jaillet & Porta). "
        "Defaults are the paper's θ = π/6, ε = 0.1, σ = 0.3, β = 0.8.",
    )
    add_robot_args(p)
    add_task_args(p)
    add_chart_args(p)
    p.add_argument(
        "--seed-config",
        nargs="+",
        default=None,
        metavar="Q",
        help="seed configuration (n joint values [rad / m]); default: a random start projected",
    )
    p.add_argument(
        "--all-components",
        action="store_true",
        help="every disjoint manifold (seeded by a complete finder, see --seeding)",
    )
    p.add_argument(
        "--seeding",
        choices=SEEDINGS,
        default="finder",
        help="with --all-components: 'finder' (default: the sweep where a plugin applies, "
        "else CA; every finder point checked to be covered) or 'random' (random starts "
        "until the Good–Turing unseen mass ≤ --unseen-bound; never complete)",
    )
    p.add_argument(
        "--finder", choices=FINDERS, default="auto", help="finder of --seeding finder (auto)"
    )
    p.add_argument(
        "--ca-cell",
        type=positive_float,
        default=DEFAULT_CA_CELL,
        help=f"cell side of the CA finder [rad] (default {DEFAULT_CA_CELL})",
    )
    p.add_argument(
        "--starts",
        type=positive_int,
        default=200,
        help="random starts: for one seed, or per batch with --seeding random (default 200)",
    )
    p.add_argument(
        "--max-starts",
        type=positive_int,
        default=5000,
        help="random-start budget of --seeding random (default 5000)",
    )
    p.add_argument(
        "--unseen-bound",
        type=positive_float,
        default=DEFAULT_UNSEEN_BOUND,
        help=f"Good–Turing unseen-mass bound of --seeding random (default {DEFAULT_UNSEEN_BOUND})",
    )
    p.add_argument("--rng-seed", type=nonnegative_int, default=0, help="seed of the random starts")
    p.add_argument(
        "--no-sweep",
        action="store_true",
        help="with --all-components: never use the sweep as the finder",
    )
    add_output_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the atlas and print its summary."""
    from ..atlas import all_components, build_atlas

    robot = load_robot_from_args(args)
    task = build_task(robot, args)
    options = dict(chart_options(args), rng=args.rng_seed, starts=args.starts)
    if args.all_components:
        if args.seed_config is not None:
            raise InvalidParameter(
                "--seed-config", " ".join(args.seed_config), "not given with --all-components"
            )
        result = all_components(
            task,
            seeding=args.seeding,
            finder=args.finder,
            ca_cell=args.ca_cell,
            max_starts=args.max_starts,
            unseen_bound=args.unseen_bound,
            use_sweep=not args.no_sweep,
            **options,
        )
    else:
        seed = None
        if args.seed_config is not None:
            try:
                seed = [float(v) for v in args.seed_config]
            except ValueError as err:
                raise InvalidParameter(
                    "--seed-config", " ".join(args.seed_config), f"{robot.nq} numbers"
                ) from err
        result = build_atlas(task, seed, **options)
    s = result.summary()
    lines = [
        f"atlas: {s['robot']} {s['task']} target {s['target']}",
        f"manifold dimension: {s['dimension']}   charts: {s['charts']}   "
        f"components: {s['components']} {s['component_sizes']}",
        f"time: {s['seconds']:.3f} s ({s['charts_per_second']} charts/s; projection "
        f"{s['seconds_projection']:.3f} s, tangent {s['seconds_tangent']:.3f} s, "
        f"search {s['seconds_search']:.3f} s, clipping {s['seconds_clipping']:.3f} s)",
        f"max residual: {s['max_residual']:.3g}   complete: {s['complete']}   "
        f"singular: {s['singular']}   boundary charts: {s['boundary_charts']}",
    ]
    if "closed_curves" in s:
        lines.append(f"curves: {s['closed_curves']} closed, {s['open_curves']} open")
    lines += completeness_lines(s)
    if getattr(args, "out", None):
        lines.append(f"out: {args.out}")
    return finish(result, args, lines)
