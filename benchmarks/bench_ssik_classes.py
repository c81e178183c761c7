"""The traced ssik sweep (xArm7, Gen3, Rizon 4) against brute-force projection, many poses.

Usage:
    python benchmarks/bench_ssik_classes.py [--arms xarm7_ik gen3_ik rizon4_ik]
        [--seeds 8] [--first 0] [--n 64] [--samples 4000] [--radius 0.25] [--json OUT.json]

For each arm (a URDF written from ssik's kinematics, :func:`smm_pin.sweep.ssik.urdf.ssik_arm_urdf`)
and each seeded random reachable pose (``random_reachable(robot, seed)`` of
``tests/reference.py``), the pose task's component count by the sweep (traced from ssik's
solutions, step 2π/(n − 1)) and by brute force (``brute_force_reference``: Pinocchio-only
projection of a stratified sample, flooded, joined within ``--radius``, confirmed by a second
flood), the sweep's time, its largest task error and the coverage of the reference by the
sweep [rad]. Prints one line per pose and a summary.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from reference import brute_force_reference, random_reachable

import smm_pin
from smm_pin.components.neighbors import coverage_distance
from smm_pin.sweep import sweep
from smm_pin.sweep.ssik.urdf import ssik_arm_urdf


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arms", nargs="+", default=["xarm7_ik", "gen3_ik", "rizon4_ik"])
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--first", type=int, default=0)
    p.add_argument("--n", type=int, default=64)
    p.add_argument("--samples", type=int, default=4000)
    p.add_argument("--radius", type=float, default=0.25)
    p.add_argument("--json", default=None)
    args = p.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for name in args.arms:
            urdf, _ = ssik_arm_urdf(name)
            path = Path(folder) / f"{name}.urdf"
            path.write_text(urdf)
            robot = smm_pin.load_robot(str(path), frame="tool")
            for seed in range(args.first, args.first + args.seeds):
                task = smm_pin.PoseTask(robot, robot.frame_placement(random_reachable(robot, seed)))
                sweep(task, n=args.n)  # warm-up (recognition)
                t0 = time.perf_counter()
                res = sweep(task, n=args.n)
                seconds = time.perf_counter() - t0
                ref = brute_force_reference(
                    task, samples=args.samples, radius=args.radius, confirm=True
                )
                cov = coverage_distance(ref.points, res.q, robot.periodic) if res.points else None
                row = {
                    "arm": name,
                    "seed": seed,
                    "sweep": res.n_components,
                    "reference": ref.count,
                    "reference_valid": ref.valid,
                    "reference_note": ref.note,
                    "agree": res.n_components == ref.count,
                    "seconds": round(seconds, 4),
                    "max_task_error": float(task.errors(res.q).max()) if res.points else 0.0,
                    "coverage_max_rad": None if cov is None else float(cov.max()),
                    "warnings": res.info.get("warnings", []),
                }
                rows.append(row)
                print(
                    f"{name:10s} seed {seed:3d}: sweep {row['sweep']:3d}  brute force "
                    f"{row['reference']:3d}{'' if ref.valid else '*'}  "
                    f"{'ok ' if row['agree'] else 'DIFF'} {seconds * 1e3:7.1f} ms  "
                    f"err {row['max_task_error']:.1e}  cov {row['coverage_max_rad']}",
                    flush=True,
                )
    agree = sum(r["agree"] for r in rows)
    print(f"agree {agree}/{len(rows)} (* reference not valid: {ref_note_count(rows)})")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0 if agree == len(rows) else 1


def ref_note_count(rows) -> int:
    return sum(not r["reference_valid"] for r in rows)


if __name__ == "__main__":
    raise SystemExit(main())
