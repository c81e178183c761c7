"""Incremental neighbour search over chart centres, with wrap-around.

An atlas adds charts one by one and asks, for each new chart, which centres
lie within a radius. Rebuilding a k-d tree per chart would cost O(K log K)
each time; :class:`ChartIndex` keeps a :class:`~smm_pin.components.neighbors.WrappedKDTree`
over the older centres and a short buffer of recent ones scanned with NumPy,
and rebuilds the tree when the buffer outgrows a fraction of it (amortised
O(log K) per chart).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..components.neighbors import WrappedKDTree
from ..kinematics.angles import wrap_to_pi, wrapped_delta

__all__ = ["ChartIndex"]


class ChartIndex:
    """Growing set of configurations with radius queries (wrap-around distance).

    Args:
        periodic: mask (n,) of the periodic coordinates.
        capacity: initial storage (grows as needed).
        min_buffer: the buffer is scanned linearly up to this size at least.
    """

    def __init__(self, periodic: ArrayLike, capacity: int = 1024, min_buffer: int = 64) -> None:
        self.periodic = np.asarray(periodic, dtype=bool)
        self._pts = np.empty((max(capacity, 16), self.periodic.size))
        self.n = 0
        self._tree: WrappedKDTree | None = None
        self._in_tree = 0
        self._min_buffer = int(min_buffer)
        self.rebuilds = 0
        self._all_periodic = bool(self.periodic.all())

    @property
    def points(self) -> NDArray[np.float64]:
        """The stored configurations, shape (n, dim)."""
        return self._pts[: self.n]

    def add(self, q: ArrayLike) -> int:
        """Store a configuration; returns its index."""
        if self.n == self._pts.shape[0]:
            self._pts = np.concatenate([self._pts, np.empty_like(self._pts)])
        self._pts[self.n] = q
        self.n += 1
        if self.n - self._in_tree > max(self._min_buffer, self._in_tree // 8):
            self._tree = WrappedKDTree(self._pts[: self.n], self.periodic)
            self._in_tree = self.n
            self.rebuilds += 1
        return self.n - 1

    def within(self, q: ArrayLike, radius: float) -> NDArray[np.intp]:
        """Indices of stored configurations within ``radius`` of q (n,), unsorted."""
        q = np.asarray(q, dtype=float)
        found: list[int] = []
        if self._tree is not None and self._in_tree:
            found = self._tree.query_ball_one(q, radius)
        if self.n > self._in_tree:
            recent = self._pts[self._in_tree : self.n]
            if self._all_periodic:  # no mask indexing
                d = wrap_to_pi(recent - q)
            else:
                d = wrapped_delta(recent, q, self.periodic)
            near = np.flatnonzero(np.einsum("ij,ij->i", d, d) <= radius * radius)
            if near.size:
                near += self._in_tree
                if not found:
                    return near
                found = [*found, *near.tolist()]
        return np.array(found, dtype=np.intp)

    def nearest(self, q: ArrayLike) -> tuple[float, int]:
        """Distance to and index of the nearest stored configuration ((inf, -1) when empty)."""
        q = np.asarray(q, dtype=float)
        best_d, best_i = np.inf, -1
        if self._tree is not None and self._in_tree:
            d, i = self._tree.query(q)
            best_d, best_i = float(d[0]), int(i[0])
        if self.n > self._in_tree:
            d = wrapped_delta(self._pts[self._in_tree : self.n], q, self.periodic)
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            k = int(np.argmin(dist))
            if dist[k] < best_d:
                best_d, best_i = float(dist[k]), k + self._in_tree
        return best_d, best_i
