"""Benchmarks behind ``smm bench``: the runner and every benchmark case, in one home.

- :mod:`.runner` — the case registry, timing by median of repeats, the machine.
- :mod:`.sweep`, :mod:`.ssik`, :mod:`.atlas`, :mod:`.ca`, :mod:`.topology`, :mod:`.plan` — the
  cases, registered on import.

Heavy cases (N = 6000, peak memory) live as scripts in ``benchmarks/`` at the repository root.
"""

from .runner import CASE_MODULES, benchmark, cases, machine, run_case

__all__ = ["CASE_MODULES", "benchmark", "cases", "machine", "run_case"]
