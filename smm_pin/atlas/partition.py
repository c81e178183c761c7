"""One atlas per finder component: a complete finder decides the count (issue 19).

When the finder (:func:`smm_pin.finder.find_components`) is complete, its
components are the answer and the atlas only covers them. A single atlas over
all of them can get the count wrong both ways:

- *merge*: two components closer than σ (0.2 rad on the iiwa, σ = 0.3): a chart
  of one becomes the neighbour of a chart of the other (centres within 2σ, normal
  deviation ≤ 2ε), or covers the other's points;
- *split*: a strip thinner than the charts can resolve (the Panda axis strip of
  issue 19, 0.006 rad wide): the charts cut at the limits on either side are
  never neighbours, and the strip comes out as one-chart pieces.

So :func:`cover_by_component` grows **one builder per finder component**, seeded
only from that component's points and checked only against them
(:func:`~smm_pin.atlas.cover.cover_components`): charts of different components
are never neighbours, and never cover each other's points. Each builder also
refuses a chart whose centre lies nearer to another component's finder points
than to its own (``builder.owner``, only for components within 2σ of another; finder
points thinned to one per σ/4 voxel; the step shrinks, and the chart is cut there
with cause ``component``, :mod:`smm_pin.atlas.cuts`), so a chart never reaches
across a narrow gap. A component whose charts form several pieces (a thin strip)
is still one component — the finder's points connect it — and is reported in
``info["finder_decides"]`` (which side is right, and why), not as a disagreement.

``complete`` then needs a complete finder and every finder point covered by a chart
of its own component's atlas (:func:`smm_pin.atlas.all_components`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..components.neighbors import WrappedKDTree
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from .cover import Coverage, cover_components, free_points
from .parameters import COUNTERS

__all__ = ["ADDITIVE", "ComponentAtlases", "THIN_VOXEL", "cover_by_component", "merge_results"]


@dataclass
class ComponentAtlases:
    """What :func:`cover_by_component` built.

    Attributes:
        builders: one builder per covered finder component, in output-label order.
        finder_labels: the finder label of each builder (same order).
        coverage: the combined coverage (singular components, figures, disagreements).
        notes: sentences where the finder decided (components split into pieces).
        pieces: per finder label, the chart-adjacency pieces of its atlas.
        probe: an empty builder (the parameters; the result when nothing was covered).
    """

    builders: list
    finder_labels: list[int]
    coverage: Coverage
    notes: list[str] = field(default_factory=list)
    pieces: dict[int, int] = field(default_factory=dict)
    probe: object = None

    @property
    def truncated(self) -> bool:
        """True when some builder ran out of the chart budget."""
        return any(b.truncated for b in self.builders)


#: Finder points are thinned to one per voxel of this many σ per component before the
#: ownership test (its resolution stays well below the gaps it separates, ≥ σ/2 apart).
THIN_VOXEL = 0.25


def _thin(q: NDArray[np.float64], labels: NDArray[np.int64], side: float, lower) -> NDArray:
    """Rows keeping one point per (label, voxel of ``side`` rad)."""
    idx = np.floor((q - lower) / side).astype(np.int64)
    idx -= idx.min(axis=0)
    # one int64 key per (label, voxel), mixed radix: ~84 voxels per 2π at σ = 0.3, so a
    # 7-joint arm needs ~3e13 per label; past 2^63 keys wrap, and two voxels that share a
    # key keep one point between them (the test loses a little resolution, nothing else)
    key = labels.astype(np.int64)
    for col in idx.T:
        key = key * (int(col.max()) + 1) + col
    _, keep = np.unique(key, return_index=True)
    return np.sort(keep)


def _neighbours(q, labels, periodic, reach: float) -> dict[int, set[int]]:
    """Per label, the other labels with a point within ``reach`` of one of its points."""
    out: dict[int, set[int]] = {int(k): set() for k in np.unique(labels)}
    trees = {k: WrappedKDTree(q[labels == k], periodic) for k in out}
    for k in out:
        for j in out:
            if (
                j > k
                and np.isfinite(trees[j].query(q[labels == k], distance_upper_bound=reach)[0]).any()
            ):
                out[k].add(j)
                out[j].add(k)
    return out


def _owner(tree: WrappedKDTree, labels: NDArray[np.int64], own: int) -> Callable:
    """Predicate: the nearest finder point of q is of component ``own``."""

    def owns(q: NDArray[np.float64]) -> bool:
        return int(labels[tree.nearest_one(np.asarray(q, dtype=float))[1]]) == own

    return owns


def _subset(found: ManifoldSet, rows: NDArray[np.intp], singular: bool, guard) -> ManifoldSet:
    """One finder component (points ``rows``, all collision-free) as a one-component result.

    Its points are recorded free under ``guard``'s model, so they are not checked again.
    """
    info: dict = {"component_singular": [singular], "points_free": True}
    if guard.active:
        info["collisions"] = guard.model.to_dict()
    return ManifoldSet(
        q=found.q[rows],
        component=np.zeros(rows.size, dtype=np.int64),
        method=found.method,
        robot=found.robot,
        task=found.task,
        joint_names=found.joint_names,
        info=info,
    )


def cover_by_component(
    make: Callable[[int], object],
    task: Task,
    found: ManifoldSet,
    *,
    max_charts: int,
    tol: float = 1e-12,
    seeds: dict[int, list] | None = None,
) -> ComponentAtlases:
    """Cover every component of a complete finder's result with its own atlas.

    Args:
        make: ``make(max_charts)`` returns a fresh builder with that chart budget.
        task: the task.
        found: the finder's result (complete).
        max_charts: the chart budget over all components.
        tol: Newton tolerance of the seeds.
        seeds: per finder label, ``(q (n,), residual)`` on the manifold (given seeds),
            grown first in that component's atlas.

    Returns:
        The :class:`ComponentAtlases`. Components entirely in collision get no
        builder (counted in ``finder_points_colliding``).
    """
    probe = make(1)
    free = free_points(probe.guard, found)
    valid = (found.component >= 0) & free
    flags = found.info.get("component_singular")
    periodic = task.robot.periodic
    # the ownership test, only between components that come within 2σ of each other
    rows = np.flatnonzero(valid)
    rows = rows[_thin(found.q[rows], found.component[rows], THIN_VOXEL * probe.sigma,
                      task.robot.lower)]  # fmt: skip
    thin_q, thin_l = found.q[rows], found.component[rows]
    near = _neighbours(thin_q, thin_l, periodic, 2.0 * probe.sigma) if rows.size else {}
    builders, labels, notes = [], [], []
    pieces: dict[int, int] = {}
    singular: dict[int, bool] = {}
    sing_q, sing_l = [], []
    sums: dict[str, float] = {}
    unc_examples, worst, disagreements = [], 0.0, []
    used = 0
    for k in found.labels:
        rows = np.flatnonzero((found.component == k) & free)
        if rows.size == 0:
            singular[k] = False
            continue
        flag = bool(flags[k]) if flags is not None and k < len(flags) else None
        sub = _subset(found, rows, bool(flag), probe.guard)
        if flag is None:
            sub.info.pop("component_singular")
        builder = make(max(max_charts - used, 1))
        if near.get(int(k)):
            mine = np.isin(thin_l, [int(k), *near[int(k)]])
            builder.owner = _owner(WrappedKDTree(thin_q[mine], periodic), thin_l[mine], k)
        for q, err in (seeds or {}).get(k, []):
            if not builder.covers(q):
                builder.add_seed(q, residual=err)
        cov = cover_components(builder, task, sub, tol=tol)
        singular[k] = cov.singular.get(0, False)
        if singular[k]:
            sing_q.append(sub.q)
            sing_l.append(np.full(rows.size, k, dtype=np.int64))
            continue
        used += len(builder.index.points)
        for key, v in cov.info.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                sums[key] = sums.get(key, 0) + v
        worst = max(worst, float(cov.info["max_uncovered_distance"]))
        unc_examples += cov.info["uncovered_examples"]
        for d in cov.disagreements:
            if "not covered by a chart" in d:
                disagreements.append(
                    d.replace("component 0 ", f"component {k} ", 1)
                    + f"; the {found.method} is complete, so these points are on the "
                    "manifold and the atlas's cover is short there"
                )
        if len(builder.index.points):
            builders.append(builder)
            labels.append(int(k))
            p = int(np.unique(builder.chart_labels()).size)
            pieces[int(k)] = p
            if p > 1:
                notes.append(
                    f"{found.method} component {int(k)} is covered by {p} atlas pieces that "
                    "its charts do not connect (a strip or neck thinner than the charts "
                    f"resolve); the {found.method} is complete and its points connect them, "
                    "so it is one component"
                )
        else:
            disagreements.append(
                f"no chart could be seeded on {found.method} component {int(k)} "
                f"({rows.size} points): it is kept uncovered"
            )
    checked = int(sums.get("finder_points_checked", 0))
    covered = int(sums.get("finder_points_covered", 0))
    info = {
        "finder_points_checked": checked,
        "finder_points_covered": covered,
        "finder_coverage": round(covered / checked, 6) if checked else None,
        "coverage_radius": float(probe.sigma),
        "max_uncovered_distance": worst,
        "uncovered_examples": unc_examples[:5],
        "finder_points_colliding": int(np.count_nonzero(~free & (found.component >= 0))),
        "one_atlas_per_component": True,
        "atlas_pieces": {str(k): v for k, v in pieces.items()},
    }
    for key in ("seeds_from_finder", "seeds_from_uncovered", "seed_failures"):
        info[key] = int(sums.get(key, 0))
    info["finder_points_singular"] = int(sums.get("finder_points_singular", 0))
    info["reseed_rounds"] = int(sums.get("reseed_rounds", 0))
    n = task.robot.nq
    coverage = Coverage(
        singular=singular,
        singular_points=np.concatenate(sing_q) if sing_q else np.zeros((0, n)),
        singular_labels=np.concatenate(sing_l) if sing_l else np.zeros(0, dtype=np.int64),
        info=info,
        disagreements=disagreements,
    )
    return ComponentAtlases(builders, labels, coverage, notes, pieces, probe)


#: Builder ``info`` numbers that add up over the per-component builders (the others, like
#: ``dimension`` and ``collision_resolution``, are parameters: the first builder's is kept).
ADDITIVE = frozenset(
    {
        *COUNTERS,
        "charts",
        "seeds_grown",
        "edges",
        "boundary_charts",
        "unbounded_charts",
        "closed_curves",
        "open_curves",
        "index_rebuilds",
        "collision_checks",
    }
)


def _merge_info(infos: list[dict]) -> dict:
    """Per-builder ``info`` dicts merged: counts add, flags all, lists join, first otherwise."""
    out: dict = {}
    for info in infos:
        for key, v in info.items():
            if key not in out:
                out[key] = list(v) if isinstance(v, list) else dict(v) if isinstance(v, dict) else v
            elif isinstance(v, bool):
                out[key] = bool(out[key]) and v
            elif isinstance(v, (int, float)) and (
                key in ADDITIVE or key.startswith(("cuts_at_", "seconds_"))
            ):
                out[key] += v
            elif isinstance(v, list):
                out[key] += v
            elif isinstance(v, dict):
                for a, b in v.items():
                    out[key][a] = out[key].get(a, 0) + b if isinstance(b, int) else b
    return out


def merge_results(atlases: ComponentAtlases, task: Task) -> ManifoldSet:
    """The builders' results as one :class:`ManifoldSet`, labelled 0, 1, … by size.

    Labels follow the rule of every result (:mod:`smm_pin.components.labels`): the
    component with the most charts is 0, ties in builder order. ``atlases.builders``
    and ``atlases.finder_labels`` are put in that order too, so label j of the result
    is still finder component ``atlases.finder_labels[j]``. Chart arrays are
    concatenated (edge and vertex indices shifted); ``info`` sums the builders'
    counters (:func:`_merge_info`).
    """
    parts = [b.result(params={}, seconds=0.0, extra_info={}) for b in atlases.builders]
    order = sorted(range(len(parts)), key=lambda i: -parts[i].arrays["chart_centres"].shape[0])
    parts = [parts[i] for i in order]
    atlases.builders = [atlases.builders[i] for i in order]
    atlases.finder_labels = [atlases.finder_labels[i] for i in order]
    n = task.robot.nq
    if not parts:
        return atlases.probe.result(params={}, seconds=0.0, extra_info={})
    arrays: dict[str, list] = {}
    charts = verts = 0
    for label, r in enumerate(parts):
        a = r.arrays
        k = a["chart_centres"].shape[0]
        for key, v in a.items():
            if key == "chart_vertex_offsets":
                v = (v[1:] if arrays.get(key) else v) + verts
            elif key == "chart_edges":
                v = v + charts
            elif key == "chart_component":
                v = np.full(k, label, dtype=np.int64)
            arrays.setdefault(key, []).append(v)
        charts += k
        verts += a["chart_vertices"].shape[0]
    merged = {key: np.concatenate(v) for key, v in arrays.items()}
    info = _merge_info([r.info for r in parts])
    q = merged["chart_centres"].reshape(-1, n)
    first = parts[0]
    return ManifoldSet(
        q=q,
        component=merged["chart_component"],
        method="atlas",
        robot=first.robot,
        task=first.task,
        joint_names=first.joint_names,
        params={},
        seconds=0.0,
        max_residual=max(r.max_residual for r in parts),
        locked_joints=first.locked_joints,
        info=info,
        arrays=merged,
    )
