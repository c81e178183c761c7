"""Collision checks per second: the pruned model against coal on every pair.

    python benchmarks/bench_collision.py [--runs 5] [--json]

Cases (each a median of ``--runs`` runs, all measured in this one process):

1. dh5, the paper's target, sweep N = 300 (144,648 configurations on the
   manifold): the sweep alone (the baseline), then ``is_free`` on all its
   points with one obstacle (a sphere, a box), with and without self-collision;
2. Panda, 2,000 seeded random in-limit configurations: self-collision only
   (SRDF pairs), and self-collision + a table box under the arm;
3. for each, the unpruned reference: Pinocchio's ``computeCollisions`` on the same
   checked pairs, one configuration at a time (timed on a sample, scaled), and
   ``distance`` on a sample.

Prints checks per second, the ratio pruned/unpruned, and where the time goes.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pinocchio as pin

import smm_pin
from smm_pin.collision import Obstacle, Scene
from smm_pin.sweep import sweep

DH5_OBSTACLES = {
    "sphere r=0.08 at (0, 0.25, 0.3)": Obstacle("ball", "sphere", (0.08,), (0, 0.25, 0.3, 0, 0, 0)),
    "box 0.1x0.5x0.5 at (0, 0.3, 0.3)": Obstacle(
        "wall", "box", (0.1, 0.5, 0.5), (0.0, 0.3, 0.3, 0, 0, 0)
    ),
}
TABLE = Obstacle("table", "box", (1.2, 1.0, 0.04), (0.3, 0.0, -0.021, 0, 0, 0))


def median_time(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def unpruned_rate(robot, qs: np.ndarray, runs: int, sample: int = 4000) -> float:
    """Configurations per second of Pinocchio's computeCollisions on the checked pairs.

    One C++ call per configuration, every checked pair, stopping at the first
    collision; a spread-out sample of ``sample`` configurations, median of ``runs``.
    """
    gm = robot.collisions.geometry_model
    gd = gm.createData()
    sub = qs[:: max(1, len(qs) // sample)][:sample]

    def loop() -> None:
        for q in sub:
            pin.computeCollisions(robot.model, robot.data, gm, gd, q, True)

    return len(sub) / median_time(loop, runs)


def case(name: str, robot, qs: np.ndarray, runs: int, baseline: float | None) -> dict:
    cm = robot.collisions
    seconds = median_time(lambda: cm.is_free(qs), runs)
    free = cm.is_free(qs)
    ref_rate = unpruned_rate(robot, qs, runs)
    sample = qs[:: max(1, len(qs) // 2000)][:2000]
    dist_s = median_time(lambda: cm.distance(sample), max(1, runs // 2))
    row = {
        "case": name,
        "configurations": len(qs),
        "pairs": len(cm.pair_names),
        "free_fraction": round(float(free.mean()), 4),
        "is_free_s": round(seconds, 4),
        "checks_per_s": round(len(qs) / seconds),
        "unpruned_checks_per_s": round(ref_rate),
        "speedup_vs_unpruned": round(len(qs) / seconds / ref_rate, 1),
        "distance_us_per_config": round(1e6 * dist_s / len(sample), 1),
    }
    if baseline is not None:
        row["sweep_s"] = round(baseline, 4)
        row["sweep_plus_is_free_s"] = round(baseline + seconds, 4)
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    dh5 = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(dh5, [0.2, 0.0, 0.3])
    sweep_s = median_time(lambda: sweep(task, n=300, cluster="none"), args.runs)
    qs = sweep(task, n=300, cluster="none").q
    for label, ob in DH5_OBSTACLES.items():
        for self_collision in (False, True):
            robot = smm_pin.load_robot("dh5", scene=Scene((ob,)), self_collision=self_collision)
            name = f"dh5 N=300 {label}" + (" + self" if self_collision else "")
            rows.append(case(name, robot, qs, args.runs, sweep_s))
    panda = smm_pin.load_robot("panda")
    qp = panda.random_configurations(2000, np.random.default_rng(0))
    for label, scene in (("self-collision", None), ("self-collision + table", Scene((TABLE,)))):
        robot = smm_pin.load_robot("panda", collisions=True, scene=scene)
        rows.append(case(f"panda 2000 random, {label}", robot, qp, args.runs, None))
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    for r in rows:
        extra = ""
        if "sweep_s" in r:
            extra = (
                f"  sweep {r['sweep_s']:.3f} s, sweep + is_free {r['sweep_plus_is_free_s']:.3f} s"
            )
        print(
            f"{r['case']}: {r['configurations']} configurations, {r['pairs']} pairs, "
            f"free {r['free_fraction']:.3f}; is_free {r['is_free_s']:.3f} s = "
            f"{r['checks_per_s']:,} /s vs unpruned {r['unpruned_checks_per_s']:,} /s "
            f"(x{r['speedup_vs_unpruned']}); distance {r['distance_us_per_config']} us/config"
            + extra
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
