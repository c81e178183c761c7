"""Component counts of every method on five 7-DOF arm families, against independent references.

Usage:
    python benchmarks/bench_seven_dof_families.py [--family iiwa14 xarm7 gen3 rizon4 panda]
        [--task pose axis] [--pose-targets 8] [--axis-targets 4] [--first 0]
        [--method ca hybrid atlas sweep] [--bf-samples 4000] [--axis-retry]
        [--json OUT.json]

Issue 19, "Done means" (first bullet). The arms: the KUKA iiwa 14, UFACTORY xArm7,
Kinova Gen3 and Flexiv Rizon 4, each written as a URDF from the closed-form library
ssik's own kinematics (:func:`smm_pin.sweep.ssik.urdf.ssik_arm_urdf`), saved to a file
and loaded as a user would (``load_robot(path, frame="tool")``), and the Panda
(``load_robot("panda")``). Targets: FK of seeded random in-limit configurations
(``random_reachable`` of ``tests/reference.py``, seeds ``--first`` …); tasks: pose
(r = 1) and axis (r = 2: position and tool z axis).

Methods, all at their defaults: ``ca`` (:func:`smm_pin.ca.cellular_automata`),
``hybrid`` (:func:`smm_pin.hybrid.hybrid`, finder ``auto``), ``atlas``
(:func:`smm_pin.atlas.all_components`, as ``smm atlas --all-components``) and
``sweep`` (:func:`smm_pin.sweep.sweep` at the plugin's finder resolution, where a
sweep plugin models the arm; a refusal is recorded).

References (tests/benchmarks only, never the package): brute-force projection
(``brute_force_reference``: stratified projected sample, flooded, joined at 0.1 rad
for pose curves and 0.15 rad for axis surfaces, ``confirm=True`` so that two floods
with different seeds must agree, ``limit_arcs=True`` for arcs shorter than a voxel
between two limit faces, and for curves ``bridge`` = 0.5 rad: pieces walked along the
curve in 0.01 rad steps and joined where a walk arrives), and for the pose task a
closed form where one exists: frankik's for the Panda (``panda_pose_reference``),
ssik's charts cut to the box for the iiwa (``ssik_pose_reference``, the only family
here whose ssik class has charts). The closed form is preferred where it vouches (two
references that both vouch and disagree are reported, and the target checks nothing).
A brute force that does not vouch is run once more with five times the samples and
200 flood rounds (``bf_retried``; pose tasks only unless ``--axis-retry``: an axis
flood takes minutes). The truth of a target is the vouching reference's count; a
target where none vouches checks nothing.

One line per target and method; a summary per family × task × method: targets,
targets where the reference vouches, wrong counts (among those), wrong while
claiming ``complete: true``, ``complete`` claims, for the hybrid and the atlas the
targets where the finder was complete but the count differs from the finder's,
results with a point off the task (error > 1e-9) or outside the limits, and the
median seconds. Needs the test extra (ssik, frankik).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from reference import (
    brute_force_reference,
    panda_pose_reference,
    random_reachable,
    ssik_pose_reference,
)

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.bench.runner import machine
from smm_pin.ca import cellular_automata
from smm_pin.exceptions import SmmError
from smm_pin.files import atomic_write_text
from smm_pin.hybrid import hybrid
from smm_pin.sweep import find_plugin, sweep

#: family → ssik prebuilt arm (None: the Panda of the robot catalogue)
FAMILIES = {
    "iiwa14": "iiwa14_ik",
    "xarm7": "xarm7_ik",
    "gen3": "gen3_ik",
    "rizon4": "rizon4_ik",
    "panda": None,
}
TASKS = ("pose", "axis")
METHODS = ("ca", "hybrid", "atlas", "sweep")
#: brute-force join radius per task [rad]: curves 0.1 (close pairs on the iiwa are 0.20
#: rad apart, issue 19), surfaces 0.15 (Panda axis components come within 0.2 rad)
BF_RADIUS = {"pose": 0.1, "axis": 0.15}
#: brute force, pose task: pieces closer than this are walked along the curve [rad]
#: (``bridge``: the Panda's seed 1 left 0.38 rad gaps where q3 and q5 turn together)
BF_BRIDGE = 0.5
#: task tolerance every returned configuration must meet [m, rad]
TOL = 1e-9


def load(family: str, folder: Path) -> tuple[smm_pin.Robot, object]:
    """The family's robot (its URDF written from ssik's kinematics, loaded from a file)
    and ssik's Manipulator (None for the Panda)."""
    name = FAMILIES[family]
    if name is None:
        return smm_pin.load_robot("panda"), None
    from smm_pin.sweep.ssik.urdf import ssik_arm_urdf

    urdf, manipulator = ssik_arm_urdf(name)
    path = folder / f"{name}.urdf"
    path.write_text(urdf)
    return smm_pin.load_robot(str(path), frame="tool"), manipulator


