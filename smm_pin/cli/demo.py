"""``smm demo``: the paper's case end to end, in well under a minute.

At the paper's target p = [0.2, 0, 0.3] m on the dh5 arm: computes the
manifolds with every method, prints the comparison table (the paper's Table 2
beside this machine's figures), writes the plots and a standalone HTML
animation of a self-motion, and says where the files are.

To stay quick it runs each method once and the cellular automaton at a cell
side of 0.1 rad (``smm compare --ca-cell 0.05 --repeat 5`` for the benchmark
figures).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..exceptions import OutputFileError
from .common import emit
from .compare import report_markdown, run_comparison


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser(
        "demo", help="the paper's case end to end: manifolds, comparison, plots, animation"
    )
    p.add_argument("--out-dir", default="smm_demo", help="folder for the files (smm_demo)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo; exit 1 if the methods disagree."""
    from ..files import atomic_write_text, check_output_path
    from ..motion.path import self_motion_path
    from ..viz.html import write_animation_html
    from ..viz.plot import plot_manifolds

    t0 = time.perf_counter()
    out = Path(args.out_dir)
    if out.exists() and not out.is_dir():
        raise OutputFileError(str(out), "it is a file; --out-dir takes a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputFileError(str(out), err.strerror or str(err)) from err
    check_output_path(out / "comparison.md")  # a folder we can write in, before computing
    ns = argparse.Namespace(
        robot="dh5",
        frame=None,
        lock=None,
        task="position",
        target=None,
        tool_axis="z",
        repeat=1,
        full=False,
        ca_cell=0.1,
        json=args.json,
    )
    comparison, title = run_comparison(ns)
    files: dict[str, str] = {}
    for name, result in comparison.results.items():
        files[f"{name}.npz"] = str(result.save(out / f"{name}.npz"))
    report = report_markdown(comparison, f"smm demo: {title}")
    atomic_write_text(out / "comparison.md", report)
    files["comparison.md"] = str(out / "comparison.md")
    sweep, atlas = comparison.results.get("sweep"), comparison.results["hybrid"]
    pair = [r for r in (sweep, atlas) if r is not None]
    plot_manifolds(pair, out / "manifolds.png", axes=["q4", "q5", "q1"])
    files["manifolds.png"] = str(out / "manifolds.png")
    path = self_motion_path(atlas)
    path.save(out / "self_motion.npz")
    write_animation_html(path, out / "self_motion.html", ghosts=3)
    files["self_motion.html"] = str(out / "self_motion.html")
    seconds = time.perf_counter() - t0
    summary = {"title": title, **comparison.to_dict(), "files": files, "seconds": seconds}
    lines = [
        report,
        f"Files in {out}/:",
        *[f"  {Path(p).name}" for p in files.values()],
        f"Open {out / 'self_motion.html'} in a browser to watch a self-motion "
        "(the tool stays on the target while the arm moves).",
        f"demo took {seconds:.1f} s",
    ]
    emit(summary, args.json, lines)
    return 0 if comparison.agree else 1
