"""``smm bench`` cases of the cellular-automata method (the paper's Table 2 CA row).

- ``ca-dh5``: dh5 at the paper's target, cell side 0.05 rad (the paper quotes
  11,347 s for Wu et al.'s CA on this arm and target).
- ``ca-dh5-coarse``: the same at 0.1 rad.
- ``ca-panda-axis``: panda (fingers locked), axis task at the tool pose of the
  ready configuration :data:`PANDA_READY`, cell side 0.2 rad (2-D manifolds in 7-D).

Each reports occupied and visited cells, cells per second, components and the
largest residual.
"""

from __future__ import annotations

import numpy as np

from .runner import benchmark

__all__ = ["PANDA_READY", "PAPER_SECONDS", "PAPER_TARGET", "dh5_task", "panda_axis_task"]

PAPER_TARGET = (0.2, 0.0, 0.3)

#: The paper's runtime for the cellular automata of Wu et al. on dh5 (Table 2) [s].
PAPER_SECONDS = 11347.0

#: The panda's usual "ready" configuration [rad].
PANDA_READY = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)


def dh5_task():
    """Position task of dh5 at the paper's target [0.2, 0, 0.3] m."""
    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import PositionTask

    return PositionTask(load_robot("dh5"), PAPER_TARGET)


def panda_axis_task():
    """Axis task of the panda: tool-centre point and tool z axis at :data:`PANDA_READY`."""
    from ..kinematics.catalog import load_robot
    from ..kinematics.tasks import AxisTask

    robot = load_robot("panda")
    placement = robot.frame_placement(np.array(PANDA_READY))
    return AxisTask(robot, np.concatenate([placement.translation, placement.rotation[:, 2]]))


def _report(result) -> dict:
    info = result.info
    return {
        "cells_occupied": info["cells_occupied"],
        "cells_visited": info["cells_visited"],
        "cells_per_s": round(info["cells_occupied"] / result.seconds) if result.seconds else None,
        "components": result.n_components,
        "component_sizes": result.component_sizes,
        "face_tests": info["face_tests"],
        "max_residual": result.max_residual,
    }


def _case(make_task, cell: float):
    from ..ca.automaton import cellular_automata

    task = make_task()

    def work():
        return cellular_automata(task, cell=cell)

    return work, _report


@benchmark(
    "ca-dh5",
    paper_seconds=PAPER_SECONDS,
    description="cellular automata, dh5 at the paper target, cell 0.05 rad",
)
def _ca_dh5():
    return _case(dh5_task, 0.05)


@benchmark("ca-dh5-coarse", description="cellular automata, dh5 at the paper target, cell 0.1 rad")
def _ca_dh5_coarse():
    return _case(dh5_task, 0.1)


@benchmark("ca-panda-axis", description="cellular automata, panda axis task (r = 2), cell 0.2 rad")
def _ca_panda_axis():
    return _case(panda_axis_task, 0.2)
