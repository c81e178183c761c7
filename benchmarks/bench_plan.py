"""Tool-path planning (``smm_pin.plan``): wall time and cost convergence in the resolution.

Usage:
    python benchmarks/bench_plan.py [--case panda dh5] [--resolution R …] [--repeat 3]
                                    [--json OUT.json]

Cases (targets from issue 22):

- ``panda``: the Panda (fingers locked), pose task, 100 waypoints on a 0.30 m straight
  line through the tool pose of its "ready" configuration (3 mm apart, orientation
  fixed), max_step 0.1 rad; the ssik sweep samples every waypoint. Target ≤ 5 s.
- ``dh5``: the paper's 5-DOF arm, position task (r = 2), 50 waypoints on a 0.15 m line
  (3 mm apart), max_step 0.1 rad; the dh5 sweep samples every waypoint. Target ≤ 30 s.

For each resolution: the median (min, max) wall time of ``repeat`` plans, their median
CPU time (process time: less sensitive to other work on a shared machine than wall
time; the 1-minute load average is recorded beside it), the grid
cost, the refined cost, and its relative difference from the finest resolution's
refined cost (the convergence the issue asks for: within 1 % of a finer run).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from smm_pin import plan
from smm_pin.bench.plan import dh5_line, panda_line
from smm_pin.bench.runner import machine

CASES = {"panda": (panda_line, (0.05, 0.035, 0.025)), "dh5": (dh5_line, (0.1, 0.07, 0.05))}


def run(name: str, resolutions: list[float], repeat: int) -> list[dict]:
    make, _ = CASES[name]
    robot, kind, waypoints = make()
    plan(robot, kind, waypoints[:3], resolution=max(resolutions))  # warm-up (imports, caches)
    rows = []
    for res in resolutions:
        times, cpu, loads, result = [], [], [], None
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            result = plan(robot, kind, waypoints, max_step=0.1, resolution=res)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            loads.append(os.getloadavg()[0])
        rows.append(
            {
                "case": name,
                "waypoints": len(waypoints),
                "resolution": res,
                "median_s": statistics.median(times),
                "min_s": min(times),
                "max_s": max(times),
                "cpu_median_s": statistics.median(cpu),
                "load_average": statistics.median(loads),
                "feasible": result.feasible,
                "grid_cost": result.grid_cost,
                "cost": result.cost,
                "max_residual": result.max_residual,
                "midpoint_error": result.midpoint_error,
                "samples_mean": float(np.mean(result.info["samples_per_waypoint"])),
                "edges_mean": float(np.mean(result.info["edges_per_step"])),
                "seconds_samples": result.info["seconds_samples"],
                "seconds_graph": result.info["seconds_graph"],
                "seconds_dp": result.info["seconds_dp"],
                "seconds_refine": result.info.get("seconds_refine"),
                "refine": result.info.get("refine"),
                "component_changes": result.component_changes,
                "components_per_waypoint": sorted(set(result.components_per_waypoint)),
            }
        )
        print(json.dumps(rows[-1]), flush=True)
    finest = min(rows, key=lambda r: r["resolution"])
    for r in rows:
        if r["cost"] is not None and finest["cost"]:
            r["cost_vs_finest"] = (r["cost"] - finest["cost"]) / finest["cost"]
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", nargs="+", default=list(CASES), choices=list(CASES))
    parser.add_argument("--resolution", nargs="+", type=float, default=None)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    out = {"machine": machine(), "rows": []}
    for name in args.case:
        res = args.resolution or list(CASES[name][1])
        out["rows"] += run(name, res, args.repeat)
    for r in out["rows"]:
        print(
            f"{r['case']:6s} res {r['resolution']:<6g} median {r['median_s']:7.2f} s "
            f"(min {r['min_s']:.2f}, max {r['max_s']:.2f}, cpu {r['cpu_median_s']:.2f}, "
            f"load {r['load_average']:.1f})  grid {r['grid_cost']:.5f}  "
            f"refined {r['cost']:.5f}  vs finest {100 * r.get('cost_vs_finest', 0):+.3f} %"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
