"""``smm animate F.npz [--component K] (--html OUT.html | --serve)``: watch a self-motion.

F.npz is a path file (``smm path``), a plan (``smm plan --out``: the arm plays the
plan along its tool path, :mod:`smm_pin.viz.plan_html`) or any result, from which a path is computed
first (same options as ``smm path``), or a path comparison (``smm path A --compare
B --out F.npz``), whose two paths play side by side (:mod:`smm_pin.viz.compare_html`).
``--html`` writes a standalone page that plays in any browser with no server;
``--serve`` serves it on 127.0.0.1 only until Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from .common import add_collision_args, collision_settings, emit, positive_float, positive_int
from .path import add_path_args, compute_path

#: Default ``--host`` (= :data:`smm_pin.viz.server.DEFAULT_HOST`, kept here so that
#: building the parser does not import the HTTP server; a test checks both agree).
DEFAULT_HOST = "127.0.0.1"

#: ``--fps`` range: a browser draws at most a few hundred frames a second, and below one
#: frame a second an animation is a slide show (0 s or 6.8e11 s pages otherwise).
FPS_RANGE = (1.0, 240.0)
#: Default ``--max-frames``: a page's frame budget. A dh5 page costs ≈ 340 bytes a frame
#: (20,000 frames ≈ 7 MB, 11 min at 30 fps); Panda's about twice that.
MAX_PAGE_FRAMES = 20_000


def _fps(text: str) -> float:
    """Argparse type of ``--fps``: a number in :data:`FPS_RANGE`."""
    value = positive_float(text)
    if not FPS_RANGE[0] <= value <= FPS_RANGE[1]:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be between {FPS_RANGE[0]:g} and {FPS_RANGE[1]:g} frames per second"
        )
    return value


if TYPE_CHECKING:  # annotations only: the CLI imports these inside run()
    from ..manifold import ManifoldSet
    from ..viz.server import LoopbackViewer


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``animate`` subcommand."""
    p = sub.add_parser(
        "animate", help="animate a self-motion with Meshcat: standalone HTML or a local viewer"
    )
    p.add_argument("result", metavar="F.npz", help="a path file, or a result to take a path on")
    add_path_args(p)
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--html", metavar="OUT.html", help="write a standalone page (no server)")
    out.add_argument("--serve", action="store_true", help="serve the page on 127.0.0.1 only")
    p.add_argument("--port", type=int, default=0, help="port for --serve (default: a free one)")
    p.add_argument(
        "--host",
        default=DEFAULT_HOST,
        help="loopback address for --serve (default 127.0.0.1; others are refused)",
    )
    p.add_argument(
        "--fps", type=_fps, default=30.0,
        help=f"frames per second, {FPS_RANGE[0]:g} to {FPS_RANGE[1]:g} (30)",
    )  # fmt: skip
    p.add_argument(
        "--max-frames", type=positive_int, default=MAX_PAGE_FRAMES, metavar="N",
        help=f"refuse a page of more frames (default {MAX_PAGE_FRAMES:,}: ≈ 7 MB for dh5)",
    )  # fmt: skip
    p.add_argument("--ghosts", type=int, default=0, help="translucent poses along the path (0)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_collision_args(p)
    p.set_defaults(func=run, file_outputs=("html",))


def run(args: argparse.Namespace) -> int:
    """Take or compute the path, then write the page or serve it."""
    from ..manifold import ManifoldSet
    from ..viz.html import animation_html, write_animation_html
    from ..viz.server import LoopbackViewer

    result = ManifoldSet.load(args.result)
    if result.method == "path-compare":
        return _run_comparison(args, result)
    if result.method == "plan":
        return _run_plan(args, result)
    if result.method == "path":
        path = result
    else:
        path = compute_path(args, result, max_frames=args.max_frames)
    _check_frames(path.points, args.max_frames)
    options: dict = {"fps": args.fps, "ghosts": args.ghosts}
    settings = collision_settings(args)
    if settings is not None:  # draw this scene and colour by clearance in it
        from ..collision import CollisionModel

        robot = path.load_robot()
        robot.collisions = CollisionModel.from_dict(robot, settings)
        options["robot"] = robot
    summary = {
        "frames": path.points,
        "component": int(path.component[0]) if path.points else None,
        "max_residual": path.max_residual,
        "step": path.params.get("step"),
        "duration_s": round(max(path.points - 1, 0) / args.fps, 3),
    }
    if args.html:
        written = write_animation_html(path, args.html, **options)
        summary["html"] = str(written)
        summary["bytes"] = written.stat().st_size
        emit(summary, args.json)
        return 0
    viewer = LoopbackViewer(animation_html(path, **options), host=args.host, port=args.port)
    summary["url"] = viewer.url
    emit(summary, args.json, None if args.json else [f"{k}: {v}" for k, v in summary.items()])
    if not args.json:
        print(f"viewer at {viewer.url} (bound to {viewer.host} only); Ctrl-C to stop", flush=True)
    return _serve(viewer)


def _check_frames(frames: int, most: int) -> None:
    """Refuse a page of more than ``most`` frames (``--max-frames``)."""
    if frames > most:
        from ..exceptions import InvalidParameter

        raise InvalidParameter(
            "--max-frames",
            most,
            f"at least the path's {frames:,} frames for this page (or a larger --step; "
            f"a page costs ≈ 340 bytes a frame for dh5)",
        )


def _serve(viewer: LoopbackViewer) -> int:
    sys.stdout.flush()
    try:
        viewer.serve_forever()
    except KeyboardInterrupt:
        print("viewer stopped", file=sys.stderr, flush=True)
    return 0


def _run_comparison(args: argparse.Namespace, both: ManifoldSet) -> int:
    """Two compared paths side by side (solid arm and green ghost)."""
    from ..viz.compare_html import comparison_html, write_comparison_html
    from ..viz.server import LoopbackViewer

    _check_frames(len(both.arrays["frames_a"]) + len(both.arrays["frames_b"]), args.max_frames)
    summary = {
        "frames": [len(both.arrays["frames_a"]), len(both.arrays["frames_b"])],
        "names": list(both.params.get("names", [])),
        "lengths_rad": [p.get("length_rad") for p in both.info.get("paths", [])],
        "max_residual": both.max_residual,
    }
    if args.html:
        written = write_comparison_html(both, args.html, fps=args.fps)
        summary["html"] = str(written)
        summary["bytes"] = written.stat().st_size
        emit(summary, args.json)
        return 0
    viewer = LoopbackViewer(comparison_html(both, fps=args.fps), host=args.host, port=args.port)
    summary["url"] = viewer.url
    emit(summary, args.json, None if args.json else [f"{k}: {v}" for k, v in summary.items()])
    if not args.json:
        print(f"viewer at {viewer.url} (bound to {viewer.host} only); Ctrl-C to stop", flush=True)
    return _serve(viewer)


def _run_plan(args: argparse.Namespace, plan: ManifoldSet) -> int:
    """A plan: the arm along the tool path (:func:`smm_pin.viz.plan_html.plan_html`)."""
    from ..viz.plan_html import plan_html, write_plan_html
    from ..viz.server import LoopbackViewer

    options: dict = {"fps": args.fps, "ghosts": args.ghosts}
    settings = collision_settings(args)
    if settings is not None:
        from ..collision import CollisionModel

        robot = plan.load_robot()
        robot.collisions = CollisionModel.from_dict(robot, settings)
        options["robot"] = robot
    summary = {
        "kind": "plan",
        "frames": plan.points,
        "feasible": bool(plan.info.get("feasible", plan.points > 0)),
        "cost": plan.info.get("cost"),
        "max_residual": plan.max_residual,
        "duration_s": round(max(plan.points - 1, 0) / args.fps, 3),
    }
    if args.html:
        written = write_plan_html(plan, args.html, **options)
        summary["html"] = str(written)
        summary["bytes"] = written.stat().st_size
        emit(summary, args.json)
        return 0
    viewer = LoopbackViewer(plan_html(plan, **options), host=args.host, port=args.port)
    summary["url"] = viewer.url
    emit(summary, args.json, None if args.json else [f"{k}: {v}" for k, v in summary.items()])
    if not args.json:
        print(f"viewer at {viewer.url} (bound to {viewer.host} only); Ctrl-C to stop", flush=True)
    return _serve(viewer)
