"""``smm ca ROBOT --target ... [--cell H] [--seeds S] [--out F.npz] [--json]``: cellular automata.

The grid search of Wu, Zhao & Xie (2023): every self-motion manifold inside the
joint box, on any URDF robot, one representative per occupied cell. The
summary (docs/formats.md) adds ``cells``, ``cells_visited``, ``cells_occupied``,
``cells_per_second``, the grid and the seeding figures, and the completeness
fields: ``complete``, ``component_hits``, ``samples``, ``unseen_mass``,
``unseen_bound``, ``seed_rounds``, ``component_singular``, ``component_rank``,
``empty_reason``.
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
    nonnegative_int,
    positive_float,
    positive_int,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``ca`` subcommand."""
    p = sub.add_parser(
        "ca",
        help="cellular automata: every manifold in the joint box on a grid of cells, any URDF",
        description="Grid the joint box into cells of side H (periodic joints wrap), seed from a "
        "projected stratified sample, propagate occupied cells to the face neighbours the "
        "manifold crosses until no new cell is found; components from cell adjacency.",
    )
    add_robot_args(p)
    add_task_args(p)
    p.add_argument(
        "--cell", type=positive_float, default=0.05, help="cell side H [rad] (default 0.05)"
    )
    p.add_argument(
        "--seeds", type=positive_int, default=4096, help="stratified seed samples (default 4096)"
    )
    p.add_argument(
        "--rng-seed", type=nonnegative_int, default=0, help="seed of the sample (default 0)"
    )
    p.add_argument(
        "--max-cells",
        type=positive_int,
        default=2_000_000,
        help="stop after this many occupied cells; a search the cap stops is refused, its "
        "components being fragments (default 2,000,000)",
    )
    p.add_argument(
        "--margin",
        type=float,
        default=0.5,
        help="face enlargement for the linear candidate bound, in cell sides (default 0.5)",
    )
    p.add_argument(
        "--unseen-bound",
        type=float,
        default=0.01,
        help="complete only when the Good–Turing unseen mass of the seed hits is at most "
        "this (default 0.01)",
    )
    p.add_argument(
        "--max-rounds",
        type=positive_int,
        default=8,
        help="seeding rounds at most, the sample budget (default 8)",
    )
    p.add_argument(
        "--limit-share",
        type=float,
        default=0.25,
        help="joint-limit face samples per round, as a fraction of --seeds (default 0.25)",
    )
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", action="store_true", help="progress bar on stderr")
    bar.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_output_args(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the automaton and print its summary."""
    from ..ca import cellular_automata

    robot = load_robot_from_args(args)
    task = build_task(robot, args)
    progress = bool(args.progress) or (not args.no_progress and sys.stderr.isatty())
    result = cellular_automata(
        task,
        cell=args.cell,
        seeds=args.seeds,
        seed=args.rng_seed,
        max_cells=args.max_cells,
        margin=args.margin,
        unseen_bound=args.unseen_bound,
        max_rounds=args.max_rounds,
        limit_share=args.limit_share,
        progress=progress,
    )
    if result.info.get("max_cells_hit"):  # fragments of a grid search stopped early
        from ..exceptions import InvalidParameter

        raise InvalidParameter(
            "--max-cells",
            args.max_cells,
            "a cap the search does not hit (it stopped at "
            f"{result.info.get('cells_occupied', result.points):,} occupied cells: the "
            "components are fragments, not manifolds; nothing written); raise --max-cells "
            "or use a coarser --cell",
        )
    return finish(result, args)
