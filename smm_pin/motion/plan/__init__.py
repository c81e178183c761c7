"""Tool-path planning over every self-motion manifold (issue 22).

- :mod:`.samples`: per-waypoint samples of the whole self-motion set, thinned to a
  joint-space resolution, with component labels.
- :mod:`.graph`: the layered graph of consecutive waypoints' samples within the step bound.
- :mod:`.dp`: dynamic programming over the layered graph (open, fixed start, cyclic).
- :mod:`.refine`: continuous refinement of the grid optimum on the manifolds.
- :mod:`.result`: :class:`PlanResult`.
- :mod:`.planner`: :func:`plan`, the public entry.
"""

from .planner import COSTS, plan
from .result import PlanResult

__all__ = ["COSTS", "PlanResult", "plan"]
