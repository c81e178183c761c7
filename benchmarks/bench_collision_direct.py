"""Where the direct check of a few configurations beats the NumPy pass (the crossover).

Usage::

    python benchmarks/bench_collision_direct.py [--repeat 5] [--json]

On the Panda with self-collision and the table box (:data:`smm_pin.bench.atlas.PANDA_TABLE`),
seeded random in-limit configurations; per block size M, the median over ``repeat``
runs of the time per configuration of

- ``numpy``: the NumPy pass then coal (``CollisionModel._prepare`` and ``_free_block``, what
  ``is_free`` does for M > :data:`~smm_pin.collision.direct.DIRECT_MAX`);
- ``direct``: :meth:`~smm_pin.collision.direct.DirectPairs.free` per configuration;

and the same for the distance (``_distance_block`` vs ``DirectPairs.nearest``),
interleaved so both see the same load. The verdicts of both are compared too.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from smm_pin.bench.atlas import panda_axis_task
from smm_pin.bench.runner import machine


def main() -> None:
    """Time both paths per block size and print the medians per configuration [ms]."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--configs", type=int, default=128)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    task = panda_axis_task(table=True)
    model, robot = task.robot.collisions, task.robot
    rng = np.random.default_rng(0)
    q = robot.lower + (robot.upper - robot.lower) * rng.random((args.configs, robot.nq))
    direct = model._direct
    verdict_numpy = model._free_block(*model._prepare(q))
    verdict_direct = np.array([direct.free(c, model.clearance) for c in q])
    d_numpy, _ = model._distance_block(*model._prepare(q))
    d_direct = np.array([direct.nearest(c)[0] for c in q])
    out: dict = {
        "machine": machine(),
        "configs": args.configs,
        "free_fraction": float(verdict_numpy.mean()),
        "verdicts_agree": bool(np.array_equal(verdict_numpy, verdict_direct)),
        "max_distance_difference_m": float(np.abs(d_numpy - d_direct).max()),
        "ms_per_configuration": {},
    }
    paths = {
        "free_numpy": lambda b: model._free_block(*model._prepare(b)),
        "free_direct": lambda b: [direct.free(c, model.clearance) for c in b],
        "distance_numpy": lambda b: model._distance_block(*model._prepare(b)),
        "distance_direct": lambda b: [direct.nearest(c) for c in b],
    }
    for m in (1, 2, 4, 8, 16, 32):
        times: dict[str, list[float]] = {k: [] for k in paths}
        for _ in range(args.repeat):
            for name, fn in paths.items():
                t0 = time.perf_counter()
                for s in range(0, args.configs, m):
                    fn(q[s : s + m])
                times[name].append(1e3 * (time.perf_counter() - t0) / args.configs)
        out["ms_per_configuration"][m] = {
            k: round(statistics.median(v), 4) for k, v in times.items()
        }
    if args.json:
        print(json.dumps(out))
        return
    for k in ("free_fraction", "verdicts_agree", "max_distance_difference_m"):
        print(f"{k}: {out[k]}")
    for m, row in out["ms_per_configuration"].items():
        print(f"M={m}: {json.dumps(row)}")


if __name__ == "__main__":
    main()
