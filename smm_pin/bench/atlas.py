"""``smm bench`` cases of the continuation method (the paper's Table 2 continuation row).

- ``atlas-dh5``: dh5 at the paper's target, θ = π/6, ε = 0.1, σ = 0.3, one
  component (the largest, from :data:`DH5_LARGEST_SEED`); paper: 11.9 s, 2,227 charts.
- ``atlas-dh5-all``: every component, default seeding: the sweep (N = 300)
  finds the components, the atlas covers them and every one of the 144,648
  sweep points is checked to lie within σ of a chart (until issue 10 this case
  seeded from the sweep plus 200 random starts, without the check).
- ``atlas-dh5-random``: every component from random starts only (batches of
  200 until the Good–Turing unseen mass ≤ 0.01), the old ``atlas-dh5-all``
  seeding without the sweep.
- ``atlas-panda-axis-all``: panda (fingers locked), axis task at the tool
  pose of :data:`PANDA_READY`, every component, σ = 0.3, finder seeding with
  the CA (h = 0.2 rad, 1024 seeds per round) pinned: it finds the components,
  the atlas covers them, every CA point checked (until issue 10: 200 random
  starts, no finder). The ``auto`` finder now picks ssik's exact axis sweep for
  this task (``analytic-panda-axis-hybrid`` measures that); these cases keep
  the CA so that their figures stay comparable.
- ``atlas-panda-axis-random``: the same from random starts only (the old
  seeding, with the step floor of issue 10).
- ``hybrid-panda-axis``: the hybrid method, every component, default
  parameters with the CA finder pinned (h = 0.1 rad), collision-free: the
  baseline of the next;
- ``hybrid-panda-axis-table``: the same with collisions: self-collision (the
  Panda's SRDF pairs) and one table box (:data:`PANDA_TABLE`). Issue 12's
  target: median ≤ 5× ``hybrid-panda-axis`` in the same run.
- ``hybrid-panda-axis-auto`` / ``hybrid-panda-axis-table-auto``: the same two
  with the default finder (``auto``: ssik's exact axis sweep at its
  ``finder_n`` = 150 when the analytic extra is installed, else the CA).

Each reports charts, charts per second and the time split (projection,
tangent spaces, neighbour search, clipping).
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidParameter
from .runner import benchmark

__all__ = [
    "DH5_LARGEST_SEED",
    "PANDA_READY",
    "PANDA_TABLE",
    "PAPER_TARGET",
    "panda_axis_task",
]

PAPER_TARGET = (0.2, 0.0, 0.3)

#: A configuration on the largest manifold of dh5 at the paper's target [rad]
#: (the first random seed of ``build_atlas(task, rng=0)``; tests check it lies
#: on the sweep's largest component).
DH5_LARGEST_SEED = (
    -0.1374765513015217,
    0.013860488892083911,
    1.7300812743817735,
    -1.9475183563811607,
    2.9093494784580827,
)

#: The panda's usual "ready" configuration [rad].
PANDA_READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


#: The table of the collision cases, as a scene entry: a box in front of the Panda,
#: x ∈ [0.2, 1.0] m, y ∈ [−0.6, 0.6] m, z ∈ [−0.3, 0.3] m (its top 0.3 m above the base).
PANDA_TABLE = {
    "name": "table",
    "shape": "box",
    "size": [0.8, 1.2, 0.6],
    "pose": [0.6, 0.0, 0.0, 0.0, 0.0, 0.0],
}


def panda_axis_task(*, table: bool = False):
    """Axis task of the panda: the tool-centre point and tool z axis at :data:`PANDA_READY`.

    Args:
        table: with collisions: self-collision and the :data:`PANDA_TABLE` box.
    """
    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import AxisTask

    if not isinstance(table, bool):
        raise InvalidParameter("table", table, "True or False")
    if table:
        from ..collision import scene_from_dict

        robot = load_robot("panda", scene=scene_from_dict({"obstacles": [PANDA_TABLE]}))
    else:
        robot = load_robot("panda")
    placement = robot.frame_placement(np.array(PANDA_READY))
    target = np.concatenate([placement.translation, placement.rotation[:, 2]])
    return AxisTask(robot, target)


def _dh5_task():
    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import PositionTask

    return PositionTask(load_robot("dh5"), PAPER_TARGET)


def _report(result) -> dict:
    info = result.info
    out = {
        "charts": info["charts"],
        "components": result.n_components,
        "component_sizes": result.component_sizes,
        "charts_per_s": round(info["charts"] / result.seconds, 1) if result.seconds else None,
        # CPU time of the run (process_time): steadier than wall time on a shared machine
        "cpu_s": info.get("cpu_seconds"),
        "max_residual": result.max_residual,
    }
    for key in ("projection", "tangent", "search", "clipping"):
        out[f"{key}_s"] = info[f"seconds_{key}"]
    out["projections"] = info["projections"]
    return out


def _case(make_task, all_components: bool, **options):
    from ..atlas.build import all_components as run_all
    from ..atlas.build import build_atlas

    task = make_task()
    if all_components:

        def work():
            return run_all(task, **options)

    else:
        seed = options.pop("seed")

        def work():
            return build_atlas(task, seed, **options)

    work()  # warm-up: imports, sweep plugin look-up
    return work, _report


@benchmark(
    "atlas-dh5",
    paper_seconds=11.9,
    description="dh5 continuation, paper parameters, one component (paper: 2,227 charts)",
)
def _dh5():
    return _case(_dh5_task, False, seed=np.array(DH5_LARGEST_SEED))


@benchmark(
    "atlas-dh5-all",
    description="dh5 continuation, every component (sweep finds, atlas covers, cover checked)",
)
def _dh5_all():
    return _case(_dh5_task, True)


@benchmark(
    "atlas-dh5-random",
    description="dh5 continuation, every component from random starts (Good–Turing stop)",
)
def _dh5_random():
    return _case(_dh5_task, True, seeding="random")


@benchmark(
    "atlas-panda-axis-random",
    description="panda axis task, every component from random starts (Good–Turing stop)",
)
def _panda_random():
    return _case(panda_axis_task, True, seeding="random")


@benchmark(
    "atlas-panda-axis-all",
    description="panda axis task, every component, sigma=0.3 (CA finds, atlas covers)",
)
def _panda_all():
    return _case(panda_axis_task, True, finder="ca")


def _hybrid_report(result) -> dict:
    info = result.info
    out = {
        "charts": info["charts"],
        "components": result.n_components,
        "component_sizes": result.component_sizes,
        "complete": info["complete"],
        "finder_s": info["finder_seconds"],
        "atlas_s": info["atlas_seconds"],
        "finder_points": info["finder_points"],
        "finder": result.params.get("finder"),
    }
    for key in ("collision_checks", "cuts_at_collision", "min_clearance"):
        if key in info:
            out[key] = info[key]
    return out


def _hybrid_case(table: bool, finder: str = "ca"):
    from ..hybrid import hybrid

    task = panda_axis_task(table=table)

    def work():
        return hybrid(task, finder=finder)

    work()  # warm-up: imports, the collision model's first calls
    return work, _hybrid_report


@benchmark(
    "hybrid-panda-axis",
    description="panda axis task, hybrid (CA h=0.1 finds, atlas covers), no collisions",
)
def _hybrid_panda():
    return _hybrid_case(False)


@benchmark(
    "hybrid-panda-axis-table",
    description="panda axis task, hybrid, self-collision + one table box (≤ 5× hybrid-panda-axis)",
)
def _hybrid_panda_table():
    return _hybrid_case(True)


@benchmark(
    "hybrid-panda-axis-auto",
    description="panda axis task, hybrid with the default finder (ssik's exact sweep, N=150)",
)
def _hybrid_panda_auto():
    return _hybrid_case(False, "auto")


@benchmark(
    "hybrid-panda-axis-table-auto",
    description="panda axis task, hybrid, default finder, self-collision + one table box",
)
def _hybrid_panda_table_auto():
    return _hybrid_case(True, "auto")
