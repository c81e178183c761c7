"""Seeds for continuation: configurations on the manifold to grow atlases from.

- :func:`project_seed`: a given configuration, projected and checked; a
  projection on or at most :data:`LIMIT_CLAMP` past a joint limit is clamped
  onto the limit (and its task error re-checked against :data:`CLAMPED_TOL`);
- :func:`first_good_seed`: the first of several candidate points of one
  component that makes a valid seed (a bad candidate is skipped, never fatal);
- :func:`random_seeds`: Newton projections (damped steps; batched,
  :func:`smm_pin.kinematics.batch_task.newton_project`, for position, pose and axis
  tasks) from uniform random starts in the joint box, kept when they converge
  inside the limits (clamped as above) away from singularities.

With a collision model on the robot (``robot.collisions``), a seed in collision
is rejected like one outside the limits: :func:`project_seed` raises (naming
the closest pair), :func:`first_good_seed` skips it, :func:`random_seeds`
drops it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter, SingularConfiguration, SmmError
from ..kinematics.newton import project
from ..kinematics.tasks import AxisTask, PoseTask, PositionTask, Task
from .chart import tangent_space
from .collide import CollisionGuard

__all__ = [
    "CLAMPED_TOL",
    "LIMIT_CLAMP",
    "clamp_to_limits",
    "first_good_seed",
    "project_seed",
    "random_seeds",
]

#: Newton settings for seeds from far away: damped steps, a larger budget.
SEED_MAX_STEP = 0.5
SEED_MAX_ITER = 100
#: A seed at most this far past a joint limit is clamped onto it [rad / m].
LIMIT_CLAMP = 1e-6
#: Largest task error a clamped seed may keep [m / rad].
CLAMPED_TOL = 1e-9


def clamp_to_limits(robot, q: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Q with its bounded joints clipped to the limits, if none is past by > LIMIT_CLAMP.

    Args:
        robot: the robot (``lower``, ``upper``, ``periodic``).
        q: configuration (n,) [rad / m].

    Returns:
        The clamped configuration (n,), q itself when inside, or None when a
        bounded joint is more than :data:`LIMIT_CLAMP` outside its range.
    """
    bounded = ~robot.periodic
    over = np.maximum(robot.lower - q, q - robot.upper)
    worst = float(over[bounded].max()) if bounded.any() else 0.0
    if worst <= 0.0:
        return q
    if worst > LIMIT_CLAMP:
        return None
    return np.where(bounded, np.clip(q, robot.lower, robot.upper), q)


def _settle(task: Task, q0: NDArray[np.float64], tol: float):
    """Project q0; clamp a result a hair past a limit. Returns (q, error) or a reason."""
    p = project(task, q0, tol=tol, max_iter=SEED_MAX_ITER, max_step=SEED_MAX_STEP)
    if not p.converged:
        return f"Newton did not converge (error {p.error:.3g})"
    return _settled(task, p.q, p.error, tol)


def _settled(task: Task, q_on: NDArray[np.float64], error: float, tol: float):
    """A converged projection q_on, clamped when a hair past a limit: (q, error) or a reason."""
    q = clamp_to_limits(task.robot, q_on)
    if q is None:
        return "outside the joint limits"
    if q is q_on:
        return q_on, error
    err = task.error(q)
    if err > max(CLAMPED_TOL, 10.0 * tol):
        return f"outside the joint limits (clamped onto them, error {err:.3g} > {CLAMPED_TOL:g})"
    return q, err


def project_seed(task: Task, q: ArrayLike, *, tol: float = 1e-12) -> tuple[NDArray, float]:
    """Project a given seed onto the manifold and check it.

    Args:
        task: the task.
        q: seed configuration (n,) [rad / m].
        tol: Newton tolerance.

    Returns:
        The projected seed (n,) and its task error.

    Raises:
        InvalidParameter: wrong shape, Newton failed, more than
            :data:`LIMIT_CLAMP` outside the joint limits, or in collision.
        SingularConfiguration: the Jacobian has rank < m there.
    """
    robot = task.robot
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (robot.nq,) or not np.all(np.isfinite(arr)):
        raise InvalidParameter("seed configuration", list(arr), f"{robot.nq} finite numbers")
    settled = _settle(task, arr, tol)
    if isinstance(settled, str):
        shown = [round(float(v), 6) for v in arr]
        raise InvalidParameter(
            "seed configuration",
            shown,
            f"a configuration Newton projects onto the manifold inside the joint limits "
            f"(within {LIMIT_CLAMP:g}); here: {settled}",
        )
    q_on, err = settled
    ts = tangent_space(task, q_on)
    if ts.singular:
        raise SingularConfiguration(ts.rank, task.dim, "the seed", ts.rtol)
    guard = CollisionGuard(robot)
    if not guard.free(q_on):
        raise InvalidParameter(
            "seed configuration",
            [round(float(v), 6) for v in arr],
            f"a configuration whose projection onto the manifold is collision-free; "
            f"here: {guard.describe(q_on)}",
        )
    return q_on, err


def first_good_seed(
    task: Task, candidates: ArrayLike, *, tol: float = 1e-12, tries: int = 8
) -> tuple[tuple[NDArray[np.float64], float] | None, list[str]]:
    """The first candidate (in the given order) that :func:`project_seed` accepts.

    Args:
        task: the task.
        candidates: configurations of one component (k, n), best first.
        tol: Newton tolerance.
        tries: candidates tried at most.

    Returns:
        ``((q, error), failures)``, or ``(None, failures)`` when none works;
        ``failures`` has one message per rejected candidate.
    """
    failures: list[str] = []
    for q in np.asarray(candidates, dtype=float).reshape(-1, task.robot.nq)[: int(tries)]:
        try:
            return project_seed(task, q, tol=tol), failures
        except SmmError as err:
            failures.append(str(err))
    return None, failures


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
        ``(q, error)`` pairs, on the manifold, inside limits, not singular, and
        collision-free when the robot has a collision model.
    """
    from ..kinematics.batch_task import BatchTask, newton_project

    robot = task.robot
    starts = robot.random_configurations(int(count), rng)
    if type(task) in (PositionTask, PoseTask, AxisTask):  # batched: one block per call
        pr = newton_project(
            BatchTask(task),
            starts,
            tol=tol,
            max_iter=SEED_MAX_ITER,
            max_step=SEED_MAX_STEP,
            clip=False,
        )
        settled_all = [
            _settled(task, pr.q[i], float(pr.error[i]), tol) for i in np.flatnonzero(pr.converged)
        ]
    else:
        settled_all = [_settle(task, q0, tol) for q0 in starts]
    out = []
    for settled in settled_all:
        if isinstance(settled, str) or tangent_space(task, settled[0]).singular:
            continue
        out.append(settled)
    guard = CollisionGuard(robot)
    if guard.active and out:
        free = guard.free_mask(np.array([q for q, _ in out]))
        out = [s for s, ok in zip(out, free, strict=True) if ok]
    return out
