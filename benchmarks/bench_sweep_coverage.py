"""Coverage of the dh5 sweep: N = 300 + fold refinement against uniform sweeps up to N = 6000.

    python benchmarks/bench_sweep_coverage.py [--target X Y Z] [--json]

Coverage figure: the largest wrap-around joint-space distance [rad] from a dense
reference set on the manifold to the nearest point of a sweep (a one-sided
Hausdorff distance, :func:`smm_pin.components.neighbors.coverage_distance`); also its 99th
percentile and mean. The reference (:func:`smm_pin.sweep.refine.reference_set`)
is every branch at 20,000 random (off-grid) (q4, q5) pairs, plus a sweep at
N = 301 refined along its folds to a quarter of its grid step, so it samples
the folds and their corners, where uniform sweeps are sparsest. N = 6000
(5.7 × 10⁷ points) is evaluated chunk by chunk of rows, never held whole.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time

import numpy as np

import smm_pin
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.sweep import Dh5Plugin, sweep
from smm_pin.sweep.refine import coverage, reference_set


def uniform_chunked(plugin, robot, target, reference, n, rows=200):
    """Coverage of the uniform N-grid sweep without holding it: min over row chunks."""
    axis = np.linspace(-np.pi, np.pi, n)
    step = axis[1] - axis[0]
    # Upper bound first: the grid cells around the reference point's own (q4, q5).
    centre = np.rint((reference[:, 3:] + np.pi) / step).astype(int)
    best = np.full(reference.shape[0], np.inf)
    for d4 in range(-2, 3):
        for d5 in range(-2, 3):
            idx = np.clip(centre + np.array([d4, d5]), 0, n - 1)
            sol = plugin.solve(target, axis[idx])
            delta = (sol.q - reference[:, None, :] + np.pi) % (2 * np.pi) - np.pi
            dist = np.where(sol.valid, np.linalg.norm(delta, axis=2), np.inf)
            best = np.minimum(best, dist.min(axis=1))
    edges = [0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, np.inf]
    points = 0
    for r0 in range(0, n, rows):
        sol = plugin.solve_grid(target, (axis[r0 : r0 + rows], axis))
        q = sol.q[sol.valid]
        points += q.shape[0]
        if q.shape[0] == 0:
            continue
        tree = WrappedKDTree(q, robot.periodic)
        lo, hi = axis[r0], axis[min(r0 + rows, n) - 1]
        # a reference point farther in q4 than its current best cannot improve
        dq4 = np.abs(np.angle(np.exp(1j * (reference[:, 3] - 0.5 * (lo + hi))))) - 0.5 * (hi - lo)
        for lo_b, hi_b in itertools.pairwise(edges):
            sel = np.flatnonzero((dq4 < best) & (best > lo_b) & (best <= hi_b))
            if sel.size:
                d, _ = tree.query(reference[sel], distance_upper_bound=hi_b)
                best[sel] = np.minimum(best[sel], d)
    return {
        "max": float(best.max()),
        "p99": float(np.quantile(best, 0.99)),
        "mean": float(best.mean()),
    }, points


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", nargs=3, type=float, default=[0.2, 0.0, 0.3])
    ap.add_argument("--random-cells", type=int, default=20_000)
    ap.add_argument("--ref-n", type=int, default=301, help="N of the refined reference sweep")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, args.target)
    plugin = Dh5Plugin()
    target = np.asarray(args.target)
    t0 = time.perf_counter()
    ref = reference_set(plugin, robot, target, random_cells=args.random_cells, n=args.ref_n)
    rows = [{"set": "reference", "points": int(ref.shape[0]), "seconds": time.perf_counter() - t0}]
    if not args.json:
        print(rows[-1], flush=True)
    for n, refine in ((300, False), (300, True), (1000, False), (1000, True), (3000, False)):
        m = sweep(task, n=n, refine=refine, cluster="none")
        rows.append(
            {
                "set": f"N={n}{' + refine' if refine else ''}",
                "points": m.points,
                **coverage(ref, m.q, robot.periodic),
            }
        )
        if not args.json:
            print(rows[-1], flush=True)
    cov, points = uniform_chunked(plugin, robot, target, ref, 6000)
    rows.append({"set": "N=6000", "points": points, **cov})
    if args.json:
        print(json.dumps({"target": args.target, "rows": rows}))
    else:
        print(rows[-1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
