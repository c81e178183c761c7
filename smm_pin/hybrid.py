"""The hybrid method: a complete method finds every component, the atlas covers each.

As the paper's conclusion suggests, each method does what it is good at:

1. a *finder* that is complete over the joint box — the analytic sweep when a
   plugin models the robot and task, else the cellular automaton at a coarse
   cell — says how many disjoint manifolds there are and gives points on each;
2. one atlas per component (:func:`smm_pin.atlas.all_components` seeded from
   those points, no random starts) covers it uniformly, and the cover is
   checked: finder points farther than σ from every chart seed new charts until
   covered (:mod:`smm_pin.atlas.cover`); singular components are kept, flagged.

When the finder is complete it decides the count (issue 19): one atlas per finder
component (:mod:`smm_pin.atlas.partition`), so charts never merge two components closer
than σ nor split a thin strip into extra components; a component covered by several
chart pieces is named in ``info["finder_decides"]``. Otherwise the atlas components
are matched back to the finder's (:func:`smm_pin.components.matching.match_components`).
Coverage figures and every disagreement are reported in ``info`` (``finder_coverage``,
``disagreements``), never hidden, and ``complete`` is false unless they agree.

With a collision model on the robot (``robot.collisions``) everything stays in
free space: the finder drops colliding configurations (the sweep) or cells
(the CA), only its free points are seeds and points to cover, charts are cut
at collision boundaries (:mod:`smm_pin.atlas.collide`), so a component that a
collision cuts comes out as the pieces on either side; the result records the
clearance and closest pair of every point (the finder's own points need none:
it records only that they were checked free, ``record_clearance=False``).
"""

from __future__ import annotations

import math
import time

from numpy.typing import NDArray

from .atlas.collide import COLLISION_RESOLUTION
from .atlas.cuts import DEFAULT_ALPHA_MIN
from .finder import find_components
from .kinematics.tasks import Task
from .manifold import ManifoldSet
from .validation import check_covered_dimension

__all__ = ["component_seeds", "hybrid"]


def component_seeds(task: Task, found: ManifoldSet, per_component: int = 64) -> list[NDArray]:
    """One seed per component of ``found``: the best-conditioned of a few of its points.

    Args:
        task: the task.
        found: a result with component labels.
        per_component: points examined per component.

    Returns:
        Seeds (n,), in the order of ``found.labels``.
    """
    from .atlas.cover import candidate_seeds

    return [
        candidate_seeds(task, found.component_points(k), per_component)[0][0].copy()
        for k in found.labels
    ]


def hybrid(
    task: Task,
    *,
    finder: str = "auto",
    sweep_n: int | None = None,
    ca_cell: float = 0.1,
    sigma: float = 0.3,
    epsilon: float = 0.1,
    theta: float = math.pi / 6,
    beta: float = 0.8,
    alpha_min: float = DEFAULT_ALPHA_MIN,
    max_charts: int = 100_000,
    progress: bool = False,
    collision_resolution: float = COLLISION_RESOLUTION,
) -> ManifoldSet:
    """Find every component with a complete method, then cover each with an atlas.

    The atlas is checked against the finder (:mod:`smm_pin.atlas.cover`): every
    finder point must lie within σ of a chart of its own component; uncovered
    finder points seed new charts until covered. Coverage figures and every
    remaining disagreement are in ``info``. A singular finder component (J
    rank-deficient everywhere; no chart can be centred on it) is kept as the
    finder's points and flagged in ``info["component_singular"]``.

    Args:
        task: the task.
        finder: ``auto``, ``sweep`` or ``ca`` (see :func:`~smm_pin.finder.find_components`).
        sweep_n: sweep resolution for the finder (None: the plugin's ``finder_n``).
        ca_cell: CA cell side for the finder [rad].
        sigma: atlas chart radius σ [rad] (paper: 0.3).
        epsilon: atlas C1 tolerance ε [rad] (paper: 0.1).
        theta: atlas C2 angle θ [rad] (paper: π/6).
        beta: atlas step reduction β (paper: 0.8).
        alpha_min: atlas step floor α_min (see :mod:`smm_pin.atlas.cuts`).
        max_charts: chart budget over all components.
        progress: progress bar on stderr (finder).
        collision_resolution: with a collision model on the robot, how closely a
            chart cut at a collision boundary is located along the step [rad].

    Returns:
        A :class:`ManifoldSet` with method ``hybrid``: the atlases' chart centres
        (then the points of singular components) and chart data (as the atlas
        method), labelled by component; ``info`` has the finder's name, component
        count and time, the coverage figures, ``complete`` and the disagreements.
    """
    from .atlas import all_components
    from .components.matching import match_components
    from .components.neighbors import coverage_distance

    check_covered_dimension(task, "the hybrid")
    t0 = time.perf_counter()
    found = find_components(task, finder, sweep_n=sweep_n, ca_cell=ca_cell, progress=progress)
    t_found = time.perf_counter() - t0
    atlas = all_components(
        task,
        finder_result=found,
        sigma=sigma,
        epsilon=epsilon,
        theta=theta,
        beta=beta,
        alpha_min=alpha_min,
        max_charts=max_charts,
        collision_resolution=collision_resolution,
    )
    info = dict(atlas.info)
    issues = list(info.pop("disagreements", []))
    distances = []
    if "component_finder_label" in info:
        # one atlas per finder component: the labels correspond by construction
        for j, k in enumerate(info["component_finder_label"]):
            mine, theirs = found.component_points(k), atlas.component_points(j)
            distances.append(float(coverage_distance(mine, theirs, task.robot.periodic).max()))
    elif atlas.points and found.points:
        matches, more = match_components(found, atlas, task.robot.periodic)
        issues += [m for m in more if m not in issues]
        distances = [m.coverage_ab for m in matches]
    info.update(
        {
            "finder_seconds": round(t_found, 6),
            "atlas_seconds": round(time.perf_counter() - t0 - t_found, 6),
            "charts": int(atlas.arrays["chart_centres"].shape[0]),
            "matched": len(distances),
            "finder_match_distance": max(distances, default=None),
            "disagreements": issues,
        }
    )
    info["complete"] = bool(info["complete"] and not issues)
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
            "sweep_n": found.params.get("n") if found.method == "sweep" else sweep_n,
            "ca_cell": ca_cell,
            "sigma": sigma,
            "epsilon": epsilon,
            "theta": theta,
            "beta": beta,
            "alpha_min": alpha_min,
            "max_charts": max_charts,
            "collision_resolution": collision_resolution,
        },
        seconds=seconds,
        max_residual=atlas.max_residual,
        locked_joints=atlas.locked_joints,
        info=info,
        arrays=atlas.arrays,
    )
