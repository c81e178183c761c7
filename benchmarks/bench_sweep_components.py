"""Evidence for the number of disjoint self-motion manifolds of dh5 at a target.

    python benchmarks/bench_sweep_components.py [--target X Y Z] [--dbscan]

1. grid-graph components at N = 300, 1000, 3000 (sizes as fractions);
2. N = 300 + refinement: the separation between components (smallest
   wrap-around distance between points of different components) against the
   single-linkage scale inside each (the longest edge of the minimum spanning
   tree of a 16-nearest-neighbour graph, which is connected): if every inner
   scale is below every separation, any DBSCAN/single-linkage radius between them
   finds exactly these components;
3. with ``--dbscan``: TorusDBSCAN on N = 300 + refinement (default radius), and
   the contingency against the grid graph.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

import smm_pin
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.sweep import sweep


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", nargs=3, type=float, default=[0.2, 0.0, 0.3])
    ap.add_argument("--dbscan", action="store_true")
    args = ap.parse_args()
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, args.target)
    per = robot.periodic
    print(f"target {args.target}")
    for n in (300, 1000, 3000):
        r = sweep(task, n=n)
        frac = [round(s / r.points, 4) for s in r.component_sizes]
        print(
            f"grid N={n}: {r.n_components} components, sizes {r.component_sizes} "
            f"(fractions {frac}), noise points {r.summary()['noise_points']}",
            flush=True,
        )
    g = sweep(task, n=300, refine=True)
    k = g.n_components
    for a in range(k):
        q = g.q[g.component == a]
        tree = WrappedKDTree(q, per)
        d, i = tree.query(q, k=16)
        rows = np.repeat(np.arange(q.shape[0]), 15)
        graph = sparse.csr_matrix(
            (np.maximum(d[:, 1:].ravel(), 1e-12), (rows, i[:, 1:].ravel())),
            shape=(q.shape[0],) * 2,
        )
        pieces, _ = connected_components(graph, directed=False)
        scale = minimum_spanning_tree(graph).data.max()
        print(
            f"N=300+refine component {a}: {q.shape[0]} points, 16-NN graph pieces {pieces}, "
            f"single-linkage scale {scale:.4f} rad"
        )
        for b in range(a + 1, k):
            d, _ = WrappedKDTree(g.q[g.component == b], per).query(q)
            print(f"  separation {a}-{b}: {d.min():.4f} rad")
    if args.dbscan:
        t0 = time.perf_counter()
        db = sweep(task, n=300, refine=True, cluster="dbscan")
        c = Counter(zip(g.component.tolist(), db.component.tolist(), strict=True))
        print(
            f"TorusDBSCAN N=300+refine (eps {db.info['dbscan_eps']:.3f}, "
            f"{db.info['dbscan_algorithm']}): {db.n_components} components "
            f"{db.component_sizes}, {time.perf_counter() - t0:.1f} s; "
            f"(grid, dbscan) counts {sorted(c.items())}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
