"""The complex of a result file: which builder, from what the result stores.

- ``sweep``: the file keeps the points, not the grid's validity masks, so the
  grid is rebuilt from the file's own robot, task, plugin and N with the
  sweep's grid routine, and its points are checked to be the file's points
  (same order, to 1e-12) before the file's component labels are put on them.
  Points the sweep added on refinement are not grid points and are left out.
- ``ca``: the occupied cells (``arrays["cells"]``) on the automaton's grid
  (cell side from the parameters); results whose χ would count more than
  :data:`CA_FACE_BUDGET` cube faces are merged f^n cells into one first (a
  coarser cover by cubes, stated as ``resolution["merged"]``). The check merges
  twice as many.
- ``atlas`` and ``hybrid``: the chart data; finder points appended for singular
  components carry no chart and get no complex.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import InvalidParameter
from ..manifold import ManifoldSet
from .charts import chart_complex
from .complex import CellComplex, first_rows, grid_complex
from .cubes import cube_complex

__all__ = [
    "CA_FACE_BUDGET",
    "METHODS",
    "ca_complex",
    "ca_factor",
    "complex_edges",
    "result_complex",
    "sweep_complex",
]

#: Cube faces counted for a CA result's χ at most (≈ 1 µs each): larger results are
#: merged f^n cells into one (``resolution["merged"] = f``), the coarsest cover kept.
CA_FACE_BUDGET = 12_000_000
#: Methods whose results have a complex.
METHODS = ("atlas", "ca", "hybrid", "sweep")


def sweep_complex(result: ManifoldSet, robot, task, n: int | None = None) -> CellComplex:
    """The grid complex of a sweep result (``n`` None: the result's own N).

    With another ``n`` the sweep is run again at that N and its own labels are
    used (the second resolution of the check).

    Raises:
        InvalidParameter: the file's points are not the grid its parameters give.
    """
    from ..components.grid_graph import grid_components
    from ..sweep.driver import NOISE_FRACTION
    from ..sweep.grid import run_grid
    from ..sweep.plugin import find_plugin

    plug = find_plugin(robot, task.frame)
    if plug is None or plug.name != result.params.get("plugin", plug.name):
        raise InvalidParameter("result plugin", result.params.get("plugin"), "an installed plugin")
    own = n is None
    n_use = int(result.params["n"]) if own else int(n)
    bound = plug.bind(task)
    target = np.asarray(task.target_numbers(), dtype=float)
    grid = run_grid(bound, robot, target, n_use)
    p = grid.q.shape[0]
    if own:
        same = result.q.shape[0] >= p and (
            np.array_equal(result.q[:p], grid.q)
            or np.allclose(result.q[:p], grid.q, rtol=0, atol=1e-12)
        )
        if not same:
            raise InvalidParameter(
                "result",
                "sweep points",
                "the grid its robot, task and N reproduce (rerun smm sweep)",
            )
        labels = result.component[:p]
    else:  # the sweep's own grid-graph labels at this N, its default noise rule
        labels = grid_components(
            grid.valid,
            grid.fold_ok,
            bound.folds,
            grid.closed,
            junctions=[(grid.index_of(par), groups) for par, groups in bound.junctions(target)],
            junction_radius=bound.junction_radius,
            min_points=max(1, math.ceil(NOISE_FRACTION * p)),
        ).labels
    cx = grid_complex(
        grid.q,
        grid.valid,
        labels,
        grid.closed,
        periodic=robot.periodic,
        lower=robot.lower,
        upper=robot.upper,
        fold_ok=grid.fold_ok,
        fold_pairs=bound.folds,
        junctions=[
            (grid.index_of(par), [(g[i], g[i + 1]) for g in gs for i in range(len(g) - 1)])
            for par, gs in bound.junctions(target)
        ],
        junction_radius=bound.junction_radius,
        resolution={"n": n_use, "grid": [int(a.size) for a in grid.axes]},
    )
    junctions = list(bound.junctions(target))
    if junctions:
        cx.notes.append(
            f"{len(junctions)} junction(s) (dh5: a' = 0, a circle of q3 over one cell; ssik: "
            "folds found while solving): branches glued only where their points coincide"
        )
    return cx


def ca_factor(cells: np.ndarray, labels: np.ndarray, budget: int = CA_FACE_BUDGET) -> int:
    """The smallest coarsening f ≥ 1 whose merged cells have at most ``budget`` faces.

    Merging f^n cells into one (index // f) keeps a cover of the manifold by convex
    cubes, f times coarser; the count of distinct (component, coarse cell) pairs
    times 3^n is what χ costs to count.
    """
    n = cells.shape[1] if cells.ndim == 2 else 1
    f = 1
    while True:
        coarse = np.concatenate([labels[:, None], cells // f], axis=1)
        if len(first_rows(coarse)) * 3**n <= budget or f >= 64:
            return f
        f += 1


def ca_complex(
    result: ManifoldSet, robot, task, factor: int | None = None, budget: int = CA_FACE_BUDGET
) -> CellComplex:
    """The occupied-cell complex of a CA result, coarsened by ``factor`` (None: :func:`ca_factor`).

    Raises:
        InvalidParameter: the result has no cells array.
    """
    from ..ca.grid import CellGrid

    if "cells" not in result.arrays:
        raise InvalidParameter("result", "ca", "a CA result with its cells array")
    grid = CellGrid(robot, result.params["cell"])
    cells = np.asarray(result.arrays["cells"], dtype=np.int64)
    labels = np.asarray(result.component, dtype=np.int64)
    f = ca_factor(cells, labels, budget) if factor is None else int(factor)
    resolution: dict = {"cell": result.params["cell"]}
    q = result.q
    shape = grid.shape
    if f > 1:
        keep = first_rows(np.concatenate([labels[:, None], cells // f], axis=1))
        cells, labels, q = cells[keep] // f, labels[keep], q[keep]
        shape = -(-np.asarray(grid.shape) // f)
        resolution["merged"] = f
    return cube_complex(
        cells,
        labels,
        shape,
        q=q,
        periodic=robot.periodic,
        lower=robot.lower,
        upper=robot.upper,
        dimension=robot.nq - task.dim,
        resolution=resolution,
    )


def result_complex(
    result: ManifoldSet, robot=None, task=None, *, budget: int = CA_FACE_BUDGET
) -> CellComplex:
    """The complex of any method's result (see the module docstring).

    Raises:
        InvalidParameter: a method without one (a path, …) or a result without the
            data it needs.
    """
    if result.method not in METHODS:
        raise InvalidParameter("result method", result.method, f"one of {', '.join(METHODS)}")
    robot = robot if robot is not None else result.load_robot()
    task = task if task is not None else result.load_task(robot)
    if result.method == "sweep":
        return sweep_complex(result, robot, task)
    if result.method == "ca":
        return ca_complex(result, robot, task, budget=budget)
    if "chart_centres" not in result.arrays:
        raise InvalidParameter("result", result.method, "a result with its chart data")
    return chart_complex(
        result.arrays,
        result.component,
        periodic=robot.periodic,
        lower=robot.lower,
        upper=robot.upper,
        resolution={"sigma": result.params.get("sigma")},
    )


def complex_edges(result: ManifoldSet, robot=None, task=None) -> np.ndarray:
    """The 1-skeleton of the result's complex as pairs of result point indices (E, 2).

    A neighbour graph that follows the manifold across seams and folds (the sweep
    stores none; a k-nearest-neighbour graph of its points falls apart at the folds,
    where the grid leaves gaps of about √step): :func:`smm_pin.self_motion_path`
    uses it when the result carries it as ``arrays["grid_edges"]``.
    """
    cx = result_complex(result, robot, task)
    if cx.point is None or cx.edges.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    e = cx.point[cx.edges]
    return np.sort(e[e[:, 0] != e[:, 1]], axis=1)
