"""The analytic (ssik) sweep of the Panda against CA and an independent check, many targets.

Usage:
    python benchmarks/bench_analytic_agreement.py [--kind pose axis] [--seeds 12]
        [--first 0] [--n-pose 300] [--n-axis 150] [--cell 0.1] [--bf-radius 0.15]
        [--json OUT.json]

For each seeded random reachable target (``random_reachable(panda, seed)`` of
``tests/reference.py``: T = FK(q), q inside the limits):

- pose task: the sweep's component count, the CA's (cell ``--cell``) and that
  of frankik's closed form glued along q7 (``panda_pose_reference``, a second
  closed-form library, 6001 q7 values);
- axis task: the sweep's count, the CA's, and that of brute-force projection
  (``brute_force_reference``: dense stratified seeds projected by Newton,
  joined within ``--bf-radius``; 0.15 rad, because near the shoulder
  singularity distinct components come within 0.2 rad of each other, seed 11;
  a flood that does not settle is run once more with 40,000 samples and 200
  rounds, seed 14);

and for every target: the largest task error of the sweep's points (Pinocchio
FK), whether all are inside the limits, the components matched one to one with
the CA's (:func:`smm_pin.components.matching.match_components`), and the coverage both
ways [rad]: from each CA representative (and reference point) to the nearest
sweep point, and from each sweep point to the nearest CA representative.
Prints one line per target and a summary; needs the test extra (frankik).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from reference import brute_force_reference, panda_pose_reference, random_reachable

import smm_pin
from smm_pin.bench.runner import machine
from smm_pin.ca import cellular_automata
from smm_pin.components.matching import match_components
from smm_pin.components.neighbors import coverage_distance
from smm_pin.sweep import sweep


def task_of(robot, kind: str, seed: int) -> smm_pin.Task:
    """The pose or axis task at the tool pose of a seeded random in-limit configuration."""
    placement = robot.frame_placement(random_reachable(robot, seed))
    if kind == "pose":
        return smm_pin.PoseTask(robot, placement)
    return smm_pin.AxisTask(robot, [*placement.translation, *placement.rotation[:, 2]])


def one(robot, kind: str, seed: int, n: int, cell: float, bf_radius: float = 0.15) -> dict:
    """Sweep, CA and the independent reference at one target."""
    task = task_of(robot, kind, seed)
    t0 = time.perf_counter()
    result = sweep(task, n=n)
    seconds = time.perf_counter() - t0
    ca = cellular_automata(task, cell=cell)
    if kind == "pose":
        ref = panda_pose_reference(robot, task.placement)
    else:
        ref = brute_force_reference(task, radius=bf_radius)
        if not ref.valid:  # the flood did not settle: once more, twice the samples, longer
            ref = brute_force_reference(task, radius=bf_radius, samples=40_000, rounds=200)
    matches, issues = match_components(result, ca, robot.periodic)
    per = robot.periodic
    row = {
        "seed": seed,
        "sweep": result.n_components,
        "ca": ca.n_components,
        "ca_complete": bool(ca.info.get("complete")),
        "reference": ref.count,
        "reference_valid": bool(ref.valid),
        "sweep_complete": bool(result.info["complete"]),
        "sweep_s": seconds,
        "points": result.points,
        "max_error": float(task.errors(result.q).max()) if result.points else 0.0,
        "inside_limits": bool(robot.within_limits(result.q, tol=1e-12).all()),
        "noise_points": int((result.component < 0).sum()),
        "matched": len(matches),
        "match_issues": issues,
        "ca_to_sweep": float(coverage_distance(ca.q, result.q, per).max()),
        "sweep_to_ca": float(coverage_distance(result.q, ca.q, per).max()),
        "ref_to_sweep": float(coverage_distance(ref.points, result.q, per).max()),
    }
    # a reference that cannot vouch for itself (frankik loses branches at the shoulder
    # singularity and beyond its elbow stretch) counts as no check
    same_ref = row["reference"] == row["sweep"] or not row["reference_valid"]
    row["agree_reference"] = row["reference_valid"] and row["reference"] == row["sweep"]
    row["agree"] = (
        row["sweep"] == row["ca"]
        and same_ref
        and row["matched"] == row["ca"]
        and not issues
        and row["max_error"] <= 1e-9
        and row["inside_limits"]
    )
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kind", nargs="+", default=["pose", "axis"], choices=["pose", "axis"])
    ap.add_argument("--seeds", type=int, default=12, help="targets per kind")
    ap.add_argument("--first", type=int, default=0, help="first seed")
    ap.add_argument("--n-pose", type=int, default=300)
    ap.add_argument("--n-axis", type=int, default=150)
    ap.add_argument("--cell", type=float, default=0.1, help="CA cell side [rad]")
    ap.add_argument("--bf-radius", type=float, default=0.15, help="brute force join [rad]")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    robot = smm_pin.load_robot("panda")
    out = {"machine": machine(), "rows": {}}
    for kind in args.kind:
        n = args.n_pose if kind == "pose" else args.n_axis
        rows = []
        for seed in range(args.first, args.first + args.seeds):
            row = one(robot, kind, seed, n, args.cell, args.bf_radius)
            rows.append(row)
            print(
                f"{kind} seed {seed:3d}: sweep {row['sweep']:2d} ca {row['ca']:2d} "
                f"ref {row['reference']:2d}{'' if row['reference_valid'] else '?'} "
                f"matched {row['matched']:2d} err {row['max_error']:.1e} "
                f"ca→sweep {row['ca_to_sweep']:.3f} sweep→ca {row['sweep_to_ca']:.3f} "
                f"ref→sweep {row['ref_to_sweep']:.3f} {row['sweep_s'] * 1e3:.0f} ms "
                f"{'ok' if row['agree'] else 'DIFFERENT'}",
                flush=True,
            )
        agree = sum(r["agree"] for r in rows)
        vouched = [r for r in rows if r["reference_valid"]]
        print(
            f"{kind}: sweep = the independent reference on "
            f"{sum(r['agree_reference'] for r in rows)}/{len(vouched)} targets where it vouches"
        )
        print(
            f"{kind}: N = {n}, {agree}/{len(rows)} targets agree (sweep = CA, and = the "
            f"reference where it vouches: {sum(r['agree'] for r in vouched)}/{len(vouched)})"
        )
        out["rows"][kind] = rows
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
