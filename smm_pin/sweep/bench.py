"""``smm bench`` cases of the sweep (the paper's Table 2 rows for the sweep).

N = 6000 (5.7 × 10⁷ points, peak memory) runs as a script in a fresh
process: ``benchmarks/bench_sweep_n6000.py``.
"""

from __future__ import annotations

from ..bench import benchmark

__all__: list[str] = []

PAPER_TARGET = (0.2, 0.0, 0.3)


def _task():
    from ..robot import load_robot
    from ..tasks import PositionTask

    return PositionTask(load_robot("dh5"), PAPER_TARGET)


def _case(**options):
    from . import sweep

    task = _task()
    sweep(task, **options)  # warm-up: imports, plugin look-up

    def work():
        return sweep(task, **options)

    def report(result) -> dict:
        out = {"points": result.points, "components": result.n_components}
        for key in ("sweep_s", "cluster_s", "refine_s", "check_s"):
            if key in result.info:
                out[key] = result.info[key]
        return out

    return work, report


@benchmark("sweep-n300", paper_seconds=0.46, description="dh5 sweep, N=300, no clustering")
def _n300():
    return _case(n=300, cluster="none")


@benchmark("sweep-n300-grid", description="dh5 sweep, N=300, grid-graph clustering")
def _n300_grid():
    return _case(n=300, cluster="grid")


@benchmark("sweep-n300-refine", description="dh5 sweep, N=300, fold refinement + grid")
def _n300_refine():
    return _case(n=300, cluster="grid", refine=True)


@benchmark("sweep-n1000-grid", description="dh5 sweep, N=1000, grid-graph clustering")
def _n1000_grid():
    return _case(n=1000, cluster="grid")
