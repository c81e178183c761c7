"""Neighbour search in joint space with wrap-around.

:class:`WrappedKDTree` is a SciPy ``cKDTree`` on the product of circles
(periodic joints) and lines (bounded joints): periodic coordinates are shifted
to [0, 2π) and given a box size of 2π, bounded ones an unbounded box, so every
query measures the same distance as :func:`smm_pin.kinematics.angles.wrapped_distance`.
Every method uses it: atlas chart look-ups, clustering, path graphs, coverage.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..kinematics.angles import TWO_PI

__all__ = ["WrappedKDTree", "coverage_distance"]


class WrappedKDTree:
    """k-d tree over configurations, distances wrapping on periodic coordinates.

    Args:
        points: configurations, shape (P, n) [rad / m].
        periodic: mask of shape (n,), True for coordinates on the circle.
        leafsize: passed to ``cKDTree``.

    Attributes:
        tree: the underlying ``scipy.spatial.cKDTree``.
        n: number of points P.
    """

    def __init__(self, points: ArrayLike, periodic: ArrayLike, leafsize: int = 16) -> None:
        self.periodic = np.asarray(periodic, dtype=bool)
        pts = self._map(points)
        bounded = ~self.periodic
        # cKDTree needs coordinates in [0, box) on every axis. Bounded coordinates are
        # shifted by a margin M so queries up to M outside the data range stay exact;
        # a box of twice the covered width means the tree's wrapping never shortens them.
        lo = pts[:, bounded].min(axis=0) if pts.shape[0] else np.zeros(bounded.sum())
        hi = pts[:, bounded].max(axis=0) if pts.shape[0] else np.zeros(bounded.sum())
        span = hi - lo + 1.0
        margin = 10.0 * span
        self._offset = np.zeros(self.periodic.size)
        self._offset[bounded] = margin - lo
        self._box = np.full(self.periodic.size, TWO_PI)
        self._box[bounded] = 2.0 * (span + 2.0 * margin)
        self._valid = np.zeros(self.periodic.size)
        self._valid[bounded] = span + 2.0 * margin
        self.tree = cKDTree(pts + self._offset, leafsize=leafsize, boxsize=self._box)
        self.n = int(pts.shape[0])
        self._all_periodic = bool(self.periodic.all())
        self._none_periodic = not bool(self.periodic.any())

    def _map(self, q: ArrayLike) -> NDArray[np.float64]:
        q = np.array(q, dtype=float, ndmin=2)
        q[:, self.periodic] = np.mod(q[:, self.periodic], TWO_PI)
        # float rounding can give exactly 2π; cKDTree wants [0, box)
        q[:, self.periodic] = np.where(q[:, self.periodic] >= TWO_PI, 0.0, q[:, self.periodic])
        return q

    def _queries(self, q: ArrayLike) -> NDArray[np.float64]:
        pts = self._map(q) + self._offset
        bounded = ~self.periodic
        # farther than the margin outside the data range: clipped (distances stay large)
        pts[:, bounded] = np.clip(pts[:, bounded], 0.0, self._valid[bounded])
        return pts

    def query(
        self, q: ArrayLike, k: int = 1, distance_upper_bound: float = np.inf
    ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """Nearest ``k`` points to each row of ``q`` (m, n): distances and indices.

        Shapes follow ``cKDTree.query``: (m,) for k = 1, (m, k) otherwise;
        missing neighbours have distance inf and index ``n``.
        """
        return self.tree.query(self._queries(q), k=k, distance_upper_bound=distance_upper_bound)

    def query_ball_point(self, q: ArrayLike, r: float) -> list[list[int]]:
        """Indices of the points within ``r`` of each row of ``q`` (m, n)."""
        return list(self.tree.query_ball_point(self._queries(q), r))

    def query_ball_one(self, q: NDArray[np.float64], r: float) -> list[int]:
        """Indices of the points within ``r`` of one configuration q (n,).

        :meth:`query_ball_point` for a single query, with the same coordinates sent
        to the tree but without the general mapping's per-call overhead (the hot
        path of growing an atlas: one query per chart).
        """
        if self._none_periodic:
            x = np.clip(q + self._offset, 0.0, self._valid)
        elif self._all_periodic:
            x = np.mod(q, TWO_PI)
            if x.max() >= TWO_PI:  # float rounding: cKDTree wants [0, 2π)
                x[x >= TWO_PI] = 0.0
        else:
            x = self._queries(q)[0]
        return self.tree.query_ball_point(x, r)

    def nearest_one(self, q: NDArray[np.float64]) -> tuple[float, int]:
        """Distance and index of the point nearest one configuration q (n,).

        :meth:`query` for a single query without the general mapping's per-call
        overhead (as :meth:`query_ball_one`).
        """
        if self._none_periodic:
            x = np.clip(q + self._offset, 0.0, self._valid)
        elif self._all_periodic:
            x = np.mod(q, TWO_PI)
            if x.max() >= TWO_PI:
                x[x >= TWO_PI] = 0.0
        else:
            x = self._queries(q)[0]
        d, i = self.tree.query(x)
        return float(d), int(i)

    def query_pairs(self, r: float) -> NDArray[np.intp]:
        """All index pairs (i < j) closer than ``r``, shape (K, 2)."""
        return self.tree.query_pairs(r, output_type="ndarray")


def coverage_distance(
    reference: ArrayLike, points: ArrayLike, periodic: ArrayLike
) -> NDArray[np.float64]:
    """Distance from each reference configuration to the nearest of ``points``.

    The coverage figure of smm_pin: ``coverage_distance(a, b).max()`` is the
    largest wrap-around distance from set a to set b (a one-sided Hausdorff
    distance) [rad].

    Args:
        reference: configurations to be covered, shape (R, n).
        points: the covering set, shape (P, n), P ≥ 1.
        periodic: mask of shape (n,).

    Returns:
        Distances, shape (R,).
    """
    tree = WrappedKDTree(points, periodic)
    d, _ = tree.query(reference)
    return np.asarray(d, dtype=float)
