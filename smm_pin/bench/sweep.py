"""``smm bench`` cases of the sweep (the paper's Table 2 rows for the sweep).

N = 6000 (5.7 × 10⁷ points, peak memory) runs as a script in a fresh
process: ``benchmarks/bench_sweep_n6000.py``.

With collisions (issue 12; compare with ``sweep-n300-grid`` in the same run):
``sweep-n300-obstacle`` adds :data:`BALL` (obstacles only), the sphere that cuts
one of the two manifolds at the paper's target in two
(``tests/test_collision_sweep_ca.py``); ``sweep-n300-obstacle-self`` checks
dh5's self-collision pairs too.
"""

from __future__ import annotations

from .runner import benchmark

__all__: list[str] = []

PAPER_TARGET = (0.2, 0.0, 0.3)
#: The obstacle of the collision cases: a sphere of radius 0.05 m at (0, 0, 0.2) m.
BALL = {"name": "ball", "shape": "sphere", "radius": 0.05, "xyz": [0.0, 0.0, 0.2]}


def _task(**collisions):
    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import PositionTask

    return PositionTask(load_robot("dh5", **collisions), PAPER_TARGET)


def _ball_task(self_collision: bool):
    from ..collision import scene_from_dict

    scene = scene_from_dict({"obstacles": [BALL]})
    return _task(scene=scene, self_collision=self_collision)


def _case(task=None, **options):
    from ..sweep import sweep

    task = task if task is not None else _task()
    sweep(task, **options)  # warm-up: imports, plugin look-up

    def work():
        return sweep(task, **options)

    def report(result) -> dict:
        out = {"points": result.points, "components": result.n_components}
        for key in ("sweep_s", "cluster_s", "refine_s", "check_s", "clearance_s"):
            if key in result.info:
                out[key] = result.info[key]
        if "colliding_points" in result.info:
            out["colliding_points"] = result.info["colliding_points"]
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


@benchmark(
    "sweep-n300-obstacle",
    description="dh5 sweep, N=300, grid clustering, one ball obstacle (no self-collision)",
)
def _n300_obstacle():
    return _case(_ball_task(self_collision=False), n=300, cluster="grid")


@benchmark(
    "sweep-n300-obstacle-self",
    description="dh5 sweep, N=300, grid clustering, one ball obstacle and self-collision",
)
def _n300_obstacle_self():
    return _case(_ball_task(self_collision=True), n=300, cluster="grid")
