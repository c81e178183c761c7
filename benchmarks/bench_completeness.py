"""CA component counts and completeness claims against independent references, many targets.

Usage:
    python benchmarks/bench_completeness.py [--family panda-pose panda-axis ur5-axis arm4]
        [--targets 40] [--seeds 4096] [--cell H] [--json OUT.json]

For each family, random reachable targets (FK of seeded random in-limit
configurations, ``tests/reference.py``): the reference count (frankik's closed
form for the Panda pose task, flooded brute-force projection otherwise), whether
the reference vouches for itself (brute force: two floods with different seeds
agree), the CA count, its ``complete`` claim, and the
seconds. Prints the number of targets where the CA is wrong, and wrong while
claiming ``complete: true``. Needs the test extra (frankik).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from reference import (
    ARM4_URDF,
    brute_force_reference,
    panda_pose_reference,
    random_reachable,
)

import smm_pin
from smm_pin.bench.runner import machine
from smm_pin.ca import cellular_automata

#: family → (robot loader, default cell side [rad])
FAMILIES = {
    "panda-pose": (lambda: smm_pin.load_robot("panda"), 0.1),
    "panda-axis": (lambda: smm_pin.load_robot("panda"), 0.2),
    "ur5-axis": (lambda: smm_pin.load_robot("ur5"), 0.2),
    "arm4": (lambda: smm_pin.Robot.from_urdf_string(ARM4_URDF, frame="tool"), 0.1),
}


def case(family: str, robot: smm_pin.Robot, seed: int):
    """The task and the reference of one random reachable target."""
    q = random_reachable(robot, seed)
    if family == "arm4":
        task = smm_pin.PositionTask(robot, robot.frame_position(q))
        return task, brute_force_reference(task, samples=4000, radius=0.3, confirm=True)
    placement = robot.frame_placement(q)
    if family == "panda-pose":
        return smm_pin.PoseTask(robot, placement), panda_pose_reference(robot, placement)
    axis = np.concatenate([placement.translation, placement.rotation[:, 2]])
    task = smm_pin.AxisTask(robot, axis)
    # the UR5's eight axis-task curves come within 0.11 rad of each other at some targets
    radius = 0.08 if family == "ur5-axis" else 0.3
    return task, brute_force_reference(task, samples=4000, radius=radius, confirm=True)


def main() -> None:
    """Run the families and print one line per target and a summary per family."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", nargs="+", default=list(FAMILIES), choices=list(FAMILIES))
    ap.add_argument("--targets", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=4096)
    ap.add_argument("--cell", type=float, default=None)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    out = {"machine": machine(), "families": {}}
    for family in args.family:
        loader, cell = FAMILIES[family]
        robot = loader()
        cell = args.cell or cell
        rows = []
        for seed in range(args.targets):
            task, ref = case(family, robot, seed)
            t0 = time.perf_counter()
            ca = cellular_automata(task, cell=cell, seeds=args.seeds)
            seconds = time.perf_counter() - t0
            row = {
                "seed": seed,
                "reference": ref.count,
                "reference_valid": ref.valid,
                "ca": ca.n_components,
                "complete": bool(ca.info["complete"]),
                "unseen_mass": ca.info["unseen_mass"],
                "seed_rounds": ca.info["seed_rounds"],
                "seconds": seconds,
            }
            rows.append(row)
            print(family, row, flush=True)
        valid = [r for r in rows if r["reference_valid"]]
        wrong = [r for r in valid if r["ca"] != r["reference"]]
        summary = {
            "cell": cell,
            "seeds": args.seeds,
            "targets": len(rows),
            "reference_valid": len(valid),
            "ca_wrong": len(wrong),
            "ca_wrong_but_complete": sum(r["complete"] for r in wrong),
            "ca_median_s": statistics.median(r["seconds"] for r in rows),
        }
        print(family, summary, flush=True)
        out["families"][family] = {"summary": summary, "rows": rows}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
