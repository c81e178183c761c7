"""Start-up of the command line: whole-process wall and CPU time of ``smm`` commands.

Each run is a fresh process, timed from outside (start to exit, imports
included), as a user at the prompt sees it:

    python benchmarks/bench_startup.py [--runs 5] [--baseline CHECKOUT] [--json]

Commands: ``smm --help``, ``smm info dh5``, ``smm sweep`` (the paper's case:
dh5, p = [0.2, 0, 0.3] m, N = 300, grid clustering) and, as yardsticks in the
same run, ``python -c pass``, ``import numpy`` and ``import pinocchio`` (what
any command that loads a robot must pay). Targets (issue 14): ``smm info dh5``
≤ 0.35 s and ``smm sweep`` ≤ 0.5 s wall, medians of 5. The runs interleave the
commands (A B C … A B C …) so a change in machine load moves them all alike;
the ratios to ``import pinocchio`` are taken run by run. CPU time is the
child's user + system time from ``os.wait4``. ``--baseline CHECKOUT`` also
times the ``smm`` commands of another checkout (its folder first on
``PYTHONPATH``), interleaved with these, and reports the ratio new / baseline.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

PY = sys.executable
SMM = [PY, "-m", "smm_pin"]
COMMANDS: dict[str, list[str]] = {
    "python -c pass": [PY, "-c", "pass"],
    "import numpy": [PY, "-c", "import numpy"],
    "import pinocchio": [PY, "-c", "import pinocchio"],
    "smm --help": [*SMM, "--help"],
    "smm info dh5": [*SMM, "info", "dh5"],
    "smm sweep": [*SMM, "sweep"],
}
BASELINE = "import pinocchio"
TARGETS = {"smm info dh5": 0.35, "smm sweep": 0.5}


def time_once(argv: list[str], env: dict | None = None) -> tuple[float, float]:
    """Wall and CPU seconds of one run of ``argv`` (output discarded)."""
    t0 = time.perf_counter()
    # run outside any checkout: the current folder would come first on sys.path
    proc = subprocess.Popen(
        argv,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        cwd=tempfile.gettempdir(),
    )
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited with {proc.returncode}")
    return wall, usage.ru_utime + usage.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--baseline", default=None, metavar="CHECKOUT", help="another checkout")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    commands = dict(COMMANDS)
    envs: dict[str, dict | None] = {name: None for name in commands}
    if args.baseline:
        env = dict(os.environ, PYTHONPATH=os.path.abspath(args.baseline))
        for name, argv in COMMANDS.items():
            if name.startswith("smm"):
                commands[f"{name} (baseline)"] = argv
                envs[f"{name} (baseline)"] = env
    if shutil.which("smm") is None:
        print("note: no `smm` on PATH; timing `python -m smm_pin`", file=sys.stderr)
    for name, argv in commands.items():  # warm-up: file cache, .pyc files
        time_once(argv, envs[name])
    wall: dict[str, list[float]] = {k: [] for k in commands}
    cpu: dict[str, list[float]] = {k: [] for k in commands}
    for _ in range(args.runs):
        for name, argv in commands.items():
            w, c = time_once(argv, envs[name])
            wall[name].append(w)
            cpu[name].append(c)
    rows = []
    for name in commands:
        ratio = [w / b for w, b in zip(wall[name], wall[BASELINE], strict=True)]
        row = {
            "command": name,
            "wall_median_s": statistics.median(wall[name]),
            "wall_min_s": min(wall[name]),
            "wall_max_s": max(wall[name]),
            "cpu_median_s": statistics.median(cpu[name]),
            "ratio_to_pinocchio": statistics.median(ratio),
        }
        base = f"{name} (baseline)"
        if base in wall:
            pairs = zip(wall[name], wall[base], strict=True)
            row["ratio_to_baseline"] = statistics.median(w / b for w, b in pairs)
        if name in TARGETS:
            row["target_s"] = TARGETS[name]
            row["meets_target"] = row["wall_median_s"] <= TARGETS[name]
        rows.append(row)
    if args.json:
        print(json.dumps({"runs": args.runs, "python": sys.version.split()[0], "rows": rows}))
        return 0
    print(f"{args.runs} runs each, interleaved; medians [s]")
    print(f"{'command':<18} {'wall':>7} {'min':>7} {'max':>7} {'cpu':>7} {'/pin':>6}  target")
    for r in rows:
        target = f"{r['ratio_to_baseline']:.2f}× baseline  " if "ratio_to_baseline" in r else ""
        if "target_s" in r:
            target += f"≤ {r['target_s']} {'met' if r['meets_target'] else 'MISSED'}"
        print(
            f"{r['command']:<18} {r['wall_median_s']:>7.3f} {r['wall_min_s']:>7.3f} "
            f"{r['wall_max_s']:>7.3f} {r['cpu_median_s']:>7.3f} {r['ratio_to_pinocchio']:>6.2f}"
            f"  {target}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
