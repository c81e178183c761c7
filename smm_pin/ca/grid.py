"""The sparse joint-space grid of the cellular automaton: cells, hashed keys, adjacency.

The joint box ∏ [lower_i, upper_i] is cut into K_i = ⌈(upper_i − lower_i)/h⌉
slabs per coordinate, so every side h_i = (upper_i − lower_i)/K_i ≤ h and a
periodic coordinate (range exactly 2π) wraps with no partial cell. A cell is
an integer vector k ∈ ∏ {0, …, K_i − 1}; it is stored only by its int64 key
Σ k_i · stride_i (mixed radix), never as a dense n-D array.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ..exceptions import InvalidParameter
from ..kinematics.robot import Robot

__all__ = ["CellGrid"]

_MAX_CELLS = 2**62


#: The coarsest useful cell side [rad / m]: with it, a grid still too large means a joint
#: range is at fault, not the cell.
_COARSEST = math.pi


def _check_ranges(robot: Robot, span: NDArray[np.float64]) -> None:
    """Refuse joint ranges too large for any grid (cells of side π would still be ≥ 2^62)."""
    coarse = [max(1.0, float(s) / _COARSEST) for s in span]
    if math.prod(coarse) < 2.0**62:
        return
    j = int(np.argmax(span))
    name = robot.joint_names[j]
    unit = "m" if robot.joint_kinds[j] == "prismatic" else "rad"
    raise InvalidParameter(
        "joint range",
        f"{name} [{robot.lower[j]:.3g}, {robot.upper[j]:.3g}] {unit}",
        "a range a joint-space grid can cover (no cell side makes fewer than 2^62 cells "
        f"of this box): give {name!r} its real limits in the URDF, or lock it (--lock {name})",
    )


class CellGrid:
    """Cells of side ≤ h over a robot's joint box, with wrap-around on periodic joints.

    Args:
        robot: the robot (its ``lower``, ``upper`` and ``periodic``).
        cell: target cell side h [rad for revolute, m for prismatic coordinates],
            a scalar or one value per coordinate (n,).

    Attributes:
        shape: cells per coordinate K (n,), int64.
        side: actual cell sides h_i ≤ h (n,) [rad / m].
        lower: the box's lower corner (n,).
        periodic: mask (n,) of wrapping coordinates.
        strides: key strides (n,), int64.
        diagonal: length of a cell diagonal ‖side‖ [rad].
    """

    def __init__(self, robot: Robot, cell: float | ArrayLike) -> None:
        n = robot.nq
        valid = "a finite number > 0 (or one per joint) [rad / m]"
        if isinstance(cell, (str, bytes, bool)):
            raise InvalidParameter("cell", cell, valid)
        try:
            h = np.broadcast_to(np.asarray(cell, dtype=float), (n,)).copy()
        except (TypeError, ValueError) as err:
            raise InvalidParameter("cell", cell, valid) from err
        if not np.all(np.isfinite(h) & (h > 0)):
            raise InvalidParameter("cell", cell, valid)
        span = robot.upper - robot.lower
        # int64 keys: fewer than 2^62 cells, checked in floats before any integer cast
        # (span / 1e-300 would overflow int64 into a nonsense grid)
        counts = [max(1.0, math.ceil(s / c - 1e-9)) for s, c in zip(span, h, strict=True)]
        if math.prod(counts) >= 2.0**62:
            _check_ranges(robot, span)  # the cause is a joint range no cell side can cover
            h_min = math.prod(float(s) for s in span) ** (1.0 / n) / 2.0 ** (62.0 / n)
            raise InvalidParameter(
                "cell", cell, f"a cell side ≥ {h_min:.3g} [rad] (the grid must have < 2^62 cells)"
            )
        self.shape = np.maximum(1, np.ceil(span / h - 1e-9)).astype(np.int64)
        total = math.prod(int(k) for k in self.shape)
        if total >= _MAX_CELLS:
            raise InvalidParameter(
                "cell", cell, f"large enough for fewer than 2^62 cells (got {total:.3g})"
            )
        self.side = span / self.shape
        self.lower = robot.lower.astype(float).copy()
        self.periodic = robot.periodic.copy()
        self.strides = np.ones(n, dtype=np.int64)
        for i in range(n - 2, -1, -1):
            self.strides[i] = self.strides[i + 1] * self.shape[i + 1]
        self.total = total
        self.diagonal = float(np.linalg.norm(self.side))

    @property
    def n(self) -> int:
        """Number of coordinates."""
        return int(self.shape.size)

    def index(self, q: ArrayLike) -> NDArray[np.int64]:
        """Cell index of configurations q (B, n) → (B, n) (periodic wrap, bounded clip)."""
        q = np.asarray(q, dtype=float)
        k = np.floor((q - self.lower) / self.side).astype(np.int64)
        return np.where(self.periodic, np.mod(k, self.shape), np.clip(k, 0, self.shape - 1))

    def key(self, idx: ArrayLike) -> NDArray[np.int64]:
        """int64 keys of cell indices (B, n) → (B,)."""
        return np.asarray(idx, dtype=np.int64) @ self.strides

    def unkey(self, keys: ArrayLike) -> NDArray[np.int64]:
        """Cell indices (B, n) of int64 keys (B,)."""
        keys = np.asarray(keys, dtype=np.int64)
        return (keys[:, None] // self.strides) % self.shape

    def cell_lower(self, idx: ArrayLike) -> NDArray[np.float64]:
        """Lower corners of cells (B, n) [rad / m] (periodic cells start in [−π, π))."""
        return self.lower + np.asarray(idx) * self.side

    def local(self, q: ArrayLike, idx: ArrayLike) -> NDArray[np.float64]:
        """Configurations q (B, n) written next to their cells idx (B, n).

        Periodic coordinates are shifted by multiples of 2π so that
        ``cell_lower(idx) − side/2 ≤ q < cell_lower(idx) + 3 side/2`` (no wrap jump).
        """
        q = np.array(q, dtype=float)
        centre = self.cell_lower(idx) + 0.5 * self.side
        d = q - centre
        d = np.where(self.periodic, (d + np.pi) % (2 * np.pi) - np.pi, d)
        return centre + d

    def contains(self, q: ArrayLike, idx: ArrayLike, tol: float = 1e-9) -> NDArray[np.bool_]:
        """True where q (B, n) lies in the closed cell idx (B, n), within ``tol``, wrap-aware."""
        q_loc = self.local(q, idx)
        lo = self.cell_lower(idx)
        return np.all((q_loc >= lo - tol) & (q_loc <= lo + self.side + tol), axis=1)

    def shift(
        self, idx: ArrayLike, axis: int, step: int
    ) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        """Neighbour indices along ``axis`` by ``step`` (±1) and a mask of those inside the box."""
        out = np.array(idx, dtype=np.int64, copy=True)
        out[:, axis] += step
        if self.periodic[axis]:
            out[:, axis] %= self.shape[axis]
            inside = np.ones(out.shape[0], dtype=bool)
        else:
            inside = (out[:, axis] >= 0) & (out[:, axis] < self.shape[axis])
        if self.shape[axis] == 1:  # a single slab has no neighbour along this axis
            inside[:] = False
        return out, inside

    def face_links(self, keys: ArrayLike) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Pairs of face-adjacent cells (2n neighbours, wrap-aware), each pair once.

        Args:
            keys: int64 keys of the occupied cells (P,), distinct.

        Returns:
            ``(rows, cols)``: positions in ``keys`` of the two cells of each link, (L,).
        """
        keys = np.asarray(keys, dtype=np.int64)
        p = keys.size
        if p == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        order = np.argsort(keys)
        sorted_keys = keys[order]
        idx = self.unkey(keys)
        rows, cols = [], []
        for axis in range(self.n):
            nb, inside = self.shift(idx, axis, +1)
            nb_keys = self.key(nb)
            pos = np.minimum(np.searchsorted(sorted_keys, nb_keys), p - 1)
            hit = inside & (sorted_keys[pos] == nb_keys)
            rows.append(np.nonzero(hit)[0])
            cols.append(order[pos[hit]])
        return np.concatenate(rows).astype(np.int64), np.concatenate(cols).astype(np.int64)

    @staticmethod
    def size_order(keys: ArrayLike, raw: ArrayLike) -> NDArray[np.int64]:
        """Labels ``raw`` (P,) renumbered: 0 for the largest, then by size, ties by key."""
        keys, raw = np.asarray(keys, dtype=np.int64), np.asarray(raw, dtype=np.int64)
        if raw.size == 0:
            return np.zeros(0, dtype=np.int64)
        sizes = np.bincount(raw)
        first_key = np.full(sizes.size, np.iinfo(np.int64).max)
        np.minimum.at(first_key, raw, keys)
        rank = np.lexsort((first_key, -sizes))
        relabel = np.empty_like(rank)
        relabel[rank] = np.arange(rank.size)
        return relabel[raw].astype(np.int64)

    def face_components(self, keys: ArrayLike) -> NDArray[np.int64]:
        """Components of cells under face adjacency (2n neighbours, wrap-aware).

        Args:
            keys: int64 keys of the occupied cells (P,), distinct.

        Returns:
            A label per cell (P,), 0 for the largest component, then by size
            (ties by smallest key), so labels are reproducible.
        """
        keys = np.asarray(keys, dtype=np.int64)
        if keys.size == 0:
            return np.zeros(0, dtype=np.int64)
        r, c = self.face_links(keys)
        graph = coo_matrix((np.ones(r.size, dtype=np.int8), (r, c)), shape=(keys.size,) * 2)
        return self.size_order(keys, connected_components(graph, directed=False)[1])
