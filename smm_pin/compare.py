"""Cross-method comparison: match components, measure mutual coverage.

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

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .exceptions import InvalidParameter
from .manifold import ManifoldSet
from .neighbors import WrappedKDTree, coverage_distance

__all__ = ["ComponentMatch", "Comparison", "compare_results", "match_components"]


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


@dataclass
class Comparison:
    """Results of several methods on one task, matched against a reference.

    Attributes:
        results: the results by method name.
        reference: the name of the result the others are matched against.
        matches: per other method, its component matches with the reference.
        disagreements: everything that did not pair up, as sentences.
        seconds: per method, the wall times measured (one per repeat) [s].
    """

    results: dict[str, ManifoldSet]
    reference: str
    matches: dict[str, list[ComponentMatch]]
    disagreements: list[str]
    seconds: dict[str, list[float]] = field(default_factory=dict)

    @property
    def agree(self) -> bool:
        """True when every method has the reference's components, all matched."""
        n_ref = self.results[self.reference].n_components
        return not self.disagreements and all(
            r.n_components == n_ref and len(self.matches.get(name, [])) == n_ref
            for name, r in self.results.items()
            if name != self.reference
        )

    def rows(self) -> list[dict]:
        """One row per method: median time, points, components, coverage, residual."""
        out = []
        for name, r in self.results.items():
            times = self.seconds.get(name) or [r.seconds]
            row = {
                "method": name,
                "median_s": float(np.median(times)),
                "runs": len(times),
                "points": r.points,
                "components": r.n_components,
                "component_sizes": r.component_sizes,
                "max_residual": r.max_residual,
            }
            if name != self.reference:
                ms = self.matches.get(name, [])
                row["matched"] = len(ms)
                row["coverage_of_ref"] = max((m.coverage_ab for m in ms), default=None)
                row["coverage_by_ref"] = max((m.coverage_ba for m in ms), default=None)
            out.append(row)
        return out

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "reference": self.reference,
            "agree": self.agree,
            "rows": self.rows(),
            "matches": {name: [m.__dict__ for m in ms] for name, ms in self.matches.items()},
            "disagreements": list(self.disagreements),
        }


def compare_results(
    results: Mapping[str, ManifoldSet],
    periodic: np.ndarray,
    *,
    reference: str | None = None,
    seconds: Mapping[str, list[float]] | None = None,
) -> Comparison:
    """Match every result against a reference and collect coverage and disagreements.

    Args:
        results: results of one task by method name (at least one).
        periodic: the robot's periodic-joint mask, shape (n,).
        reference: which result the others are matched against (the first when None).
        seconds: per method, wall times of repeated runs [s].

    Returns:
        The :class:`Comparison`.
    """
    if not results:
        raise InvalidParameter("results", {}, "at least one result")
    names = list(results)
    ref = reference or names[0]
    if ref not in results:
        raise InvalidParameter("reference", ref, f"one of {names}")
    matches: dict[str, list[ComponentMatch]] = {}
    issues: list[str] = []
    for name in names:
        if name == ref:
            continue
        ms, bad = match_components(results[ref], results[name], periodic)
        matches[name] = ms
        issues += [f"{ref} vs {name}: {s}" for s in bad]
        if results[name].n_components != results[ref].n_components:
            issues.append(
                f"{ref} has {results[ref].n_components} components, "
                f"{name} has {results[name].n_components}"
            )
    return Comparison(dict(results), ref, matches, issues, dict(seconds or {}))
