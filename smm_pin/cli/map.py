"""``smm map ROBOT --task … (--box X0 X1 Y0 Y1 Z0 Z1 --step H | --targets FILE) --out MAP_DIR``.

A workspace map: one method at every target of a box grid or a file, on a
local Dask cluster (default) or ``--scheduler tcp://HOST:PORT``, into a
Parquet dataset directory that a rerun resumes (:mod:`smm_pin.workspace`).
Pose and axis maps fix the orientation (``--orientation``) or the tool
direction (``--direction``) for every target.
"""

from __future__ import annotations

import argparse
import sys

from .common import add_robot_args, collision_settings, emit, positive_float, positive_int

_METHODS = ("auto", "sweep", "ca", "hybrid")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``map`` subcommand."""
    p = sub.add_parser(
        "map",
        help="workspace map: manifolds at every target of a grid, on Dask, resumable",
        description="Run a method at every target of a box grid (or a file of targets) on a "
        "local Dask cluster or --scheduler, one row per target (reachable, components, sizes, "
        "flags, time) into a Parquet dataset directory; rerunning resumes.",
    )
    add_robot_args(p)
    p.add_argument(
        "--task", choices=("position", "pose", "axis"), default="position", help="(position)"
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument(
        "--box", nargs=6, type=float, metavar=("X0", "X1", "Y0", "Y1", "Z0", "Z1"), help="[m]"
    )
    where.add_argument("--targets", metavar="FILE", help="x y z per line (.csv/.txt) or .npy")
    p.add_argument("--step", type=positive_float, default=None, help="grid spacing of --box [m]")
    p.add_argument(
        "--orientation", nargs=3, type=float, default=None, metavar=("R", "P", "Y"),
        help="pose task: the fixed roll pitch yaw of every target [rad]",
    )  # fmt: skip
    p.add_argument(
        "--direction", nargs=3, type=float, default=None, metavar=("DX", "DY", "DZ"),
        help="axis task: the fixed tool direction of every target",
    )  # fmt: skip
    p.add_argument("--tool-axis", choices=("x", "y", "z"), default="z", help="axis task (z)")
    p.add_argument("--method", choices=_METHODS, default="auto", help="(auto: sweep if it applies)")
    p.add_argument("--n", type=positive_int, default=None, help="sweep grid points per axis (300)")
    p.add_argument("--cell", type=positive_float, default=None, help="ca cell side [rad] (0.1)")
    p.add_argument(
        "--seeds", type=positive_int, default=None, help="ca box seed samples per round (4096)"
    )
    p.add_argument("--finder", choices=("auto", "sweep", "ca"), default=None, help="hybrid finder")
    p.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT",
        help="a running Dask scheduler (default: a local cluster on 127.0.0.1)",
    )  # fmt: skip
    p.add_argument(
        "--workers", type=positive_int, default=None,
        help="local cluster workers (default: the CPU count; at most 2 per CPU)",
    )  # fmt: skip
    p.add_argument(
        "--max-work", type=positive_float, default=None, metavar="SECONDS",
        help="refuse a map whose estimated CPU time is over this (default 3600 s)",
    )  # fmt: skip
    p.add_argument("--batch", type=positive_int, default=None, help="targets per Dask task")
    p.add_argument(
        "--symmetry", choices=("auto", "on", "off"), default="auto",
        help="half-plane shortcut for position maps of arms turning about base z (auto)",
    )  # fmt: skip
    p.add_argument("--out", required=True, metavar="MAP_DIR", help="map directory")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", action="store_true", help="progress bar on stderr")
    bar.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=run)


def _params(args: argparse.Namespace, method: str) -> dict:
    from ..exceptions import InvalidParameter

    given = {"--n": args.n, "--cell": args.cell, "--seeds": args.seeds, "--finder": args.finder}
    own = {"sweep": ("--n",), "ca": ("--cell", "--seeds"), "hybrid": ("--finder", "--n", "--cell")}
    if method == "auto":
        own["auto"] = ("--n", "--cell", "--seeds")
    for flag, value in given.items():
        if value is not None and flag not in own[method]:
            raise InvalidParameter(flag, value, f"not given with --method {method}")
    names = {
        "sweep": {"--n": "n"},
        "ca": {"--cell": "cell", "--seeds": "seeds"},
        "hybrid": {"--finder": "finder", "--n": "sweep_n", "--cell": "ca_cell"},
        "auto": {},
    }[method]
    return {names[f]: v for f, v in given.items() if v is not None and f in names}


def run(args: argparse.Namespace) -> int:
    """Compute (or resume) the map and print its summary."""
    from ..exceptions import InvalidParameter
    from ..workspace import compute_map, grid_targets, load_targets

    if args.box is not None:
        if args.step is None:
            raise InvalidParameter("--step", None, "a grid spacing [m] with --box")
        targets = grid_targets(args.box, args.step)
    else:
        if args.step is not None:
            raise InvalidParameter("--step", args.step, "only with --box")
        targets = load_targets(args.targets)
    orientation = {"pose": args.orientation, "axis": args.direction}.get(args.task)
    for flag, value, kind in (
        ("--orientation", args.orientation, "pose"),
        ("--direction", args.direction, "axis"),
    ):
        if value is not None and args.task != kind:
            raise InvalidParameter(flag, value, f"only with --task {kind}")
    if args.task != "position" and orientation is None:
        flag = "--orientation R P Y" if args.task == "pose" else "--direction DX DY DZ"
        raise InvalidParameter(flag.split()[0], None, f"{flag}: a {args.task} map fixes it")
    if args.method == "auto":
        flag = next((f for f, v in (("--n", args.n), ("--cell", args.cell),
                                    ("--seeds", args.seeds)) if v is not None), None)  # fmt: skip
        if flag is not None:
            value = {"--n": args.n, "--cell": args.cell, "--seeds": args.seeds}[flag]
            raise InvalidParameter(
                flag, value, "given with --method sweep (--n), ca (--cell, --seeds) or hybrid "
                "(--n, --cell): auto picks the method, so it cannot take its parameters"
            )  # fmt: skip
    progress = bool(args.progress) or (not args.no_progress and sys.stderr.isatty())
    df = compute_map(
        args.robot,
        targets,
        args.out,
        task=args.task,
        method=args.method,
        params=_params(args, args.method),
        frame=args.frame,
        locked_joints=args.lock,
        orientation=orientation,
        tool_axis=args.tool_axis,
        collisions=collision_settings(args),
        symmetry=args.symmetry,
        scheduler=args.scheduler,
        workers=args.workers,
        batch_size=args.batch,
        progress=progress,
        **({} if args.max_work is None else {"max_work_s": args.max_work}),
    )
    meta = df.attrs["smm_map"]
    missed = df.attrs.get("not_computed", {"count": 0})
    ok = df["error"].isna()
    counts = df.loc[ok, "components"].value_counts().sort_index()
    computed = df["seconds"] > 0
    summary = {
        "out": str(args.out),
        "robot": meta["spec"]["robot"],
        "task": meta["spec"]["task"],
        "method": meta["spec"]["method"],
        "params": meta["spec"]["params"],
        "targets": int(meta["targets"]["count"]),
        "stored": len(df),
        "computed": int(computed.sum()),
        "symmetry": meta["symmetry"],
        "reachable": int(df["reachable"].fillna(False).sum()),
        "errors": int((~ok).sum()),
        "components_histogram": {str(int(k)): int(v) for k, v in counts.items()},
        "seconds_total": float(df["seconds"].sum()),
        "seconds_per_computed_target": float(df.loc[computed, "seconds"].median())
        if computed.any()
        else 0.0,
        "not_computed": int(missed["count"]),
    }
    lines = [
        f"map {summary['out']}: {summary['targets']} targets ({summary['computed']} computed"
        + (f", {len(df)} stored" if len(df) != summary["targets"] else "")
        + f"), {summary['reachable']} reachable, {summary['errors']} errors",
        "components: "
        + (", ".join(f"{k}: {v} targets" for k, v in summary["components_histogram"].items())),
        f"method {summary['method']} {summary['params']}; median "
        f"{summary['seconds_per_computed_target']:.3g} s per computed target",
    ]
    emit(summary, args.json, lines)
    if missed["count"]:
        from ..workspace.engine import TargetsNotComputed

        raise TargetsNotComputed(missed["count"], meta["targets"]["count"], str(missed["error"]))
    return 0


def plot_map_dir(args: argparse.Namespace) -> int:
    """``smm plot MAP_DIR --out FIG.png|PAGE.html``: heat-map slices or a Meshcat page."""
    from pathlib import Path

    from ..workspace import read_map

    df = read_map(args.results[0])
    if Path(args.out).suffix.lower() in (".html", ".htm"):
        from ..workspace.html import write_map_html

        write_map_html(df, args.out)
        summary = {"out": str(args.out), "targets": len(df)}
        emit(summary, args.json, [f"wrote {args.out}: {len(df)} targets around the robot"])
        return 0
    from ..workspace.plot import plot_map

    summary = plot_map(df, args.out, axis=args.slice_axis, slices=args.slices, dpi=args.dpi)
    levels = ", ".join(f"{v:.3g}" for v in summary["slices"])
    emit(summary, args.json, [f"wrote {args.out}: {args.slice_axis} = {levels} m"])
    return 0
