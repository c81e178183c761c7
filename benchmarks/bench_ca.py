"""Cellular automata on dh5 at the paper's target: wall time, cells/s, and quality.

Usage:
    python benchmarks/bench_ca.py [--cells 0.1 0.05] [--repeat 5] [--json OUT.json]

For each cell side: the median (and min/max) wall time of ``repeat`` runs,
occupied and visited cells, cells per second, components (against the N = 300
sweep), the largest residual, the coverage of the sweep's points (largest
distance to a representative, against the cell diagonal) and the fraction of
the sweep's points whose cell the automaton found occupied. The paper's
figure for CA on this arm and target is 11,347 s (Table 2).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from smm_pin.bench.ca import PAPER_SECONDS, dh5_task
from smm_pin.bench.runner import machine
from smm_pin.ca import CellGrid, cellular_automata
from smm_pin.components.neighbors import coverage_distance
from smm_pin.sweep import sweep


def run(cell: float, repeat: int, reference) -> dict:
    task = dh5_task()
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = cellular_automata(task, cell=cell)
        times.append(time.perf_counter() - t0)
    robot = task.robot
    grid = CellGrid(robot, cell)
    occupied = set(grid.key(result.arrays["cells"]).tolist())
    ref_keys = grid.key(grid.index(reference.q)).tolist()
    found = np.mean([k in occupied for k in ref_keys])
    cover = coverage_distance(reference.q, result.q, robot.periodic)
    med = statistics.median(times)
    return {
        "cell": cell,
        "repeat": repeat,
        "median_s": med,
        "min_s": min(times),
        "max_s": max(times),
        "paper_s": PAPER_SECONDS,
        "speedup_vs_paper": PAPER_SECONDS / med,
        "cells_occupied": result.info["cells_occupied"],
        "cells_visited": result.info["cells_visited"],
        "cells_per_s_median": result.info["cells_occupied"] / med,
        "components": result.n_components,
        "sweep_components": reference.n_components,
        "component_sizes": result.component_sizes,
        "max_residual": result.max_residual,
        "coverage_max": float(cover.max()),
        "cell_diagonal": grid.diagonal,
        "sweep_cells_found": float(found),
        "face_tests": result.info["face_tests"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=float, nargs="+", default=[0.1, 0.05])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", default=None, help="write the figures to this file")
    args = parser.parse_args()
    reference = sweep(dh5_task(), n=300, cluster="grid")
    info = machine()
    print(f"machine: {info['cpu']} ({info['cores']} cores), Python {info['python']}")
    rows = []
    for cell in args.cells:
        row = run(cell, args.repeat, reference)
        rows.append(row)
        print(
            f"cell {cell:<6} median {row['median_s']:7.2f} s (min {row['min_s']:.2f}, "
            f"max {row['max_s']:.2f}, {row['repeat']} runs)  occupied {row['cells_occupied']:,}  "
            f"visited {row['cells_visited']:,}  {row['cells_per_s_median']:,.0f} cells/s  "
            f"components {row['components']} (sweep {row['sweep_components']})  "
            f"residual {row['max_residual']:.1e}  coverage {row['coverage_max']:.3f} "
            f"(diag {row['cell_diagonal']:.3f})  sweep cells found {row['sweep_cells_found']:.5f}",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"machine": info, "results": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
