"""NumPy distance bounds of geometry pairs over a block of configurations.

:class:`PairBounds` brackets the distance of every checked pair,
``lower ≤ distance ≤ upper`` [m], without coal, in three steps of increasing
cost, each on what the previous one left:

1. bounding spheres (centre and radius per geometry, from its bounding capsule):
   a pair whose spheres are apart by more than the clearance is free;
2. bounding capsules (:mod:`smm_pin.collision.bounds`) give ``lower``; inner
   capsules (inside cylinders, boxes, spheres, capsules) give ``upper``;
3. a box fixed in the world (a scene obstacle) against anything: in the box's
   frame, the exact segment–box distance of the other geometry's bounding capsule
   gives ``lower`` (in contact: its separation along the box axes), that of its
   inner capsules ``upper``; a sphere against a cylinder: the exact
   point–cylinder distance.

Sphere, capsule and sphere–cylinder pairs are exact (``lower == upper``). All positions live in
the re-oriented joint frames of
:meth:`~smm_pin.collision.kinematics.JointPlacements.soa`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .bounds import bounding_capsule, segment_box_distance, segment_distance
from .kinematics import JointPlacements

__all__ = ["PairBounds"]


def _separation(a: NDArray, b: NDArray, half: NDArray) -> NDArray[np.float64]:
    """A lower bound (N,) of the segment–box distance, valid in contact (negative) too.

    The largest gap between the projections of segment and box on the box axes
    and on the three axes across the segment (box axis × segment direction).
    """
    gap = np.maximum(np.minimum(a, b) - half, -np.maximum(a, b) - half)  # box axes (3, N)
    best = np.maximum(np.maximum(gap[0], gap[1]), gap[2])
    d = b - a
    for k in range(3):  # n = e_k × d, normalised; the segment projects to one point
        n = np.zeros_like(d)
        n[(k + 1) % 3], n[(k + 2) % 3] = -d[(k + 2) % 3], d[(k + 1) % 3]
        norm = np.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        ok = norm > 1e-12
        n = n / np.where(ok, norm, 1.0)
        reach = np.abs(n[0]) * half[0] + np.abs(n[1]) * half[1] + np.abs(n[2]) * half[2]
        g = np.abs(n[0] * a[0] + n[1] * a[1] + n[2] * a[2]) - reach
        best = np.where(ok, np.maximum(best, g), best)
    return best


def _point_cylinder(a: NDArray, b: NDArray, p: NDArray, radius, length) -> NDArray[np.float64]:
    """Signed distance (N,) of points p to cylinders of axis [a, b], each (3, N) [m].

    ``radius`` and ``length`` = |b − a| [m] are scalars or (N,). Negative inside:
    the largest of the (negative) distances to the side and the caps.
    """
    v = p - 0.5 * (a + b)
    axis = b - a
    z = v[0] * axis[0]
    z += v[1] * axis[1]
    z += v[2] * axis[2]
    z /= length
    v *= v
    rho2 = v[0] + v[1]
    rho2 += v[2]
    rho2 -= z * z
    dr = np.sqrt(np.maximum(rho2, 0.0, out=rho2), out=rho2)
    dr -= radius
    dz = np.abs(z, out=z)
    dz -= 0.5 * length
    inside = np.maximum(dz, dr)
    outside = np.maximum(dz, 0.0)
    outside *= outside
    dr_out = np.maximum(dr, 0.0, out=dr)
    outside += dr_out * dr_out
    return np.where(inside > 0, np.sqrt(outside, out=outside), inside)


def _sampled(a: NDArray, b: NDArray, half: NDArray) -> NDArray[np.float64]:
    """An upper bound (N,) of the segment–box distance: five points of the segment."""
    best = np.full(a.shape[1], np.inf)
    for t in (0.0, 0.25, 0.5, 0.75, 1.0):
        out = np.maximum(np.abs(a + t * (b - a)) - half, 0.0)
        best = np.minimum(best, np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2))
    return best


class PairBounds:
    """Distance brackets of geometry pairs, vectorised over configurations.

    Args:
        objects: the Pinocchio ``GeometryObject`` list.
        pairs: checked pairs, index array (P, 2).
        kinematics: the robot's :class:`JointPlacements`.

    Attributes:
        exact: per pair, True when the bounds are the exact distance (P,).
        joint: parent joint per geometry (G,).
        rot: geometry orientation in its re-oriented joint frame (G, 3, 3).
        pos: geometry origin in its re-oriented joint frame (G, 3) [m].
    """

    def __init__(self, objects: Sequence, pairs: NDArray[np.int64], kinematics: JointPlacements):
        import coal

        self.pairs = pairs
        self.joint = np.array([int(o.parentJoint) for o in objects], dtype=np.int64)
        self._used = np.unique(pairs)  # geometries in a checked pair
        et = np.transpose(kinematics.basis[self.joint], (0, 2, 1))  # E_jᵀ per geometry
        rot = np.array([np.array(o.placement.rotation) for o in objects]).reshape(-1, 3, 3)
        pos = np.array([np.array(o.placement.translation) for o in objects]).reshape(-1, 3)
        self.rot = et @ rot
        self.pos = np.einsum("gij,gj->gi", et, pos)
        caps = [bounding_capsule(o.geometry) for o in objects]
        self._a = self._local([c.a for c in caps])
        self._b = self._local([c.b for c in caps])
        self._in_a = self._local([c.inner[0] if c.inner else c.a for c in caps])
        self._in_b = self._local([c.inner[1] if c.inner else c.b for c in caps])
        thin = [c.thin or c.inner for c in caps]
        self._thin_a = self._local([t[0] if t else c.a for t, c in zip(thin, caps, strict=True)])
        self._thin_b = self._local([t[1] if t else c.b for t, c in zip(thin, caps, strict=True)])
        radius = np.array([c.radius for c in caps], dtype=float)
        in_radius = np.array([c.inner[2] if c.inner else -np.inf for c in caps], dtype=float)
        self._thin_radius = np.array([t[2] if t else -np.inf for t in thin], dtype=float)
        self._centre = (self._a + self._b) / 2
        sphere = np.linalg.norm(self._a - self._b, axis=1) / 2 + radius
        ia, ib = pairs[:, 0], pairs[:, 1]
        self._radius = radius
        self._in_radius = in_radius
        self._pair_radius = radius[ia] + radius[ib]
        self._pair_in_radius = in_radius[ia] + in_radius[ib]  # −inf: no inner capsule
        self._sphere = sphere
        self._pair_sphere = sphere[ia] + sphere[ib]
        exact = np.array([c.exact for c in caps], dtype=bool)
        self._capsules = exact[ia] & exact[ib]  # sphere and capsule pairs
        self._thin_pair = np.array([c.thin is not None for c in caps])[self.pairs].any(axis=1)
        self.exact = self._capsules.copy()
        # world boxes: the pair's box side (0 / 1), or −1
        box = np.array(
            [isinstance(o.geometry, coal.Box) and int(o.parentJoint) == 0 for o in objects]
        )
        self._box_side = np.where(box[ib], 1, np.where(box[ia], 0, -1))
        self._box_side[box[ia] & box[ib]] = -1
        # sphere–cylinder pairs: the cylinder's side (0 / 1), or −1 (exact in NumPy)
        sph = np.array([isinstance(o.geometry, coal.Sphere) for o in objects], dtype=bool)
        cyl = np.array([isinstance(o.geometry, coal.Cylinder) for o in objects], dtype=bool)
        self._cyl_side = np.where(cyl[ib] & sph[ia], 1, np.where(cyl[ia] & sph[ib], 0, -1))
        self.exact = self.exact | (self._cyl_side >= 0)
        # (radius, length) [m] of each geometry's bounding capsule: a cylinder's own
        self._cyl_size = np.array([radius, np.linalg.norm(self._a - self._b, axis=1)])
        self._exact_index = np.flatnonzero(self.exact)
        self._half = np.array(
            [
                np.asarray(o.geometry.halfSide) if b else np.zeros(3)
                for o, b in zip(objects, box, strict=True)
            ]
        ).reshape(-1, 3)

    def _local(self, points: list) -> NDArray[np.float64]:
        """Geometry-frame points (G, 3) → re-oriented joint frame."""
        return np.einsum("gij,gj->gi", self.rot, np.array(points).reshape(-1, 3)) + self.pos

    def points(
        self, cols: NDArray, pos: NDArray, *, inner: bool = True
    ) -> dict[str, NDArray[np.float64]]:
        """World capsule end points of every geometry, each (G, 3, B) [m].

        Keys: ``a``, ``b`` (bounding capsule) and, when ``inner``, ``in_a``, ``in_b``
        (inner capsule) and ``thin_a``, ``thin_b`` (thin capsule).

        Args:
            cols: joint frame columns (J, 3, 3, B) from ``JointPlacements.soa``.
            pos: joint positions (J, 3, B) [m].
            inner: also the inner and thin capsules (only pairs that are not
                :attr:`exact` need them).
        """
        b = cols.shape[-1]
        keys = ("a", "b", "in_a", "in_b", "thin_a", "thin_b") if inner else ("a", "b")
        local = np.stack([getattr(self, f"_{k}") for k in keys], axis=1)  # (G, 6, 3)
        out = np.empty((len(keys), len(self.joint), 3, b))  # rows of unchecked geometries unset
        for g in self._used:  # one small matrix product per geometry
            j = self.joint[g]
            if j == 0:  # fixed in the world (the base, obstacles): the same for the block
                out[:, g] = local[g][:, :, None]
                continue
            out[:, g] = (local[g] @ cols[j].reshape(3, 3 * b)).reshape(len(keys), 3, b)
            out[:, g] += pos[j]
        return dict(zip(keys, out, strict=True))

    def near(
        self, pts: dict[str, NDArray], clearance: float, which: NDArray | None = None
    ) -> tuple[NDArray, NDArray]:
        """(pair, configuration) entries whose bounding spheres are within ``clearance``.

        Against a world box, the other geometry's sphere is tested against the box
        itself (point–box distance), not against the box's loose sphere. Entries
        come grouped by pair (pair-major order).

        Args:
            pts: :meth:`points` of the block.
            clearance: the contact distance [m].
            which: the pairs to test (indices, ascending); None: every pair.
        """
        which = np.arange(len(self.pairs)) if which is None else which
        centre = (pts["a"] + pts["b"]) / 2
        gap = centre[self.pairs[which, 0]] - centre[self.pairs[which, 1]]
        reach = self._pair_sphere[which] + clearance
        close = np.einsum("pib,pib->pb", gap, gap) <= (reach * reach)[:, None]
        for i in np.flatnonzero(self._box_side[which] >= 0):
            k = which[i]
            bx, g = self.pairs[k, self._box_side[k]], self.pairs[k, 1 - self._box_side[k]]
            local = self.rot[bx].T @ (centre[g] - self.pos[bx][:, None])
            out = np.maximum(np.abs(local) - self._half[bx][:, None], 0.0)
            d = np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2)
            close[i] = d <= self._sphere[g] + clearance
        i, row = np.nonzero(close)
        return which[i], row

    def nearest_exact(self, pts: dict[str, NDArray]) -> tuple[NDArray, NDArray]:
        """The closest :attr:`exact` pair at every configuration of the block.

        Args:
            pts: :meth:`points` of the block (``a`` and ``b`` suffice).

        Returns:
            ``(distance, pair)``, each (B,): the smallest signed distance [m] over
            the exact pairs and its pair index (``inf`` and −1 without exact pairs).
        """
        b = pts["a"].shape[-1]
        best, pair = np.full(b, np.inf), np.full(b, -1, dtype=np.int64)
        for k in self._exact_index:
            ga, gb = self.pairs[k]
            if self._cyl_side[k] >= 0:
                cyl, ball = (gb, ga) if self._cyl_side[k] == 1 else (ga, gb)
                d = _point_cylinder(
                    pts["a"][cyl], pts["b"][cyl], pts["a"][ball], *self._cyl_size[:, cyl]
                )
                d -= self._radius[ball]
            else:
                d = segment_distance(pts["a"][ga], pts["b"][ga], pts["a"][gb], pts["b"][gb])
                d -= self._pair_radius[k]
            closer = d < best
            pair[closer] = k
            np.minimum(best, d, out=best)
        return best, pair

    def bracket(
        self,
        pts: dict[str, NDArray],
        pk: NDArray,
        row: NDArray,
        clearance: float | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper distance bounds [m] of pairs ``pk`` at configurations ``row``.

        Args:
            pts: :meth:`points` of the block.
            pk: pair per entry (N,).
            row: configuration per entry (N,).
            clearance: when given, the costlier refinements (world boxes) run only
                where the cheap bounds leave ``clearance`` inside the bracket.
        """
        lower = np.empty(len(pk))
        upper = np.empty(len(pk))
        for kind in (self._cyl_side, self._box_side):
            side = kind[pk]
            sel = np.flatnonzero(side >= 0)
            if len(sel):
                ga, gb = self.pairs[pk[sel], 0], self.pairs[pk[sel], 1]
                one = np.where(side[sel] == 1, gb, ga)
                other = np.where(side[sel] == 1, ga, gb)
                if kind is self._cyl_side:
                    lower[sel], upper[sel] = self._cyl_exact(pts, one, other, row[sel])
                else:
                    lower[sel], upper[sel] = self._box_bracket(pts, one, other, row[sel], clearance)
        rest = np.flatnonzero((self._cyl_side[pk] < 0) & (self._box_side[pk] < 0))
        if len(rest):
            lower[rest], upper[rest] = self._capsule_bracket(pts, pk[rest], row[rest], clearance)
        return lower, upper

    def _capsule_bracket(
        self, pts: dict[str, NDArray], pk: NDArray, row: NDArray, clearance: float | None
    ) -> tuple[NDArray, NDArray]:
        """Bounding capsules below, inner (and, where still open, thin) capsules above.

        A pair near in most configurations of the block is computed for the whole
        block at once (contiguous rows, no gathering), then indexed.
        """
        ga, gb = self.pairs[pk, 0], self.pairs[pk, 1]
        block = pts["a"].shape[-1]

        def seg(first: str, second: str, i: NDArray) -> NDArray:
            out = np.empty(len(i))
            keys = (f"{first}a", f"{first}b", f"{second}a", f"{second}b")
            pairs = pk[i]
            starts = np.flatnonzero(np.r_[True, pairs[1:] != pairs[:-1]])
            for at in np.split(np.arange(len(i)), starts[1:]):
                g1, g2, rows = ga[i[at[0]]], gb[i[at[0]]], row[i[at]]
                if len(at) > block // 4:  # dense: the whole block, then the rows wanted
                    ends = [pts[k][g][:, :] for k, g in zip(keys, (g1, g1, g2, g2), strict=True)]
                    out[at] = segment_distance(*ends)[rows]
                else:
                    ends = [pts[k][g][:, rows] for k, g in zip(keys, (g1, g1, g2, g2), strict=True)]
                    out[at] = segment_distance(*ends)
            return out

        every = np.arange(len(pk))
        lower = seg("", "", every) - self._pair_radius[pk]
        upper = np.where(
            self._capsules[pk], lower, seg("in_", "in_", every) - self._pair_in_radius[pk]
        )
        open_ = upper > lower
        if clearance is not None:
            open_ &= (lower <= clearance) & (upper > clearance)
        thin = np.flatnonzero(self._thin_pair[pk] & open_)
        for first, second in (("thin", "in"), ("in", "thin"), ("thin", "thin")):
            if not len(thin):  # cylinders: a thinner inner capsule reaches nearer their ends
                break
            radii = getattr(self, f"_{first}_radius")[ga[thin]]
            radii = radii + getattr(self, f"_{second}_radius")[gb[thin]]
            d = seg(f"{first}_", f"{second}_", thin) - radii
            upper[thin] = np.minimum(upper[thin], d)
        return lower, upper

    def _cyl_exact(
        self, pts: dict[str, NDArray], cyl: NDArray, ball: NDArray, row: NDArray
    ) -> tuple[NDArray, NDArray]:
        """Exact signed distance of spheres ``ball`` to cylinders ``cyl`` (both bounds)."""
        a, b = pts["a"][cyl, :, row].T, pts["b"][cyl, :, row].T  # the cylinder's axis
        p = pts["a"][ball, :, row].T
        d = _point_cylinder(a, b, p, *self._cyl_size[:, cyl]) - self._radius[ball]
        return d, d

    def _box_bracket(
        self,
        pts: dict[str, NDArray],
        box: NDArray,
        other: NDArray,
        row: NDArray,
        clearance: float | None,
    ) -> tuple[NDArray, NDArray]:
        """Bounds for world boxes ``box`` against geometries ``other``, in the box frame.

        Cheap first: the bounding capsule's separation along six axes (a lower
        bound, valid in contact too) and five points of the inner capsule's segment
        (an upper bound). Where ``clearance`` is still inside the bracket (where the
        bracket is open at all when it is None), the exact segment–box distances of
        the bounding, inner and then thin capsules tighten it.
        """
        lower = np.empty(len(row))
        upper = np.empty(len(row))
        couples = box * len(self.joint) + other
        starts = np.flatnonzero(np.r_[True, couples[1:] != couples[:-1]])  # grouped by pair
        for at in np.split(np.arange(len(couples)), starts[1:]):
            bx, g = divmod(int(couples[at[0]]), len(self.joint))
            rot_t, origin = self.rot[bx].T, self.pos[bx][:, None]
            half = self._half[bx][:, None]
            sub = row[at]

            def in_box(key: str, rows: NDArray, g: int = g) -> NDArray:
                return rot_t @ (pts[key][g][:, rows] - origin)  # noqa: B023 - used at once

            a, b = in_box("a", sub), in_box("b", sub)
            lo = _separation(a, b, half) - self._radius[g]  # valid in contact too
            ia, ib = in_box("in_a", sub), in_box("in_b", sub)
            up = _sampled(ia, ib, half) - self._in_radius[g]
            i = np.arange(len(sub)) if clearance is None else np.flatnonzero(lo <= clearance)
            i = i[up[i] > lo[i]] if clearance is None else i[up[i] > clearance]
            if len(i):  # exact segment–box distances where the cheap bounds leave it open
                d = segment_box_distance(a[:, i], b[:, i], half)
                lo[i] = np.maximum(lo[i], np.where(d > 0, d - self._radius[g], -np.inf))
                d = segment_box_distance(ia[:, i], ib[:, i], half) - self._in_radius[g]
                up[i] = np.minimum(up[i], d)
                i = (
                    i[up[i] > lo[i]]
                    if clearance is None
                    else i[(lo[i] <= clearance) & (up[i] > clearance)]
                )
            if len(i) and self._thin_radius[g] > -np.inf:
                d = segment_box_distance(in_box("thin_a", sub[i]), in_box("thin_b", sub[i]), half)
                up[i] = np.minimum(up[i], d - self._thin_radius[g])
            lower[at], upper[at] = lo, up
        return lower, upper

    def transforms(
        self, cols: NDArray, pos: NDArray, g: NDArray, row: NDArray
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World rotations (N, 3, 3) and positions (N, 3) [m] of geometries ``g`` at ``row``."""
        j = self.joint[g]
        frame = np.transpose(cols[j, :, :, row], (0, 2, 1))  # (N, 3 coordinates, 3 columns)
        rot = frame @ self.rot[g]
        p = np.einsum("nij,nj->ni", frame, self.pos[g]) + pos[j, :, row]
        return rot, p
