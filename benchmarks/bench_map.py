"""Workspace maps of dh5 on this machine's local Dask cluster: time per target, speed-up.

Usage:
    python benchmarks/bench_map.py [--repeat 3] [--step 0.1] [--ca-step 0.25]
                                   [--ca-cell 0.2] [--ca-repeat 1] [--json OUT.json]

The sweep map: the box [-0.95, 0.95]³ m at step 0.1 (20 × 20 × 20 = 8,000
targets), position task, sweep N = 300 with grid clustering, half-plane
symmetry (each distinct (radius, z) computed once). In every repeat, in the
same session, in an order that turns by one each repeat:

- ``baseline``: ``smm_pin.sweep.sweep`` on each computed target, in this process,
  one after the other — what ``smm sweep`` does per target, without the map;
- ``serial``: the map engine without Dask (``scheduler="serial"``): the
  baseline plus the row figures (measure, limit and singularity checks) and the store;
- ``dask-1``, ``dask-2``: the engine's local cluster of 1 and 2 single-threaded
  worker processes (started and warmed up before the clock starts; the start-up
  is reported apart).

Engine overhead = dask-1 / baseline − 1 in wall time, and in CPU time (this
process — driver and the local cluster's scheduler — plus the workers' CPU,
which other load on the machine does not inflate); speed-up = dask-1 / dask-2
(wall). The CA
map is the same box at ``--ca-step`` (coarser), cell ``--ca-cell`` [rad],
timed the same way (``--ca-repeat`` times). Medians over repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import smm_pin
from smm_pin.bench.runner import machine
from smm_pin.workspace import compute_map, grid_targets, half_plane
from smm_pin.workspace.engine import open_client


def _baseline(method: str, params: dict, reps: np.ndarray) -> float:
    from smm_pin.ca import cellular_automata
    from smm_pin.sweep import sweep

    robot = smm_pin.load_robot("dh5")
    run = sweep if method == "sweep" else cellular_automata
    t0, c0 = time.perf_counter(), time.process_time()
    for p in reps:
        try:
            run(smm_pin.PositionTask(robot, p), **params)
        except smm_pin.SmmError:
            pass  # the base-axis target: the map records the same error
    return time.perf_counter() - t0, time.process_time() - c0


def _worker_cpu(client) -> float:
    """CPU seconds (user + system) used so far by the client's worker processes."""
    if client is None:
        return 0.0

    def cpu() -> float:
        import psutil

        t = psutil.Process().cpu_times()
        return t.user + t.system

    return float(sum(client.run(cpu).values()))


def _map(targets, method: str, params: dict, scheduler, tmp: Path) -> tuple[float, float]:
    """(wall [s], CPU [s] of this process — driver and in-process scheduler — plus workers)."""
    out = Path(tempfile.mkdtemp(dir=tmp))
    client = None if scheduler == "serial" else scheduler
    w0, t0, c0 = _worker_cpu(client), time.perf_counter(), time.process_time()
    compute_map("dh5", targets, out, method=method, params=params, scheduler=scheduler,
                log=lambda _: None)  # fmt: skip
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    cpu += _worker_cpu(client) - w0
    shutil.rmtree(out)
    return wall, cpu


def _cluster(n: int, tmp: Path):
    t0 = time.perf_counter()
    client, cluster, _ = open_client(None, n, lambda _: None)  # the engine's local cluster
    _map(np.array([[0.2, 0.0, 0.3]] * 1), "sweep", {"n": 50}, client, tmp)  # warm-up
    client.run(lambda: __import__("smm_pin.ca"))
    return client, cluster, time.perf_counter() - t0


