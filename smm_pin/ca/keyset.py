"""A vectorised hash map from int64 cell keys to int64 values (open addressing).

The automaton asks "which of these 10⁴ neighbour keys are occupied?" thousands
of times; a Python ``dict`` answers one key per interpreter step. This table
answers a whole NumPy array of keys per call: Fibonacci hashing, linear probing,
every probe round vectorised over the keys still pending, load factor ≤ ½
(so a few rounds suffice), doubling when full.

:class:`OccupiedCells` stores the automaton's occupied cells on top of it: their keys,
representatives and indices in growable arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .grid import CellGrid

__all__ = ["KeyMap", "OccupiedCells"]

_EMPTY = np.int64(-1)  # cell keys are ≥ 0
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


class KeyMap:
    """Hash map int64 key (≥ 0) → int64 value, with vectorised lookup and insert.

    Args:
        capacity: initial number of slots (rounded up to a power of two).

    Attributes:
        size: number of keys stored.
    """

    def __init__(self, capacity: int = 1 << 16) -> None:
        bits = max(4, int(np.ceil(np.log2(max(capacity, 16)))))
        self._alloc(bits)
        self.size = 0

    def _alloc(self, bits: int) -> None:
        self._bits = bits
        self._mask = np.int64((1 << bits) - 1)
        self._keys = np.full(1 << bits, _EMPTY, dtype=np.int64)
        self._vals = np.zeros(1 << bits, dtype=np.int64)

    def __len__(self) -> int:
        return self.size

    def _slots(self, keys: NDArray[np.int64]) -> NDArray[np.int64]:
        h = keys.astype(np.uint64) * _GOLDEN
        return (h >> np.uint64(64 - self._bits)).astype(np.int64)

    def get(self, keys: ArrayLike) -> NDArray[np.int64]:
        """Values of ``keys`` (B,), −1 where a key is absent."""
        keys = np.asarray(keys, dtype=np.int64)
        out = np.full(keys.shape, -1, dtype=np.int64)
        slot = self._slots(keys)
        pending = np.arange(keys.size)
        while pending.size:
            s = slot[pending]
            t = self._keys[s]
            hit = t == keys[pending]
            out[pending[hit]] = self._vals[s[hit]]
            go_on = ~hit & (t != _EMPTY)
            pending = pending[go_on]
            slot[pending] = (s[go_on] + 1) & self._mask
        return out

    def contains(self, keys: ArrayLike) -> NDArray[np.bool_]:
        """Which ``keys`` (B,) are stored."""
        return self.get(keys) >= 0

    def add(self, keys: ArrayLike, values: ArrayLike | None = None) -> NDArray[np.bool_]:
        """Insert keys (B,) with values (B,) (default 0) where absent.

        Keys already stored keep their value; among repeated keys in ``keys``
        the first occurrence wins.

        Returns:
            A mask (B,), True for the entries that were inserted.
        """
        keys = np.asarray(keys, dtype=np.int64)
        vals = np.zeros(keys.size, np.int64) if values is None else np.asarray(values, np.int64)
        inserted = np.zeros(keys.size, dtype=bool)
        if keys.size == 0:
            return inserted
        # the keys not stored yet (one probe pass), then the first occurrence of each:
        # sorting only those is much cheaper when most keys are already stored
        absent = np.flatnonzero(self.get(keys) < 0)
        if absent.size == 0:
            return inserted
        _, first = np.unique(keys[absent], return_index=True)
        first = absent[first]
        if 2 * (self.size + first.size) > self._keys.size:
            self._grow(self.size + first.size)
        slot = self._slots(keys[first])
        pending = np.arange(first.size)
        while pending.size:
            s = slot[pending]
            k = keys[first[pending]]
            t = self._keys[s]
            found = t == k
            empty = t == _EMPTY
            self._keys[s[empty]] = k[empty]  # several keys may race for a slot: one wins
            won = empty & (self._keys[s] == k)
            self._vals[s[won]] = vals[first[pending[won]]]
            inserted[first[pending[won]]] = True
            go_on = ~(found | won)
            pending = pending[go_on]
            slot[pending] = (s[go_on] + 1) & self._mask
        self.size += int(inserted.sum())
        return inserted

    def _grow(self, need: int) -> None:
        used = self._keys != _EMPTY
        old_keys, old_vals = self._keys[used], self._vals[used]
        bits = self._bits
        while (1 << bits) < 2 * need:
            bits += 1
        self._alloc(bits + 1)
        self.size = 0
        self.add(old_keys, old_vals)


class OccupiedCells:
    """Occupied cells of a grid: a key set, representatives and indices in growable arrays.

    Args:
        grid: the :class:`~smm_pin.ca.grid.CellGrid`.
    """

    def __init__(self, grid: CellGrid) -> None:
        self.grid = grid
        self.keys = KeyMap()
        self.q = np.empty((4096, grid.n))
        self.idx = np.empty((4096, grid.n), dtype=np.int64)
        self.size = 0

    def add(self, idx: NDArray[np.int64], q: NDArray[np.float64]) -> NDArray[np.intp]:
        """Occupy the cells ``idx`` (B, n) with representatives q (B, n); returns new rows."""
        fresh = np.nonzero(self.keys.add(self.grid.key(idx)))[0]
        start, stop = self.size, self.size + fresh.size
        while stop > self.q.shape[0]:
            self.q = np.concatenate([self.q, np.empty_like(self.q)])
            self.idx = np.concatenate([self.idx, np.empty_like(self.idx)])
        self.q[start:stop] = q[fresh]
        self.idx[start:stop] = idx[fresh]
        self.size = stop
        return np.arange(start, stop)