def make_task(robot: smm_pin.Robot, kind: str, seed: int) -> smm_pin.Task:
    """The pose or axis task at the tool placement of a seeded random in-limit configuration."""
    placement = robot.frame_placement(random_reachable(robot, seed))
    if kind == "pose":
        return smm_pin.PoseTask(robot, placement)
    return smm_pin.AxisTask(
        robot, np.concatenate([placement.translation, placement.rotation[:, 2]])
    )


def references(
    family: str, task: smm_pin.Task, manipulator, samples: int, axis_retry: bool
) -> dict:
    """The independent references of one target and the truth they vouch for (or None)."""
    kind = task.kind
    t0 = time.perf_counter()
    kw = {"radius": BF_RADIUS[kind], "confirm": True, "limit_arcs": True}
    if kind == "pose":  # curves: pieces the flood left apart are walked along the curve
        kw["bridge"] = BF_BRIDGE
    bf = brute_force_reference(task, samples=samples, **kw)
    retried = not bf.valid and (task.kind == "pose" or axis_retry)
    if retried:  # the floods did not settle or agree: once more, five times the samples, longer
        bf = brute_force_reference(task, samples=5 * samples, rounds=200, **kw)
    out = {
        "bf": bf.count,
        "bf_valid": bool(bf.valid),
        "bf_note": bf.note,
        "bf_sizes": sorted(bf.sizes),
        "bf_retried": retried,
        "bf_s": time.perf_counter() - t0,
    }
    truth, source = (bf.count, "brute force") if bf.valid else (None, None)
    closed = None
    if family == "panda" and kind == "pose":
        closed, source_name = panda_pose_reference(task.robot, task.placement), "frankik"
    elif family == "iiwa14" and kind == "pose":
        closed, source_name = ssik_pose_reference(task.robot, manipulator, task.placement), "ssik"
    if closed is not None:
        out.update(
            {
                "closed": closed.count,
                "closed_source": source_name,
                "closed_valid": bool(closed.valid),
                "closed_note": closed.note,
            }
        )
        if closed.valid:
            truth, source = closed.count, source_name
        if closed.valid and bf.valid and closed.count != bf.count:
            out["references_disagree"] = True
            truth, source = None, None
    out.update({"truth": truth, "truth_source": source})
    return out


def run_method(method: str, task: smm_pin.Task) -> dict | None:
    """One method at its defaults: count, claim, seconds, finder figures, point checks."""
    robot = task.robot
    t0 = time.perf_counter()
    try:
        if method == "ca":
            r = cellular_automata(task)
        elif method == "hybrid":
            r = hybrid(task)
        elif method == "atlas":
            r = all_components(task)
        else:
            plugin = find_plugin(robot, task.frame)
            if plugin is None or task.kind not in plugin.task_kinds:
                return None
            r = sweep(task, n=plugin.finder_n)
    except SmmError as err:
        return {"count": None, "complete": False, "refused": str(err).splitlines()[0]}
    seconds = time.perf_counter() - t0
    q = r.q
    row = {
        "count": r.n_components,
        "complete": bool(r.info.get("complete")),
        "seconds": seconds,
        "points": int(q.shape[0]),
        "max_error": float(task.errors(q).max()) if q.shape[0] else 0.0,
        "inside_limits": bool(robot.within_limits(q, tol=1e-12).all()) if q.shape[0] else True,
    }
    if method in ("hybrid", "atlas"):
        row.update(
            {
                "finder": r.info.get("finder"),
                "finder_components": r.info.get("finder_components"),
                "finder_complete": bool(r.info.get("finder_complete")),
                "disagreements": list(r.info.get("disagreements", [])),
            }
        )
        row["finder_mismatch"] = bool(
            row["finder_complete"] and row["count"] != row["finder_components"]
        )
    if method == "sweep":
        row["incomplete_reason"] = r.info.get("incomplete_reason")
    return row


