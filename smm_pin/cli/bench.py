"""``smm bench [--case NAME ...] [--repeat R] [--json]``: median timings on this machine.

Each case announces itself on stderr when it starts (``bench: [3/11] NAME (R runs)``),
so a run piped into a file or another command shows progress (the whole set took
101 s on a 2-core machine when issue 20 was filed); stdout keeps the table, or the one JSON object.
"""

from __future__ import annotations

import argparse
import sys

from ..exceptions import InvalidParameter
from .common import emit, positive_int


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` subcommand."""
    p = sub.add_parser("bench", help="time the methods on this machine (median of repeats)")
    p.add_argument("--case", nargs="+", default=None, metavar="NAME", help="cases to run")
    p.add_argument("--list", action="store_true", help="list the cases and exit")
    p.add_argument("--repeat", type=positive_int, default=5, help="runs per case (default 5)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the selected cases and print a table (or JSON)."""
    from ..bench.runner import cases, machine, run_case

    known = cases()
    if args.list:
        if args.json:
            listing = [{"case": n, "description": c.description} for n, c in known.items()]
            emit({"cases": listing}, True)
            return 0
        for name, case in known.items():
            print(f"{name:<28} {case.description}")
        return 0
    names = args.case or list(known)
    for name in names:
        if name not in known:
            raise InvalidParameter("benchmark case", name, f"one of {', '.join(known) or '(none)'}")
    info = machine()
    if not args.json:
        print(f"machine: {info['cpu']} ({info['cores']} cores), Python {info['python']}")
        print(f"{'case':<28} {'median [s]':>11} {'min [s]':>9} {'paper [s]':>10}  figures")
    results = []
    for i, name in enumerate(names, 1):
        print(f"bench: [{i}/{len(names)}] {name} ({args.repeat} runs)", file=sys.stderr, flush=True)
        r = run_case(known[name], args.repeat)
        results.append(r)
        if not args.json:
            extra = {k: v for k, v in r.items() if k not in _COLUMNS}
            paper = f"{r['paper_s']:.2f}" if r["paper_s"] else "-"
            figs = ", ".join(f"{k}={_fmt(v)}" for k, v in extra.items())
            print(
                f"{name:<28} {r['median_s']:>11.4f} {r['min_s']:>9.4f} {paper:>10}  {figs}",
                flush=True,
            )
    summary = {"machine": info, "repeat": args.repeat, "results": results}
    if args.json:
        emit(summary, True)
    return 0


_COLUMNS = ("case", "description", "repeat", "median_s", "min_s", "max_s", "paper_s")


def _fmt(v: object) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
