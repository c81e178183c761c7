"""Checks shared by every entry point: plain types, numbers in range, the memory budget.

Methods validate their keyword arguments on entry with these helpers, so a
wrong type or a value that makes a method meaningless is an
:class:`~smm_pin.exceptions.InvalidParameter` naming the value and what is
valid, not a ``TypeError`` deep inside NumPy.

Memory budget: work whose size is known before it starts (grid points, seed
samples, neighbour graphs, path frames) is estimated in bytes and refused with
:class:`~smm_pin.exceptions.MemoryBudgetExceeded` when the estimate exceeds
:func:`memory_budget`: 8 GiB by default, or the environment variable
``SMM_MEMORY_BUDGET`` (bytes, or a number with a K/M/G/T suffix, powers of
1024: ``SMM_MEMORY_BUDGET=32G``), at least :data:`MIN_MEMORY_BUDGET` (1 MiB: below
it nothing fits, and ``1K`` is a unit typo for ``1G`` far more often than a wish).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
from numpy.typing import NDArray

from .exceptions import InvalidParameter, ManifoldTooLarge, MemoryBudgetExceeded, format_bytes

__all__ = [
    "DEFAULT_MEMORY_BUDGET",
    "MAX_COVERED_DIMENSION",
    "MEMORY_BUDGET_ENV",
    "MIN_MEMORY_BUDGET",
    "check_covered_dimension",
    "check_int",
    "check_memory",
    "check_number",
    "check_vector",
    "format_bytes",
    "memory_budget",
    "parse_bytes",
]

#: Default memory budget [bytes] (8 GiB).
DEFAULT_MEMORY_BUDGET = 8 * 2**30
#: The smallest budget accepted [bytes] (1 MiB).
MIN_MEMORY_BUDGET = 2**20
#: Environment variable that overrides the budget.
MEMORY_BUDGET_ENV = "SMM_MEMORY_BUDGET"

#: Largest manifold dimension r the atlas and the cellular automaton accept (issue 19).
#: Their work grows like (extent/step)^r: the Panda's position task (r = 4) ran the CA past
#: two minutes into 10,363 components; r ≤ 3 (the UR5's position task) finishes in seconds.
MAX_COVERED_DIMENSION = 3

_UNITS = {"": 1, "B": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}
_SIZE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([KMGT]?)(?:I?B)?\s*$", re.I)


def parse_bytes(text: str) -> int:
    """Bytes of a size such as ``8G``, ``512M``, ``1.5GiB`` or ``1000000``.

    Raises:
        InvalidParameter: not a size, or below :data:`MIN_MEMORY_BUDGET`.
    """
    m = _SIZE.match(str(text))
    value = float(m.group(1)) * _UNITS[m.group(2).upper()] if m else 0.0
    if not (m and math.isfinite(value) and value >= MIN_MEMORY_BUDGET):
        raise InvalidParameter(
            MEMORY_BUDGET_ENV,
            text,
            "a size of at least 1M: bytes, or a number with K, M, G or T (8G)",
        )
    return int(value)


def memory_budget() -> int:
    """The memory budget [bytes]: ``SMM_MEMORY_BUDGET`` if set, else 8 GiB."""
    text = os.environ.get(MEMORY_BUDGET_ENV, "").strip()
    return parse_bytes(text) if text else DEFAULT_MEMORY_BUDGET


def check_memory(what: str, nbytes: float, hint: str = "", param: str | None = None) -> None:
    """Refuse work estimated at ``nbytes`` bytes when it exceeds :func:`memory_budget`.

    Args:
        what: the work, for the message (``"a sweep at N = 12000"``).
        nbytes: the estimate [bytes] (may be inf).
        hint: how to make the work smaller (``"use a smaller N"``).
        param: the parameter the hint is about (``"n"``): the command line names its own
            flag for it (:meth:`~smm_pin.exceptions.MemoryBudgetExceeded.message`).

    Raises:
        MemoryBudgetExceeded: the estimate is over the budget.
    """
    budget = memory_budget()
    if not nbytes <= budget:  # also catches NaN
        raise MemoryBudgetExceeded(what, nbytes, budget, hint, param)


def check_number(
    name: str,
    value: object,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = True,
    high_open: bool = False,
    unit: str = "",
    valid: str | None = None,
) -> float:
    """A real number (not a bool, not NaN or inf) inside a range; returns it as a float.

    Args:
        name: the parameter, for the message.
        value: what the caller passed.
        low: lower bound (None: unbounded below).
        high: upper bound (None: unbounded above).
        low_open: the lower bound itself is excluded.
        high_open: the upper bound itself is excluded.
        unit: unit for the message (``"rad"``).
        valid: the whole "valid is …" text, when the range alone does not explain it.

    Raises:
        InvalidParameter: a non-number or a value outside the range.
    """
    if valid is None:
        bounds = []
        if low is not None:
            bounds.append(f"{'>' if low_open else '≥'} {low:g}")
        if high is not None:
            bounds.append(f"{'<' if high_open else '≤'} {high:g}")
        valid = " ".join(["a finite number", " and ".join(bounds)]).strip()
        valid += f" [{unit}]" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise InvalidParameter(name, value, valid)
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParameter(name, value, valid)
    if low is not None and (v < low or (low_open and v == low)):
        raise InvalidParameter(name, value, valid)
    if high is not None and (v > high or (high_open and v == high)):
        raise InvalidParameter(name, value, valid)
    return v


def check_int(name: str, value: object, *, low: int = 1, high: int | None = None) -> int:
    """An integer (not a bool) in ``[low, high]``; returns it as an int.

    Raises:
        InvalidParameter: a non-integer or a value outside the range.
    """
    valid = f"an integer ≥ {low}" if high is None else f"an integer in [{low}, {high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidParameter(name, value, valid)
    if value < low or (high is not None and value > high):
        raise InvalidParameter(name, value, valid)
    return int(value)


def check_vector(name: str, value: object, length: int, what: str) -> NDArray[np.float64]:
    """``length`` finite real numbers (a configuration, a cell side per joint), as floats.

    Args:
        name: the parameter, for the message.
        value: what the caller passed (a sequence or array).
        length: how many numbers.
        what: what the numbers are (``"joint values [rad / m]"``).

    Raises:
        InvalidParameter: not numbers, the wrong count, or NaN / inf entries.
    """
    valid = f"{length} finite numbers ({what})"
    if isinstance(value, (str, bytes, dict)):
        raise InvalidParameter(name, value, valid)
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidParameter(name, value, valid) from err
    if v.shape != (length,) or not np.all(np.isfinite(v)):
        raise InvalidParameter(name, value, valid)
    return v


def check_covered_dimension(task, method: str) -> None:
    """Refuse a task whose manifold is too high-dimensional for ``method`` (before any work).

    Args:
        task: the task (its ``redundancy`` r = n − m).
        method: the method's name, for the message (``atlas``, ``ca``, ``hybrid``).

    Raises:
        ManifoldTooLarge: r > :data:`MAX_COVERED_DIMENSION`, naming r, the task and what
            to run instead (a pose or axis task, or locked joints).
    """
    r = int(task.redundancy)
    if r > MAX_COVERED_DIMENSION:
        n = int(task.robot.nq)
        raise ManifoldTooLarge(method, r, n, task.kind, n - r, MAX_COVERED_DIMENSION)
