"""Match components across methods and measure their mutual coverage.

Different methods label the same manifold differently. :func:`match_components`
pairs the components of two results by nearest-neighbour votes (with
wrap-around): each point of one result votes for the component of its nearest
point in the other; components that are each other's majority choice are the
same manifold. What does not pair up is reported as a disagreement, never
dropped.

Coverage of A by B, per matched pair, is the largest wrap-around distance from
a point of A's component to the nearest point of B's (a one-sided Hausdorff
distance, :func:`smm_pin.neighbors.coverage_distance`) [rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .manifold import ManifoldSet
from .neighbors import WrappedKDTree, coverage_distance

__all__ = ["ComponentMatch", "match_components"]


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


def _votes(
    src: ManifoldSet, dst: ManifoldSet, periodic: np.ndarray
) -> dict[int, tuple[int, float]]:
    """For each component of src: (majority component of dst, its share of the votes)."""
    keep = dst.component >= 0
    tree = WrappedKDTree(dst.q[keep], periodic)
    dst_labels = dst.component[keep]
    out: dict[int, tuple[int, float]] = {}
    for k in src.labels:
        _, idx = tree.query(src.q[src.component == k])
        votes = np.bincount(dst_labels[np.asarray(idx)])
        best = int(np.argmax(votes))
        out[k] = (best, float(votes[best] / votes.sum()))
    return out


def match_components(
    a: ManifoldSet, b: ManifoldSet, periodic: np.ndarray
) -> tuple[list[ComponentMatch], list[str]]:
    """Pair the components of two results and measure coverage both ways.

    Args:
        a: first result.
        b: second result (same robot and task).
        periodic: the robot's periodic-joint mask, shape (n,).

    Returns:
        The matches (sorted by A's label) and human-readable disagreements
        (components of either result that pair with nothing, or pair ambiguously).
    """
    if a.n_components == 0 or b.n_components == 0:
        if a.n_components == b.n_components:
            return [], []
        return [], [f"{a.method}: {a.n_components} components, {b.method}: {b.n_components}"]
    ab = _votes(a, b, periodic)
    ba = _votes(b, a, periodic)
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
        pa, pb = a.component_points(ka), b.component_points(kb)
        matches.append(
            ComponentMatch(
                ka,
                kb,
                share,
                share_back,
                float(coverage_distance(pa, pb, periodic).max()),
                float(coverage_distance(pb, pa, periodic).max()),
            )
        )
    matched_b = {m.label_b for m in matches}
    for kb in b.labels:
        if kb not in matched_b:
            issues.append(f"{b.method} component {kb} matches no {a.method} component")
    return matches, issues
