"""The work of a map, estimated before it starts and refused over a budget.

:func:`estimate_work` multiplies the targets still to compute by a prior time per
target (:data:`SECONDS_PER_TARGET`, scaled by the method's resolution);
:func:`check_work` says the estimate on the log and refuses it over the budget
(:data:`MAX_WORK_S`, or the caller's). A million-target sweep map is ≈ 20,000 CPU
seconds: refused by default, with the flag that raises the budget.
"""

from __future__ import annotations

from collections.abc import Callable

from ..exceptions import InvalidParameter

__all__ = ["MAX_WORK_S", "SECONDS_PER_TARGET", "check_work", "estimate_work"]

#: Prior CPU time of one target per method [s], medians over dh5 targets at the default
#: parameters on this project's 2-core machine (sweep N = 300: 0.02 s, scaled by (N/300)²;
#: CA cell 0.1 rad: 3 s, scaled by (0.1/cell)²; hybrid: 1.3 s). An estimate, not a promise.
SECONDS_PER_TARGET = {"sweep": 0.02, "ca": 3.0, "hybrid": 1.3}
#: Default work budget of a map: estimated CPU seconds above which it is refused
#: (one hour of CPU; ``max_work_s`` / ``smm map --max-work`` raises it).
MAX_WORK_S = 3600.0


def estimate_work(method: str, params: dict, targets: int) -> float:
    """Estimated CPU time of ``targets`` targets [s] (:data:`SECONDS_PER_TARGET`, scaled)."""
    per = SECONDS_PER_TARGET[method]
    if method == "sweep":
        per *= (float(params.get("n", 300)) / 300.0) ** 2
    elif method == "ca":
        per *= (0.1 / float(params.get("cell", 0.1))) ** 2
    return per * targets


def check_work(
    method: str,
    params: dict,
    pending: int,
    lanes: int | None,
    max_work_s: float | None,
    say: Callable[[str], None],
) -> float:
    """Say the estimated work of ``pending`` targets; refuse it over ``max_work_s``.

    Args:
        method: ``sweep``, ``ca`` or ``hybrid``.
        params: the method's parameters.
        pending: targets still to compute.
        lanes: workers running in parallel, or None when unknown (a remote cluster).
        max_work_s: the budget [CPU s], or None for none.
        say: where the estimate line goes.

    Returns:
        The estimate [CPU s].

    Raises:
        InvalidParameter: the estimate is over ``max_work_s``.
    """
    cpu = estimate_work(method, params, pending)
    wall = f", ≈ {cpu / lanes:,.0f} s on {lanes} workers" if lanes else ""
    say(
        f"estimate: {pending:,} targets to compute × ≈ {cpu / max(pending, 1):.3g} s "
        f"({method}) ≈ {cpu:,.0f} s of CPU{wall}"
    )
    if max_work_s is not None and cpu > max_work_s:
        raise InvalidParameter(
            "map work",
            f"≈ {cpu:,.0f} s of CPU for {pending:,} targets",
            f"at most {max_work_s:,.0f} s (fewer targets, or raise the budget: "
            "--max-work SECONDS / max_work_s=)",
        )
    return cpu
