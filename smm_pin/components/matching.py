"""Match components across methods and measure their mutual coverage.

Different methods label the same manifold differently. :func:`match_components`
pairs the components of two results by nearest-neighbour votes (with
wrap-around): each point of one result votes for the component of its nearest
point in the other; components that are each other's majority choice are the
same manifold. What does not pair up is reported as a disagreement, never
dropped.

Coverage of A by B, per matched pair, is the largest wrap-around distance from
a point of A's component to the nearest point of B's (a one-sided Hausdorff
distance, :func:`smm_pin.components.neighbors.coverage_distance`) [rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..manifold import ManifoldSet
from .neighbors import WrappedKDTree, coverage_distance

__all__ = ["ComponentMatch", "MAX_MATCH_POINTS", "match_components"]


@dataclass(frozen=True)
class ComponentMatch:
    """One manifold as seen by two methods.

    Attributes:
        label_a: component label in result A.
        label_b: component label in result B.
        share_ab: fraction of A's points whose nearest B point is in ``label_b``.
        share_ba: fraction of B's points whose nearest A point is in ``label_a``.
        coverage_ab: largest distance from A's points to B's component [rad].
        coverage_ba: largest distance from B's points to A's component [rad].
    """

    label_a: int
    label_b: int
    share_ab: float
    share_ba: float
    coverage_ab: float
    coverage_ba: float


#: Results with more (non-noise) points are subsampled to this many, seeded, for
#: matching and coverage (the N = 6000 sweep has 5.7e7): coverage *by* such a result
#: is then measured against the subsample, so it can only read high, never low.
MAX_MATCH_POINTS = 500_000


def _points(r: ManifoldSet, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Non-noise points and labels of ``r``, subsampled (seed 0) above ``max_points``."""
    keep = np.flatnonzero(r.component >= 0)
    if keep.size > max_points:
        keep = np.sort(np.random.default_rng(0).choice(keep, max_points, replace=False))
    return r.q[keep], r.component[keep]


def _votes(
    src: tuple[np.ndarray, np.ndarray], dst: tuple[np.ndarray, np.ndarray], periodic: np.ndarray
) -> dict[int, tuple[int, float]]:
    """For each component of src: (majority component of dst, its share of the votes)."""
    tree = WrappedKDTree(dst[0], periodic)
    out: dict[int, tuple[int, float]] = {}
    for k in np.unique(src[1]):
        _, idx = tree.query(src[0][src[1] == k])
        votes = np.bincount(dst[1][np.asarray(idx)])
        best = int(np.argmax(votes))
        out[int(k)] = (best, float(votes[best] / votes.sum()))
    return out


def match_components(
    a: ManifoldSet, b: ManifoldSet, periodic: np.ndarray, *, max_points: int = MAX_MATCH_POINTS
) -> tuple[list[ComponentMatch], list[str]]:
    """Pair the components of two results and measure coverage both ways.

    Args:
        a: first result.
        b: second result (same robot and task).
        periodic: the robot's periodic-joint mask, shape (n,).
        max_points: larger results are subsampled to this many points (seeded).

    Returns:
        The matches (sorted by A's label) and human-readable disagreements
        (components of either result that pair with nothing, or pair ambiguously).
    """
    if a.n_components == 0 or b.n_components == 0:
        if a.n_components == b.n_components:
            return [], []
        return [], [f"{a.method}: {a.n_components} components, {b.method}: {b.n_components}"]
    pa, pb = _points(a, max_points), _points(b, max_points)
    ab = _votes(pa, pb, periodic)
    ba = _votes(pb, pa, periodic)
    matches: list[ComponentMatch] = []
    issues: list[str] = []
    for ka, (kb, share) in ab.items():
        back, share_back = ba[kb]
        if back != ka:
            issues.append(
                f"{a.method} component {ka} lies mostly on {b.method} component {kb}, "
                f"which lies mostly on {a.method} component {back}"
            )
            continue
        qa, qb = pa[0][pa[1] == ka], pb[0][pb[1] == kb]
        matches.append(
            ComponentMatch(
                ka,
                kb,
                share,
                share_back,
                float(coverage_distance(qa, qb, periodic).max()),
                float(coverage_distance(qb, qa, periodic).max()),
            )
        )
    matched_b = {m.label_b for m in matches}
    for kb in b.labels:
        if kb not in matched_b:
            issues.append(f"{b.method} component {kb} matches no {a.method} component")
    return matches, issues
