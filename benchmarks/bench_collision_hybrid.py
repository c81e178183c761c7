"""Hybrid with collisions vs without, interleaved, with the time spent in the checker.

Usage::

    python benchmarks/bench_collision_hybrid.py [--repeat 5] [--json]

Runs the ``smm bench`` cases ``hybrid-panda-axis`` (no collisions) and
``hybrid-panda-axis-table`` (self-collision + the table box,
:data:`smm_pin.bench.atlas.PANDA_TABLE`) alternately, ``repeat`` times each, so
both see the same machine load, and reports per case the median wall and CPU time, the
median finder and atlas times, and — for the collision case — the median time
spent in :meth:`CollisionModel.is_free` and :meth:`CollisionModel.distance`
(the per-point clearance record) inside the finder and inside the atlas, and the
ratio of the medians (issue 12's target: ≤ 5).

The finder inside the hybrid records no per-point clearance
(:func:`smm_pin.hybrid.find_components` with ``record_clearance=False``: the
atlas needs only its free verdicts). ``--finder-with-clearance`` adds a third,
interleaved run of the collision case in which it does (``record_clearance=True``,
a ``distance`` query per finder point, as before), for comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

from smm_pin.bench.runner import cases, machine


class CheckerClock:
    """Wall time spent in ``CollisionModel.is_free`` / ``distance``, by stage."""

    def __init__(self) -> None:
        from smm_pin.collision import CollisionModel

        self.seconds = {"is_free": 0.0, "distance": 0.0}
        self.calls = {"is_free": 0, "distance": 0}
        for name in ("is_free", "distance"):
            orig = getattr(CollisionModel, name)

            def timed(model, q, _orig=orig, _name=name):
                t0 = time.perf_counter()
                try:
                    return _orig(model, q)
                finally:
                    self.seconds[_name] += time.perf_counter() - t0
                    self.calls[_name] += 1

            setattr(CollisionModel, name, timed)

    def take(self) -> dict:
        out = {f"{k}_s": round(v, 4) for k, v in self.seconds.items()}
        out.update({f"{k}_calls": v for k, v in self.calls.items()})
        self.seconds = dict.fromkeys(self.seconds, 0.0)
        self.calls = dict.fromkeys(self.calls, 0)
        return out


def main() -> None:
    """Run both cases interleaved and print the medians, the split and the ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--finder-with-clearance", action="store_true")
    args = ap.parse_args()
    from smm_pin import hybrid as hybrid_module

    clock = CheckerClock()
    # split the checker time into finder and atlas: time the finder call separately
    finder_checks: list[dict] = []
    orig_find = hybrid_module.find_components

    with_clearance = [False]  # the counterfactual case sets it

    def find(*a, **k):
        clock.take()
        found = orig_find(*a, record_clearance=with_clearance[0], **k)
        finder_checks.append(clock.take())
        return found

    hybrid_module.find_components = find
    names: tuple[str, ...] = ("hybrid-panda-axis", "hybrid-panda-axis-table")
    all_cases = cases()
    setups = {n: all_cases[n].setup() for n in names}  # includes one warm-up run each
    if args.finder_with_clearance:
        names += ("hybrid-panda-axis-table-finder-clearance",)
        setups[names[-1]] = setups["hybrid-panda-axis-table"]
    rows: dict[str, list[dict]] = {n: [] for n in names}
    load = os.getloadavg()  # 1, 5, 15 min load averages, before and after the runs
    for _ in range(args.repeat):
        for n in names:
            work, report = setups[n]
            finder_checks.clear()
            with_clearance[0] = n.endswith("finder-clearance")
            clock.take()
            t0, c0 = time.perf_counter(), time.process_time()
            result = work()
            seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
            atlas_checks = clock.take()
            row = {"seconds": seconds, "cpu": cpu, **report(result)}
            if "table" in n:
                row["finder_checker"] = finder_checks[-1]
                row["atlas_checker"] = atlas_checks
            rows[n].append(row)

    def med(n: str, key: str, sub: str | None = None) -> float:
        vals = [r[key][sub] if sub else r[key] for r in rows[n]]
        return round(statistics.median(vals), 4)

    out: dict = {"machine": machine(), "repeat": args.repeat, "load": [load, os.getloadavg()]}
    out["cases"] = {}
    for n in names:
        c = {
            "median_s": med(n, "seconds"),
            "median_cpu_s": med(n, "cpu"),
            "finder_s": med(n, "finder_s"),
            "atlas_s": med(n, "atlas_s"),
            "charts": rows[n][-1]["charts"],
            "components": rows[n][-1]["components"],
            "complete": rows[n][-1]["complete"],
        }
        if "table" in n:
            for stage in ("finder_checker", "atlas_checker"):
                c[stage] = {k: med(n, stage, k) for k in rows[n][-1][stage]}
            c["cuts_at_collision"] = rows[n][-1]["cuts_at_collision"]
        out["cases"][n] = c
    base, coll = (out["cases"][n] for n in names[:2])
    out["ratio"] = round(coll["median_s"] / base["median_s"], 2)
    out["cpu_ratio"] = round(coll["median_cpu_s"] / base["median_cpu_s"], 2)
    out["atlas_ratio"] = round(coll["atlas_s"] / base["atlas_s"], 2)
    if args.finder_with_clearance:
        alt = out["cases"][names[2]]
        out["ratio_finder_clearance"] = round(alt["median_s"] / base["median_s"], 2)
        out["cpu_ratio_finder_clearance"] = round(alt["median_cpu_s"] / base["median_cpu_s"], 2)
    if args.json:
        print(json.dumps(out))
        return
    for n, c in out["cases"].items():
        print(f"{n}: {json.dumps(c)}")
    print(f"ratio (median, with / without collisions): {out['ratio']} (CPU: {out['cpu_ratio']})")
    print(f"atlas part ratio: {out['atlas_ratio']}")
    if "ratio_finder_clearance" in out:
        print(f"ratio with the finder's clearance record: {out['ratio_finder_clearance']}")


if __name__ == "__main__":
    main()
