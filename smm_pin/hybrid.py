"""The hybrid method: a complete method finds every component, the atlas covers each.

As the paper's conclusion suggests, each method does what it is good at:

1. a *finder* that is complete over the joint box — the analytic sweep when a
   plugin models the robot and task, else the cellular automaton at a coarse
   cell — says how many disjoint manifolds there are and gives a point on each;
2. one atlas per component (:func:`smm_pin.atlas.all_components` seeded with
   those points, no random starts) covers it uniformly.

The atlas components are matched back to the finder's
(:func:`smm_pin.matching.match_components`) and every disagreement is reported
in ``info["disagreements"]``, not hidden.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from .exceptions import InvalidParameter
from .manifold import ManifoldSet
from .tasks import Task

__all__ = ["FINDERS", "component_seeds", "find_components", "hybrid", "sweep_applies"]

#: Finder names accepted by :func:`find_components`.
FINDERS = ("auto", "sweep", "ca")


def sweep_applies(task: Task) -> bool:
    """True when a sweep plugin models the task's robot, frame and task kind."""
    from .sweep import find_plugin

    plugin = find_plugin(task.robot, task.frame)
    return plugin is not None and task.kind in plugin.task_kinds


def find_components(
    task: Task,
    finder: str = "auto",
    *,
    sweep_n: int = 300,
    ca_cell: float = 0.1,
    progress: bool = False,
) -> ManifoldSet:
    """Every component of the task's manifold, by a complete method.

    Args:
        task: the task.
        finder: ``sweep``, ``ca``, or ``auto`` (the sweep when it applies, else CA).
        sweep_n: sweep grid points per swept joint.
        ca_cell: cellular-automaton cell side [rad].
        progress: progress bar on stderr.

    Returns:
        The finder's result.
    """
    if finder not in FINDERS:
        raise InvalidParameter("finder", finder, f"one of {', '.join(FINDERS)}")
    if finder == "auto":
        finder = "sweep" if sweep_applies(task) else "ca"
    if finder == "sweep":
        from .sweep import sweep

        return sweep(task, n=sweep_n, cluster="grid", progress=progress)
    from .ca import cellular_automata

    return cellular_automata(task, cell=ca_cell, progress=progress)


def component_seeds(task: Task, found: ManifoldSet, per_component: int = 64) -> list[NDArray]:
    """One seed per component of ``found``: the best-conditioned of a few of its points.

    Args:
        task: the task.
        found: a result with component labels.
        per_component: points examined per component.

    Returns:
        Seeds (n,), in the order of ``found.labels``.
    """
    seeds = []
    for k in found.labels:
        pts = found.component_points(k)
        pick = pts[np.linspace(0, len(pts) - 1, min(per_component, len(pts))).astype(int)]
        # the largest smallest-singular-value: far from singular, a safe chart centre
        sv = [np.linalg.svd(task.jacobian(q), compute_uv=False)[-1] for q in pick]
        seeds.append(pick[int(np.argmax(sv))].copy())
    return seeds


def hybrid(
    task: Task,
    *,
    finder: str = "auto",
    sweep_n: int = 300,
    ca_cell: float = 0.1,
    sigma: float = 0.3,
    epsilon: float = 0.1,
    theta: float = math.pi / 6,
    beta: float = 0.8,
    alpha_min: float = 0.1,
    max_charts: int = 100_000,
    progress: bool = False,
) -> ManifoldSet:
    """Find every component with a complete method, then cover each with an atlas.

    Args:
        task: the task.
        finder: ``auto``, ``sweep`` or ``ca`` (see :func:`find_components`).
        sweep_n: sweep resolution for the finder.
        ca_cell: CA cell side for the finder [rad].
        sigma: atlas chart radius σ [rad] (paper: 0.3).
        epsilon: atlas C1 tolerance ε [rad] (paper: 0.1).
        theta: atlas C2 angle θ [rad] (paper: π/6).
        beta: atlas step reduction β (paper: 0.8).
        alpha_min: atlas smallest step fraction before a boundary.
        max_charts: chart budget over all components.
        progress: progress bar on stderr (finder).

    Returns:
        A :class:`ManifoldSet` with method ``hybrid``: the atlases' chart centres
        and chart data (as the atlas method), labelled by component; ``info`` has
        the finder's name, component count and time, and the disagreements.
    """
    from .atlas import all_components
    from .matching import match_components

    t0 = time.perf_counter()
    found = find_components(task, finder, sweep_n=sweep_n, ca_cell=ca_cell, progress=progress)
    t_found = time.perf_counter() - t0
    seeds = component_seeds(task, found)
    atlas = all_components(
        task,
        seeds=seeds,
        starts=0,
        use_sweep=False,
        sigma=sigma,
        epsilon=epsilon,
        theta=theta,
        beta=beta,
        alpha_min=alpha_min,
        max_charts=max_charts,
    )
    matches, issues = match_components(found, atlas, task.robot.periodic)
    if atlas.n_components != found.n_components:
        issues.append(
            f"{found.method} found {found.n_components} components, the atlases "
            f"{atlas.n_components}"
        )
    seconds = time.perf_counter() - t0
    return ManifoldSet(
        q=atlas.q,
        component=atlas.component,
        method="hybrid",
        robot=atlas.robot,
        task=atlas.task,
        joint_names=atlas.joint_names,
        params={
            "finder": found.method,
            "sweep_n": sweep_n,
            "ca_cell": ca_cell,
            "sigma": sigma,
            "epsilon": epsilon,
            "theta": theta,
            "beta": beta,
            "alpha_min": alpha_min,
            "max_charts": max_charts,
        },
        seconds=seconds,
        max_residual=atlas.max_residual,
        locked_joints=atlas.locked_joints,
        info={
            "finder_components": found.n_components,
            "finder_points": found.points,
            "finder_seconds": round(t_found, 6),
            "atlas_seconds": round(seconds - t_found, 6),
            "charts": atlas.points,
            "matched": len(matches),
            "finder_coverage": max((m.coverage_ab for m in matches), default=None),
            "disagreements": issues,
        },
        arrays=atlas.arrays,
    )
