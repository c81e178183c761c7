"""``smm topology F.npz [--json] [--no-check]``: the shape of every component of a result.

Per component: dimension, closed or its boundary curves (r = 2) / end points
(r = 1) and what cuts them, Euler characteristic, orientability, genus, full
turns, the complex it was computed from, its resolution and the confidence
(see :mod:`smm_pin.topology`). ``--json`` prints the topology JSON (docs/topology.md).
"""

from __future__ import annotations

import argparse

from .common import emit


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``topology`` subcommand."""
    p = sub.add_parser(
        "topology",
        help="the shape of every component: χ, boundary, genus, full turns (with a check)",
    )
    p.add_argument("result", metavar="F.npz", help="a result file (sweep, atlas, ca, hybrid)")
    p.add_argument(
        "--no-check",
        dest="check",
        action="store_false",
        help="skip the second computation at another resolution (sweep results)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Load the result, compute its topology, print the table (or the JSON)."""
    from ..manifold import ManifoldSet
    from ..topology import component_topology

    result = ManifoldSet.load(args.result)
    report = component_topology(result, check=args.check)
    summary = {"source": str(args.result), **report.to_dict()}
    lines = [
        f"{result.method} result {args.result}: {len(report.components)} components "
        f"({report.seconds:.2f} s)",
        *report.table(),
    ]
    for c in report.components:
        cuts = sorted({cut for b in c.boundary or [] for cut in b["cut_by"]})
        how = f"{c.complex} {c.resolution}"
        if c.check is not None:
            verdict = "agrees" if c.check["agrees"] else "DIFFERS"
            how += f"; check at {c.check['resolution']}: {verdict}"
        lines.append(
            f"  component {c.component}: {how}" + (f"; cut by {', '.join(cuts)}" if cuts else "")
        )
        lines += [f"    note: {n}" for n in c.notes]
    emit(summary, args.json, lines)
    return 0
