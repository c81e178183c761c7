"""The exact check: coal on the (pair, configuration) entries the NumPy bounds leave open.

:class:`CoalPairs` builds each open entry's coal transforms from the batched joint
frames (obstacles, fixed in the world, get theirs once) and calls coal (installed
with ``pin``) pair by pair, closest bound first. One rule decides both queries:
a pair is in contact when coal's distance is ≤ the clearance, so ``is_free`` and
``distance`` agree (coal's collision query, with contacts off, misses shallow
cylinder overlaps, and with a margin reports contact up to ~1e-6 m apart):

- :meth:`CoalPairs.mark_collisions`: coal's distance ≤ clearance; on mesh pairs
  coal's collision test (default request, exact triangles, stops early) first
  screens with the clearance plus :data:`SCREEN_MARGIN`, and only the pairs it
  finds that close ask for the distance;
- :meth:`CoalPairs.nearest`: coal's distance, skipping pairs whose lower bound
  cannot beat the best distance found so far.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .prune import PairBounds

__all__ = ["CoalPairs", "SCREEN_MARGIN"]

#: Added to the clearance [m] for coal's collision test on mesh pairs, which then
#: only screens: a mesh pair it finds within ``clearance + SCREEN_MARGIN`` is decided
#: by coal's distance (coal's collision test reports contact up to ~1e-6 m apart).
SCREEN_MARGIN = 1e-5


class CoalPairs:
    """Coal calls on geometry pairs at given configurations.

    Args:
        objects: the Pinocchio ``GeometryObject`` list.
        pairs: checked pairs, index array (P, 2).
        bounds: the :class:`PairBounds` of the same pairs (geometry frames).
    """

    def __init__(self, objects: Sequence, pairs: NDArray[np.int64], bounds: PairBounds) -> None:
        import coal

        self.pairs = pairs
        self.bounds = bounds
        self.geometry = [o.geometry for o in objects]
        mesh = np.array([type(g).__name__.startswith("BVHModel") for g in self.geometry])
        self.mesh_pair = mesh[pairs].all(axis=1) if len(pairs) else np.zeros(0, dtype=bool)
        self._fixed = {  # obstacles never move: one coal transform each, made once
            g: coal.Transform3s(bounds.rot[g], bounds.pos[g])
            for g in range(len(objects))
            if bounds.joint[g] == 0
        }

    def arguments(
        self, cols: NDArray, pos: NDArray, pk: NDArray, row: NDArray
    ) -> list[tuple[object, object, object, object]]:
        """(geometry a, transform a, geometry b, transform b) of each entry, for coal."""
        import coal

        ends = []
        for side in (0, 1):
            g = self.pairs[pk, side]
            moving = self.bounds.joint[g] != 0
            rot, p = self.bounds.transforms(cols, pos, g[moving], row[moving])
            tf: list[object] = [None] * len(g)
            for i, r_, p_ in zip(np.flatnonzero(moving), rot, p, strict=True):
                tf[i] = coal.Transform3s(r_, p_)
            for i in np.flatnonzero(~moving):
                tf[i] = self._fixed[int(g[i])]
            ends.append((g, tf))
        (ga, ta), (gb, tb) = ends
        return [(self.geometry[ga[i]], ta[i], self.geometry[gb[i]], tb[i]) for i in range(len(pk))]

    def mark_collisions(
        self,
        cols: NDArray,
        pos: NDArray,
        pk: NDArray,
        row: NDArray,
        lower: NDArray,
        free: NDArray[np.bool_],
        clearance: float,
    ) -> None:
        """Set ``free[row] = False`` where an entry's pair is within ``clearance``.

        Args:
            cols: joint frame columns of the block (``JointPlacements.soa``).
            pos: joint positions of the block.
            pk: pair per entry (N,).
            row: configuration (row of the block) per entry (N,).
            lower: lower distance bound per entry (N,) [m]: tried closest first.
            free: the block's free flags (B,), updated in place.
            clearance: the contact distance [m].
        """
        import coal

        request = coal.CollisionRequest()  # the default request: contacts on
        request.security_margin = clearance + SCREEN_MARGIN
        dist_request = coal.DistanceRequest()
        order = np.lexsort((lower, row))
        pk, row = pk[order], row[order]
        for r, k, args in zip(row, pk, self.arguments(cols, pos, pk, row), strict=True):
            if not free[r]:
                continue
            if self.mesh_pair[k]:  # triangles: collide screens (stops early), distance decides
                result = coal.CollisionResult()
                coal.collide(*args, request, result)
                if not result.isCollision():
                    continue
            if coal.distance(*args, dist_request, coal.DistanceResult()) <= clearance:
                free[r] = False

    def nearest(
        self,
        cols: NDArray,
        pos: NDArray,
        kk: NDArray,
        rr: NDArray,
        lower: NDArray,
        best: NDArray[np.float64],
        pair: NDArray[np.int64],
    ) -> None:
        """Lower ``best[rr]`` (and set ``pair``) with coal's distances of entries (kk, rr).

        Args:
            cols: joint frame columns of the block.
            pos: joint positions of the block.
            kk: pair per entry (N,).
            rr: configuration per entry (N,).
            lower: lower bounds (P, B) [m]; an entry is skipped once it cannot win.
            best: smallest distance so far per configuration (B,) [m], updated.
            pair: its pair index per configuration (B,), updated.
        """
        import coal

        order = np.lexsort((lower[kk, rr], rr))
        kk, rr = kk[order], rr[order]
        request = coal.DistanceRequest()
        for k, r, args in zip(kk, rr, self.arguments(cols, pos, kk, rr), strict=True):
            if lower[k, r] >= best[r]:
                continue
            d = coal.distance(*args, request, coal.DistanceResult())
            if d < best[r]:
                best[r], pair[r] = d, k