def summarise(rows: list[dict], method: str) -> dict:
    """Targets, vouching, wrong, wrong-but-complete, finder mismatches, bad points, median s."""
    ran = [r for r in rows if r["methods"].get(method) is not None]
    vouched = [r for r in ran if r["truth"] is not None]
    wrong = [r for r in vouched if r["methods"][method]["count"] != r["truth"]]
    times = [r["methods"][method]["seconds"] for r in ran if "seconds" in r["methods"][method]]
    out = {
        "targets": len(ran),
        "vouching": len(vouched),
        "bf_vouching": sum(r["bf_valid"] for r in ran),
        "closed_vouching": sum(r.get("closed_valid", False) for r in ran),
        "references_disagree": sum(r.get("references_disagree", False) for r in ran),
        "wrong": len(wrong),
        "wrong_but_complete": sum(r["methods"][method]["complete"] for r in wrong),
        "complete_claims": sum(r["methods"][method]["complete"] for r in ran),
        "refused": sum("refused" in r["methods"][method] for r in ran),
        "bad_points": sum(
            m["max_error"] > TOL or not m["inside_limits"]
            for m in (r["methods"][method] for r in ran)
            if "max_error" in m
        ),
        "median_s": statistics.median(times) if times else None,
        "wrong_seeds": [r["seed"] for r in wrong],
    }
    if method in ("hybrid", "atlas"):
        out["finder_mismatch"] = sum(
            r["methods"][method].get("finder_mismatch", False) for r in ran
        )
    return out


def line(family: str, kind: str, seed: int, ref: dict, method: str, m: dict | None) -> str:
    """One printed line of a target and method."""
    head = f"{family:7s} {kind:4s} seed {seed:3d} {method:6s}"
    truth = "?" if ref["truth"] is None else str(ref["truth"])
    if m is None:
        return f"{head} (no sweep plugin)"
    if "refused" in m:
        return f"{head} refused: {m['refused']}"
    verdict = "" if ref["truth"] is None else ("ok" if m["count"] == ref["truth"] else "WRONG")
    if verdict == "WRONG" and m["complete"]:
        verdict = "WRONG-BUT-COMPLETE"
    closed = ""
    if "closed" in ref:
        closed = f", {ref['closed_source']} {ref['closed']}{'' if ref['closed_valid'] else '?'}"
    finder = ""
    if "finder" in m:
        finder = f" finder {m['finder']} {m['finder_components']} (complete {m['finder_complete']})"
        finder += " FINDER-MISMATCH" if m["finder_mismatch"] else ""
    return (
        f"{head} count {m['count']:3d} complete {m['complete']!s:5s} truth {truth:>3s} "
        f"(bf {ref['bf']}{'' if ref['bf_valid'] else '?'}{closed}) err {m['max_error']:.1e} "
        f"{m['seconds']:6.2f} s{finder} {verdict}"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the families and tasks; print one line per target and method and the summaries."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", nargs="+", default=list(FAMILIES), choices=list(FAMILIES))
    ap.add_argument("--task", nargs="+", default=list(TASKS), choices=list(TASKS))
    ap.add_argument("--pose-targets", type=int, default=8)
    ap.add_argument("--axis-targets", type=int, default=4)
    ap.add_argument("--first", type=int, default=0, help="first seed")
    ap.add_argument("--method", nargs="+", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--bf-samples", type=int, default=4000, help="brute-force global samples")
    ap.add_argument("--axis-retry", action="store_true", help="retry axis floods too")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    out: dict = {"machine": machine(), "args": vars(args) | {"json": str(args.json)}, "runs": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for family in args.family:
            robot, manipulator = load(family, Path(tmp))
            for kind in args.task:
                count = args.pose_targets if kind == "pose" else args.axis_targets
                rows = []
                key = f"{family}/{kind}"
                out["runs"][key] = {"rows": rows}
                for seed in range(args.first, args.first + count):
                    task = make_task(robot, kind, seed)
                    ref = references(family, task, manipulator, args.bf_samples, args.axis_retry)
                    row = {"seed": seed, **ref, "methods": {}}
                    for method in args.method:
                        m = run_method(method, task)
                        row["methods"][method] = m
                        print(line(family, kind, seed, ref, method, m), flush=True)
                    rows.append(row)
                    if args.json is not None:  # after every target: a partial run is kept
                        atomic_write_text(args.json, json.dumps(out, indent=1))
                summary = {m: summarise(rows, m) for m in args.method}
                out["runs"][key]["summary"] = summary
                for method, s in summary.items():
                    print(f"{key} {method}: {s}", flush=True)
                if args.json is not None:
                    atomic_write_text(args.json, json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
