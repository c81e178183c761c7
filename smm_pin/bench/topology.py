"""``smm bench`` cases of the topology (issue 23): the paper's case, beside the hybrid.

- ``topology-paper-sweep``: :func:`~smm_pin.topology.component_topology` of the
  dh5 sweep at the paper's target (N = 300), with its check at N = 150 (the
  default); target ≤ 1 s.
- ``topology-paper-sweep-nocheck``: the same without the check.
- ``topology-paper-hybrid``: of the hybrid's result (the atlas's chart complex).
- ``hybrid-dh5-paper``: the hybrid itself on the same task, for the ratio.

The result being analysed is computed once in the set-up, outside the timing.
"""

from __future__ import annotations

from .runner import benchmark

__all__: list[str] = []

PAPER_TARGET = (0.2, 0.0, 0.3)


def _task():
    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import PositionTask

    return PositionTask(load_robot("dh5"), PAPER_TARGET)


def _report(rep) -> dict:
    return {
        "components": len(rep.components),
        "euler_characteristic": [c.euler_characteristic for c in rep.components],
        "genus": [c.genus for c in rep.components],
        "full_turns": [c.full_turns for c in rep.components],
        "confidence": [c.confidence for c in rep.components],
    }


def _topology_case(method: str, check: bool):
    from ..topology import component_topology

    task = _task()
    if method == "sweep":
        from ..sweep import sweep

        result = sweep(task, n=300)
    else:
        from ..hybrid import hybrid

        result = hybrid(task)

    def work():
        return component_topology(result, check=check, robot=task.robot, task=task)

    work()  # warm-up: imports
    return work, lambda rep: {**_report(rep), "source_s": round(result.seconds, 4)}


@benchmark(
    "topology-paper-sweep",
    description="topology of the dh5 sweep (N=300) at the paper's target, checked at N=150 (≤ 1 s)",
)
def _paper_sweep():
    return _topology_case("sweep", True)


@benchmark(
    "topology-paper-sweep-nocheck",
    description="topology of the dh5 sweep (N=300) at the paper's target, no second resolution",
)
def _paper_sweep_nocheck():
    return _topology_case("sweep", False)


@benchmark(
    "topology-paper-hybrid",
    description="topology of the dh5 hybrid's result (chart complex) at the paper's target",
)
def _paper_hybrid():
    return _topology_case("hybrid", True)


@benchmark("hybrid-dh5-paper", description="dh5 hybrid at the paper's target (for the ratio)")
def _hybrid_dh5():
    from ..hybrid import hybrid

    task = _task()

    def work():
        return hybrid(task)

    work()
    return work, lambda r: {"components": r.n_components, "charts": r.info.get("charts")}
