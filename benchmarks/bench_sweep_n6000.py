"""N = 6000 sweep of the dh5 arm + grid clustering: wall time and peak RSS.

Each run is a fresh Python process (so peak RSS is that of one sweep):

    python benchmarks/bench_sweep_n6000.py [--runs 3] [--n 6000] [--cluster grid] [--json]

Reports the median wall time and CPU time (``time.process_time``: user + system
of the process, less sensitive to other load on a shared machine) of
``sweep(task, n=N, cluster=...)`` (imports and robot loading excluded), the
stage times, and the peak resident set size from ``resource.getrusage`` of each
child. Paper (Table 2): 165.46 s for the sweep
alone at N = 6000, 5.7 × 10⁷ points.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
import smm_pin
from smm_pin.sweep import sweep
import smm_pin.components.clustering  # imported up front: timings exclude imports
n, cluster = int(sys.argv[1]), sys.argv[2]
task = smm_pin.PositionTask(smm_pin.load_robot("dh5"), [0.2, 0.0, 0.3])
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0, c0 = time.perf_counter(), time.process_time()
result = sweep(task, n=n, cluster=cluster)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
info = result.info
print(json.dumps({
    "wall_s": wall, "cpu_s": cpu, "peak_rss_mb": peak / 1024, "rss_before_mb": before / 1024,
    "points": result.points, "components": result.n_components,
    "component_sizes": result.component_sizes, "noise_points": int((result.component < 0).sum()),
    "output_mb": (result.q.nbytes + result.component.nbytes) / 2**20,
    "max_residual": result.max_residual,
    **{k: info[k] for k in ("sweep_s", "cluster_s", "check_s") if k in info},
}))
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--n", type=int, default=6000)
    ap.add_argument("--cluster", default="grid", choices=("grid", "none"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    runs = []
    for i in range(args.runs):
        out = subprocess.run(
            [sys.executable, "-c", CHILD, str(args.n), args.cluster],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
        if not args.json:
            r = runs[-1]
            print(
                f"run {i + 1}: wall {r['wall_s']:.2f} s, cpu {r['cpu_s']:.2f} s "
                f"(sweep {r.get('sweep_s', 0):.2f}, "
                f"cluster {r.get('cluster_s', 0):.2f}), peak RSS {r['peak_rss_mb']:.0f} MB, "
                f"{r['points']:,} points, {r['components']} components",
                flush=True,
            )
    summary = {
        "n": args.n,
        "cluster": args.cluster,
        "runs": len(runs),
        "median_wall_s": statistics.median(r["wall_s"] for r in runs),
        "median_cpu_s": statistics.median(r["cpu_s"] for r in runs),
        "median_sweep_s": statistics.median(r.get("sweep_s", 0.0) for r in runs),
        "median_cluster_s": statistics.median(r.get("cluster_s", 0.0) for r in runs),
        "max_peak_rss_mb": max(r["peak_rss_mb"] for r in runs),
        "points": runs[0]["points"],
        "components": runs[0]["components"],
        "component_sizes": runs[0]["component_sizes"],
        "output_mb": runs[0]["output_mb"],
        "paper_sweep_s": 165.46,
    }
    print(json.dumps(summary) if args.json else json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
