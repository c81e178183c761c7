"""Benchmark of the continuation method: medians of repeats, with the time split.

Usage::

    python benchmarks/bench_atlas.py [--repeat 5] [--case atlas-dh5 ...] [--json]

For each case (the ``smm bench`` cases of :mod:`smm_pin.bench.atlas`) it runs
the work ``repeat`` times and reports the median wall time, the median CPU time
of the process, charts, charts per second, the median split (projection,
tangent spaces, neighbour search, clipping, other) and the number of Pinocchio
kinematics passes per chart (counted on one extra run). Timings on a shared
machine are noisy: quote medians, and the CPU time beside the wall time.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from smm_pin.bench.runner import cases, machine

SPLIT = ("projection", "tangent", "search", "clipping")


def count_kinematics(work) -> int:
    """Pinocchio kinematics passes (``Robot.frame_jacobian`` / ``frame_placement``) in one run."""
    from smm_pin.kinematics.robot import Robot

    calls = [0]
    orig_j, orig_p = Robot.frame_jacobian, Robot.frame_placement

    def jac(self, *a, **k):
        calls[0] += 1
        return orig_j(self, *a, **k)

    def place(self, *a, **k):
        calls[0] += 1
        return orig_p(self, *a, **k)

    Robot.frame_jacobian, Robot.frame_placement = jac, place
    try:
        work()
    finally:
        Robot.frame_jacobian, Robot.frame_placement = orig_j, orig_p
    return calls[0]


def run(name: str, repeat: int) -> dict:
    case = cases()[name]
    work, report = case.setup()
    walls, cpus, splits, result = [], [], {k: [] for k in SPLIT}, None
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        result = work()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        for k in SPLIT:
            splits[k].append(result.info[f"seconds_{k}"])
    wall = statistics.median(walls)
    charts = result.info["charts"]
    out = {
        "case": name,
        "repeat": repeat,
        "median_wall_s": round(wall, 4),
        "min_wall_s": round(min(walls), 4),
        "median_cpu_s": round(statistics.median(cpus), 4),
        "paper_s": case.paper_seconds,
        "charts": charts,
        "components": result.n_components,
        "charts_per_s": round(charts / wall, 1),
        **{f"{k}_s": round(statistics.median(v), 4) for k, v in splits.items()},
        "kinematics_passes_per_chart": round(count_kinematics(work) / charts, 2),
    }
    out["other_s"] = round(wall - sum(out[f"{k}_s"] for k in SPLIT), 4)
    out.update({k: v for k, v in report(result).items() if k not in out})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--case", nargs="+", default=["atlas-dh5", "atlas-dh5-all", "atlas-panda-axis-all"]
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = [run(name, args.repeat) for name in args.case]
    if args.json:
        print(json.dumps({"machine": machine(), "results": results}, indent=1))
        return
    m = machine()
    print(f"machine: {m['cpu']} ({m['cores']} cores), Python {m['python']}")
    for r in results:
        print(json.dumps(r))


if __name__ == "__main__":
    main()
