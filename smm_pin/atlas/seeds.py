"""Seeds for continuation: configurations on the manifold to grow atlases from.

- :func:`project_seed`: a given configuration, projected and checked;
- :func:`random_seeds`: Newton projections (damped steps) from uniform random
  starts in the joint box, kept when they converge inside the limits away
  from singularities;
- :func:`sweep_seeds`: for robots a sweep plugin models (dh5), one point per
  cluster of the analytic sweep (:mod:`smm_pin.sweep`, imported only when
  present), largest cluster first.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter, SingularConfiguration
from ..newton import project
from ..tasks import Task
from .chart import tangent_space

__all__ = ["project_seed", "random_seeds", "sweep_seeds"]

#: Newton settings for seeds from far away: damped steps, a larger budget.
SEED_MAX_STEP = 0.5
SEED_MAX_ITER = 100


def project_seed(task: Task, q: ArrayLike, *, tol: float = 1e-12) -> tuple[NDArray, float]:
    """Project a given seed onto the manifold and check it.

    Args:
        task: the task.
        q: seed configuration (n,) [rad / m].
        tol: Newton tolerance.

    Returns:
        The projected seed (n,) and its task error.

    Raises:
        InvalidParameter: wrong shape, Newton failed, or outside the joint limits.
        SingularConfiguration: the Jacobian has rank < m there.
    """
    robot = task.robot
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (robot.nq,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter("seed configuration", list(arr), f"{robot.nq} finite numbers")
    p = project(task, arr, tol=tol, max_iter=SEED_MAX_ITER, max_step=SEED_MAX_STEP)
    if not p.converged:
        raise InvalidParameter(
            "seed configuration",
            [round(float(v), 6) for v in arr],
            f"a configuration Newton can project onto the manifold (error {p.error:.3g})",
        )
    if not robot.within_limits(p.q, tol=0.0):
        raise InvalidParameter(
            "seed configuration", [round(float(v), 6) for v in p.q], "one inside the joint limits"
        )
    ts = tangent_space(task, p.q)
    if ts.singular:
        raise SingularConfiguration(ts.rank, task.dim, "the seed")
    return p.q, p.error


def random_seeds(
    task: Task, count: int, rng: np.random.Generator, *, tol: float = 1e-12
) -> list[tuple[NDArray[np.float64], float]]:
    """Project ``count`` uniform random starts; keep the valid ones.

    Args:
        task: the task.
        count: number of random starts.
        rng: random generator (fixed seed for reproducibility).
        tol: Newton tolerance.

    Returns:
        ``(q, error)`` pairs, on the manifold, inside limits, not singular.
    """
    robot = task.robot
    out = []
    for q0 in robot.random_configurations(int(count), rng):
        p = project(task, q0, tol=tol, max_iter=SEED_MAX_ITER, max_step=SEED_MAX_STEP)
        if not p.converged or not robot.within_limits(p.q, tol=0.0):
            continue
        if tangent_space(task, p.q).singular:
            continue
        out.append((p.q, p.error))
    return out


def sweep_seeds(task: Task, *, n: int = 300) -> tuple[list[tuple[NDArray, float]], int | None]:
    """One seed per component of the analytic sweep, when a plugin models the robot.

    Args:
        task: the task.
        n: sweep resolution (points per redundant joint).

    Returns:
        The seeds (largest component first) and the sweep's component count
        (None when no sweep is available for this robot or task).
    """
    try:
        from .. import sweep as sweep_mod  # the analytic sweep, when installed
    except ImportError:
        return [], None
    try:
        if sweep_mod.find_plugin(task.robot) is None:
            return [], None
        result = sweep_mod.sweep(task, n=n, cluster="grid")
    except Exception:  # a sweep that does not apply to this task just gives no seeds
        return [], None
    seeds = []
    labels = result.labels
    sizes = result.component_sizes
    for label in [lab for _, lab in sorted(zip(sizes, labels, strict=True), reverse=True)]:
        pts = result.component_points(label)
        errs = task.errors(pts[: min(len(pts), 64)])
        seeds.append((pts[int(np.argmin(errs))].copy(), float(errs.min())))
    return seeds, result.n_components
