"""The public entry :func:`plan`: a least-cost joint path along a tool path, over every component."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ...kinematics.robot import Robot
from .result import PlanResult

__all__ = ["COSTS", "plan"]

#: Cost names :func:`plan` accepts.
COSTS = ("length",)


def plan(
    robot: str | Path | Robot,
    task_kind: str,
    waypoints: ArrayLike,
    *,
    frame: str | None = None,
    max_step: float = 0.1,
    cyclic: bool = False,
    start: ArrayLike | None = None,
    cost: str = "length",
    weights: Sequence[float] | None = None,
    resolution: float | None = None,
    scene: object | None = None,
    tool_axis: str = "z",
    finder: str = "auto",
    sweep_n: int | None = None,
    ca_cell: float | None = None,
    refine: bool = True,
    max_cyclic_starts: int = 4096,
    progress: bool = False,
) -> PlanResult:
    """Plan a least-cost joint path along a tool path over every self-motion component.

    (Work in progress: signature and result fields are fixed.)
    """
    raise NotImplementedError("plan() is being written on branch i22")
