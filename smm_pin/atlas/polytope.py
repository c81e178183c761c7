"""Chart domains: the polytope P_c of each chart, in its tangent coordinates.

Every chart of an atlas owns a convex domain in R^r (r = manifold dimension),
initially the cube [−σ, σ]^r enclosing the ball of radius σ, and cut by
half-spaces ``a·x ≤ b`` as neighbouring charts appear (paper eq. 22 read as
an inequality: 2 xᵀ r_i ≤ ‖r_i‖²) or as the chart meets a boundary.

- :class:`Interval` for r = 1 (two end points);
- :class:`Polygon` for r = 2: exact convex clipping (Sutherland–Hodgman on a
  convex polygon, counter-clockwise vertices, plain Python floats: a polygon
  has a handful of vertices and NumPy's per-call overhead would dominate);
- :class:`Polytope` for any r ≥ 2: vertices with the set of facets each lies
  on (Jaillet & Porta's representation); a cut keeps the vertices inside,
  drops the others and adds one vertex per cut edge (two vertices sharing
  r − 1 facets).

The chart is *bounded* when every vertex lies inside the ball of radius σ
(:meth:`ChartDomain.outside_vertex` returns None).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter

__all__ = ["ChartDomain", "Interval", "Polygon", "Polytope", "make_domain"]

#: Points this far outside a half-space [tangent units] still count as inside.
CLIP_TOL = 1e-12


class ChartDomain(ABC):
    """A convex domain in a chart's tangent coordinates (R^r).

    Attributes:
        dim: the dimension r.
    """

    dim: int

    @abstractmethod
    def clip(self, a: ArrayLike, b: float) -> bool:
        """Intersect with the half-space ``a·x ≤ b`` (b > 0 keeps the origin inside).

        Args:
            a: normal, shape (r,).
            b: offset.

        Returns:
            True when the domain changed.
        """

    @abstractmethod
    def contains(self, x: ArrayLike, tol: float = 1e-9) -> bool:
        """True when the point x (r,) lies in the domain (within ``tol``)."""

    @abstractmethod
    def outside_vertex(self, radius: float) -> NDArray[np.float64] | None:
        """A vertex farther than ``radius`` from the origin, or None (the chart is bounded)."""

    @abstractmethod
    def vertices(self) -> NDArray[np.float64]:
        """The vertices, shape (k, r) (counter-clockwise for a polygon)."""


class Interval(ChartDomain):
    """The domain of a 1-D chart: ``[lo, hi]`` with lo < 0 < hi.

    Args:
        half_width: initial half width σ.
    """

    dim = 1

    def __init__(self, half_width: float) -> None:
        self.lo = -float(half_width)
        self.hi = float(half_width)

    def clip(self, a: ArrayLike, b: float) -> bool:
        """Intersect with ``a x ≤ b``."""
        a0 = float(np.asarray(a, dtype=float).reshape(-1)[0])
        if a0 > 0.0 and b / a0 < self.hi:
            self.hi = b / a0
            return True
        if a0 < 0.0 and b / a0 > self.lo:
            self.lo = b / a0
            return True
        return False

    def contains(self, x: ArrayLike, tol: float = 1e-9) -> bool:
        """True when ``lo − tol ≤ x ≤ hi + tol``."""
        x0 = float(np.asarray(x, dtype=float).reshape(-1)[0])
        return self.lo - tol <= x0 <= self.hi + tol

    def outside_vertex(self, radius: float) -> NDArray[np.float64] | None:
        """An end point beyond ``radius``, or None."""
        if self.hi > radius * (1.0 + 1e-12):
            return np.array([self.hi])
        if -self.lo > radius * (1.0 + 1e-12):
            return np.array([self.lo])
        return None

    def vertices(self) -> NDArray[np.float64]:
        """``[[lo], [hi]]``."""
        return np.array([[self.lo], [self.hi]])


class Polygon(ChartDomain):
    """A convex polygon (r = 2), vertices counter-clockwise, exact clipping.

    Args:
        half_width: the initial square is [−h, h]².
    """

    dim = 2

    def __init__(self, half_width: float) -> None:
        h = float(half_width)
        self._v: list[tuple[float, float]] = [(-h, -h), (h, -h), (h, h), (-h, h)]
        #: largest vertex norm: a cut farther from the origin cannot change the polygon
        self.rmax = math.sqrt(2.0) * h

    def clip(self, a: ArrayLike, b: float) -> bool:
        """Sutherland–Hodgman step against ``a·x ≤ b``."""
        ax, ay = (float(c) for c in np.asarray(a, dtype=float).reshape(-1)[:2])
        return self.clip_xy(ax, ay, float(b))

    def clip_xy(self, ax: float, ay: float, b: float) -> bool:
        """:meth:`clip` with the normal given as two floats (the fast path)."""
        if b >= self.rmax * math.sqrt(ax * ax + ay * ay):
            return False
        vs = self._v
        s = [ax * x + ay * y - b for x, y in vs]
        if max(s) <= CLIP_TOL:
            return False
        out: list[tuple[float, float]] = []
        append = out.append
        lo, hi = -CLIP_TOL, CLIP_TOL
        k = len(vs)
        for i in range(k):  # edge (v_i, v_{i+1}): keep v_i when inside, add the crossing
            s1 = s[i]
            j = i + 1 if i + 1 < k else 0
            s2 = s[j]
            if s1 <= hi:
                append(vs[i])
                if s1 >= lo or s2 <= hi:
                    continue
            elif s2 >= lo:
                continue
            t = s1 / (s1 - s2)
            x1, y1 = vs[i]
            x2, y2 = vs[j]
            append((x1 + t * (x2 - x1), y1 + t * (y2 - y1)))
        self._v = out
        self.rmax = math.sqrt(max([x * x + y * y for x, y in out]))
        return True

    def contains(self, x: ArrayLike, tol: float = 1e-9) -> bool:
        """True when x is left of (or on) every counter-clockwise edge."""
        px, py = (float(c) for c in np.asarray(x, dtype=float).reshape(-1)[:2])
        return self.contains_xy(px, py, tol)

    def contains_xy(self, px: float, py: float, tol: float = 1e-9) -> bool:
        """:meth:`contains` with the point given as two floats."""
        vs = self._v
        k = len(vs)
        for i in range(k):
            x1, y1 = vs[i]
            x2, y2 = vs[i + 1 if i + 1 < k else 0]
            ex, ey = x2 - x1, y2 - y1
            # signed distance of p from the edge line, positive inside
            cross = ex * (py - y1) - ey * (px - x1)
            if cross < -tol * math.hypot(ex, ey):
                return False
        return True

    def outside_vertex(self, radius: float) -> NDArray[np.float64] | None:
        """The farthest vertex when it lies beyond ``radius``, else None."""
        best = self.farthest_xy(radius)
        return None if best is None else np.array(best)

    def farthest_xy(self, radius: float) -> tuple[float, float] | None:
        """:meth:`outside_vertex` as two floats (the fast path), or None."""
        best, best_d = None, radius * radius * (1.0 + 1e-12)
        for v in self._v:
            x, y = v
            d = x * x + y * y
            if d > best_d:
                best, best_d = v, d
        return best

    def vertices(self) -> NDArray[np.float64]:
        """Counter-clockwise vertices, shape (k, 2)."""
        return np.array(self._v, dtype=float).reshape(-1, 2)


class Polytope(ChartDomain):
    """A convex polytope in R^r (r ≥ 2) as vertices plus the facets each lies on.

    Args:
        dim: the dimension r ≥ 2.
        half_width: the initial cube is [−h, h]^r.
    """

    def __init__(self, dim: int, half_width: float) -> None:
        if dim < 2:
            raise InvalidParameter("polytope dimension", dim, "an integer ≥ 2 (use Interval)")
        self.dim = int(dim)
        h = float(half_width)
        signs = np.array(np.meshgrid(*([[-1.0, 1.0]] * dim), indexing="ij")).reshape(dim, -1).T
        self._v = signs * h
        # facet 2i is x_i ≤ h, facet 2i + 1 is −x_i ≤ h
        self._a = [np.eye(dim)[i // 2] * (1.0 if i % 2 == 0 else -1.0) for i in range(2 * dim)]
        self._b = [h] * (2 * dim)
        self._f = [frozenset(2 * i + (0 if s[i] > 0 else 1) for i in range(dim)) for s in signs]

    def clip(self, a: ArrayLike, b: float) -> bool:
        """Cut by ``a·x ≤ b``: drop vertices outside, add one per cut edge."""
        a = np.asarray(a, dtype=float).reshape(self.dim)
        s = self._v @ a - b
        out = s > CLIP_TOL
        if not out.any():
            return False
        fid = len(self._a)
        self._a.append(a)
        self._b.append(float(b))
        keep = np.flatnonzero(~out)
        drop = np.flatnonzero(out)
        new_v = [self._v[i] for i in keep]
        new_f = [self._f[i] | {fid} if s[i] >= -CLIP_TOL else self._f[i] for i in keep]
        need = self.dim - 1
        for i in keep:
            if s[i] >= -CLIP_TOL:
                continue  # on the plane: already a vertex of the cut
            fi = self._f[i]
            for j in drop:
                common = fi & self._f[j]
                if len(common) >= need:
                    t = s[i] / (s[i] - s[j])
                    new_v.append(self._v[i] + t * (self._v[j] - self._v[i]))
                    new_f.append(common | {fid})
        self._v = np.array(new_v, dtype=float).reshape(-1, self.dim)
        self._f = new_f
        return True

    def contains(self, x: ArrayLike, tol: float = 1e-9) -> bool:
        """True when every facet inequality holds at x (within ``tol``)."""
        x = np.asarray(x, dtype=float).reshape(self.dim)
        return bool(np.all(np.array(self._a) @ x <= np.array(self._b) + tol))

    def outside_vertex(self, radius: float) -> NDArray[np.float64] | None:
        """The farthest vertex when it lies beyond ``radius``, else None."""
        if self._v.shape[0] == 0:
            return None
        d = np.einsum("ij,ij->i", self._v, self._v)
        k = int(np.argmax(d))
        return self._v[k].copy() if d[k] > radius * radius * (1.0 + 1e-12) else None

    def vertices(self) -> NDArray[np.float64]:
        """Vertices, shape (k, r), in no particular order."""
        return self._v.copy()


def make_domain(dim: int, half_width: float, *, general: bool = False) -> ChartDomain:
    """The initial domain of a chart: the cube [−h, h]^r enclosing the ball of radius h.

    Args:
        dim: manifold dimension r ≥ 1.
        half_width: σ [rad].
        general: use :class:`Polytope` even for r = 2 (for tests).

    Returns:
        An :class:`Interval`, :class:`Polygon` or :class:`Polytope`.
    """
    if dim < 1:
        raise InvalidParameter("manifold dimension", dim, "an integer ≥ 1")
    if dim == 1:
        return Interval(half_width)
    if dim == 2 and not general:
        return Polygon(half_width)
    return Polytope(dim, half_width)