def bench(step: float, method: str, params: dict, repeat: int, tmp: Path) -> dict:
    targets = grid_targets([-0.95, 0.95] * 3 if step == 0.1 else _box(step), step)
    _, reps = half_plane(targets.points)
    rows: dict[str, list[float]] = {"baseline": [], "serial": [], "dask-1": [], "dask-2": []}
    cpus: dict[str, list[float]] = {k: [] for k in rows}
    startup = {}

    def record(name: str, wall_cpu: tuple[float, float]) -> None:
        rows[name].append(wall_cpu[0])
        cpus[name].append(wall_cpu[1])

    def dask(n: int) -> tuple[float, float]:
        client, cluster, startup[n] = _cluster(n, tmp)  # started and warmed up, not timed
        try:
            return _map(targets, method, params, client, tmp)
        finally:
            client.close()
            cluster.close()

    variants = {
        "baseline": lambda: _baseline(method, params, reps),
        "serial": lambda: _map(targets, method, params, "serial", tmp),
        "dask-1": lambda: dask(1),
        "dask-2": lambda: dask(2),
    }
    names = list(variants)
    for r in range(repeat):  # the order turns each repeat: a load change hits every variant
        for name in names[r % 4 :] + names[: r % 4]:
            record(name, variants[name]())
    med = {k: statistics.median(v) for k, v in rows.items()}
    cpu = {k: statistics.median(v) for k, v in cpus.items()}
    k = reps.shape[0]
    return {
        "method": method,
        "params": params,
        "box_step_m": step,
        "targets": len(targets),
        "computed_targets": int(k),
        "repeat": repeat,
        "median_s": med,
        "runs_s": rows,
        "ms_per_computed_target": {name: 1e3 * v / k for name, v in med.items()},
        "median_cpu_s": cpu,
        "cpu_runs_s": cpus,
        "cpu_ms_per_computed_target": {name: 1e3 * v / k for name, v in cpu.items()},
        "cpu_overhead_dask1_vs_baseline": cpu["dask-1"] / cpu["baseline"] - 1.0,
        "cpu_overhead_dask2_vs_baseline": cpu["dask-2"] / cpu["baseline"] - 1.0,
        "engine_overhead_dask1_vs_baseline": med["dask-1"] / med["baseline"] - 1.0,
        "engine_overhead_serial_vs_baseline": med["serial"] / med["baseline"] - 1.0,
        "speedup_1_to_2_workers": med["dask-1"] / med["dask-2"],
        "cluster_startup_s": startup,
    }


def _box(step: float) -> list[float]:
    half = step * (int(0.95 / step + 1e-9) + 0.5) if step != 0.1 else 0.95
    return [-half, half] * 3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--step", type=float, default=0.1)
    parser.add_argument("--ca-step", type=float, default=0.25)
    parser.add_argument("--ca-cell", type=float, default=0.2)
    parser.add_argument("--ca-repeat", type=int, default=1)
    parser.add_argument("--skip-ca", action="store_true")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    out = {"machine": machine(), "load_average_start": os.getloadavg(), "results": []}
    with tempfile.TemporaryDirectory(prefix="smm-bench-map-") as tmp:
        runs = [(args.step, "sweep", {"n": 300, "cluster": "grid"}, args.repeat)]
        if not args.skip_ca:
            ca = {"cell": args.ca_cell, "seeds": 512, "seed": 0, "max_cells": 500_000}
            runs.append((args.ca_step, "ca", ca, args.ca_repeat))
        for step, method, params, repeat in runs:
            r = bench(step, method, params, repeat, Path(tmp))
            out["results"].append(r)
            print(f"{method} {params}: {r['targets']} targets, {r['computed_targets']} computed "
                  f"(half-plane), repeat {repeat}")  # fmt: skip
            for name, ms in r["ms_per_computed_target"].items():
                cms = r["cpu_ms_per_computed_target"][name]
                print(f"  {name:<9} {r['median_s'][name]:8.2f} s wall, {ms:8.2f} ms / computed "
                      f"target; CPU {cms:8.2f} ms / computed target")  # fmt: skip
            print(f"  CPU overhead vs baseline: dask-1 "
                  f"{100 * r['cpu_overhead_dask1_vs_baseline']:+.1f} %, dask-2 "
                  f"{100 * r['cpu_overhead_dask2_vs_baseline']:+.1f} %")  # fmt: skip
            print(f"  engine overhead (dask-1 vs baseline): "
                  f"{100 * r['engine_overhead_dask1_vs_baseline']:+.1f} %; serial engine "
                  f"{100 * r['engine_overhead_serial_vs_baseline']:+.1f} %; speed-up 1 -> 2 "
                  f"workers {r['speedup_1_to_2_workers']:.2f}x; cluster start-up "
                  f"{r['cluster_startup_s']}")  # fmt: skip
    out["load_average_end"] = os.getloadavg()
    print(f"load average (1, 5, 15 min) at start {out['load_average_start']}, "
          f"at end {out['load_average_end']}")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
