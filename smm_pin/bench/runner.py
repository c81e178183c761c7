"""Benchmarks behind ``smm bench``: named cases, timed by median of repeats.

A case is a function that takes no argument and returns a callable to time
(the set-up stays outside the timing) and optionally a dict of figures to
report beside the time. Cases register with :func:`benchmark` in the modules
listed in ``CASE_MODULES``; ``smm bench`` imports them, runs each ``repeat``
times, and reports the median, min and max wall time [s] and the machine.

Heavy cases (N = 6000, peak memory) live as scripts in ``benchmarks/``.
"""

from __future__ import annotations

import importlib
import os
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = [
    "BenchCase",
    "CASE_MODULES",
    "benchmark",
    "cases",
    "machine",
    "run_case",
]

#: Modules that register benchmark cases when imported.
CASE_MODULES: tuple[str, ...] = (
    "smm_pin.bench.sweep",
    "smm_pin.bench.ssik",
    "smm_pin.bench.atlas",
    "smm_pin.bench.ca",
    "smm_pin.bench.topology",
    "smm_pin.bench.plan",
)

Setup = Callable[[], "tuple[Callable[[], object], Callable[[object], dict] | None]"]


@dataclass(frozen=True)
class BenchCase:
    """A registered benchmark case.

    Attributes:
        name: case name, e.g. ``sweep-n300``.
        setup: returns ``(work, report)``: ``work()`` is timed; ``report(result)``
            (or None) turns the last result into figures such as point counts.
        paper_seconds: the paper's figure for the same job [s], when it has one.
        description: one line for the table.
    """

    name: str
    setup: Setup
    paper_seconds: float | None = None
    description: str = ""


_CASES: dict[str, BenchCase] = {}


def benchmark(name: str, *, paper_seconds: float | None = None, description: str = ""):
    """Decorator registering a set-up function as a benchmark case."""

    def register(setup: Setup) -> Setup:
        _CASES[name] = BenchCase(name, setup, paper_seconds, description)
        return setup

    return register


def cases() -> dict[str, BenchCase]:
    """All registered cases (importing ``CASE_MODULES`` first), by name."""
    for mod in CASE_MODULES:
        importlib.import_module(mod)
    return dict(_CASES)


def machine() -> dict:
    """The machine the figures come from: CPU model, cores, Python, platform."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def run_case(case: BenchCase, repeat: int = 5) -> dict:
    """Run one case ``repeat`` times; returns median/min/max seconds and its figures."""
    work, report = case.setup()
    times = []
    result: object = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - t0)
    out = {
        "case": case.name,
        "description": case.description,
        "repeat": repeat,
        "median_s": statistics.median(times),
        "min_s": min(times),
        "max_s": max(times),
        "paper_s": case.paper_seconds,
    }
    if case.paper_seconds and out["median_s"] > 0:
        out["speedup_vs_paper"] = case.paper_seconds / out["median_s"]
    if report is not None:
        out.update(report(result))
    return out
