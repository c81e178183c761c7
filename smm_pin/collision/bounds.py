"""Bounding capsules of collision geometries and their distances, in NumPy.

Every geometry gets a capsule that contains it: a segment (two end points in
the geometry's own frame) and a radius [m]. The distance between two capsules
is a lower bound of the distance between the geometries they contain, so a
pair whose capsules are farther apart than the clearance is provably free and
needs no call to coal. For spheres and capsules the bound is the exact
distance (it is what coal computes for them). Where it can, a geometry also
gets an *inner* capsule that it contains (cylinders, boxes): two inner
capsules closer than the clearance prove contact, again without coal.

- sphere: the segment is the centre, the radius the sphere's (exact);
- capsule: its own segment and radius (exact);
- cylinder: the capsule with the same axis segment and radius (contains it);
- box: the segment along its longest edge through the centre, radius the
  half-diagonal of the other two edges;
- mesh: the segment along the principal axis of its vertices, spanning their
  projections, radius the largest vertex distance from it;
- anything else: coal's bounding sphere of its local AABB.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Capsule", "bounding_capsule", "segment_box_distance", "segment_distance"]

_EPS = 1e-14


@dataclass(frozen=True, eq=False)
class Capsule:
    """A bounding capsule in a geometry's own frame.

    Attributes:
        a: first end point, shape (3,) [m].
        b: second end point, shape (3,) [m] (equal to ``a`` for a sphere).
        radius: radius [m].
        exact: True when the capsule *is* the geometry (sphere, capsule).
        inner: ``(a, b, radius)`` of a capsule inside the geometry, or None.
        thin: a second, thinner capsule inside the geometry that reaches closer to
            a cylinder's flat ends (radius / 4), or None (then ``inner`` is used).
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    radius: float
    exact: bool
    inner: tuple[NDArray[np.float64], NDArray[np.float64], float] | None = None
    thin: tuple[NDArray[np.float64], NDArray[np.float64], float] | None = None


def bounding_capsule(geometry: object) -> Capsule:
    """A capsule that contains a coal collision geometry.

    Args:
        geometry: a ``coal`` geometry (Sphere, Capsule, Cylinder, Box, BVH mesh, …).

    Returns:
        The capsule in the geometry's frame.
    """
    import coal

    zero = np.zeros(3)
    if isinstance(geometry, coal.Sphere):
        r = float(geometry.radius)
        return Capsule(zero, zero, r, True, (zero, zero, r))
    if isinstance(geometry, (coal.Capsule, coal.Cylinder)):
        half, r = float(geometry.halfLength), float(geometry.radius)
        h = np.array([0.0, 0.0, half])
        if isinstance(geometry, coal.Capsule):
            return Capsule(-h, h, r, True, (-h, h, r))
        inner = np.array([0.0, 0.0, max(half - r, 0.0)])  # its caps stay inside the ends
        thin = np.array([0.0, 0.0, max(half - r / 4, 0.0)])
        return Capsule(
            -h, h, r, False, (-inner, inner, min(r, half)), (-thin, thin, min(r / 4, half))
        )
    if isinstance(geometry, coal.Box):
        half = np.asarray(geometry.halfSide, dtype=float)
        k = int(np.argmax(half))
        axis = np.zeros(3)
        axis[k] = half[k]
        others = np.delete(half, k)
        r_in = float(others.min())
        inner = np.zeros(3)
        inner[k] = max(half[k] - r_in, 0.0)
        return Capsule(-axis, axis, float(np.linalg.norm(others)), False, (-inner, inner, r_in))
    vertices = getattr(geometry, "vertices", None)
    if callable(vertices):
        v = np.asarray(vertices(), dtype=float).reshape(-1, 3)
        if len(v):
            return _mesh_capsule(v)
    geometry.computeLocalAABB()  # type: ignore[attr-defined]
    centre = np.asarray(geometry.aabb_center, dtype=float)  # type: ignore[attr-defined]
    return Capsule(centre, centre, float(geometry.aabb_radius), False)  # type: ignore[attr-defined]


def _mesh_capsule(v: NDArray[np.float64]) -> Capsule:
    """Capsule around vertices (V, 3): principal axis, spanning every projection."""
    centre = v.mean(axis=0)
    d = v - centre
    _, _, vt = np.linalg.svd(d, full_matrices=False)
    u = vt[0]
    t = d @ u
    perp = np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - t * t, 0.0))
    # Every vertex projects inside [t.min(), t.max()], so its distance to the segment
    # is its distance to the axis; a tiny pad covers rounding.
    radius = float(perp.max()) * (1 + 1e-9) + 1e-12
    return Capsule(centre + t.min() * u, centre + t.max() * u, radius, False)


def segment_distance(
    p1: NDArray[np.float64],
    q1: NDArray[np.float64],
    p2: NDArray[np.float64],
    q2: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Distance between segments [p1, q1] and [p2, q2], elementwise.

    Closest points of two segments (Ericson, *Real-Time Collision Detection*,
    §5.1.9), vectorised; degenerate segments (points) are handled. Coordinates
    come first so that every operation runs on long contiguous rows.

    Args:
        p1: first segment starts, shape (3, ...) [m].
        q1: first segment ends, shape (3, ...).
        p2: second segment starts, shape (3, ...).
        q2: second segment ends, shape (3, ...).

    Returns:
        Distances, shape (...) [m].
    """

    def dot(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = dot(d1, d1)
    e = dot(d2, d2)
    f = dot(d2, r)
    c = dot(d1, r)
    b = dot(d1, d2)
    a_ok = a > _EPS
    e_ok = e > _EPS
    safe_a = np.where(a_ok, a, 1.0)
    safe_e = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    general = a_ok & e_ok & (denom > _EPS * a * e)
    s = np.where(general, np.clip((b * f - c * e) / np.where(general, denom, 1.0), 0.0, 1.0), 0.0)
    t = np.where(e_ok, (b * s + f) / safe_e, 0.0)
    redo = (t < 0.0) | (t > 1.0) | ~e_ok
    t = np.clip(t, 0.0, 1.0)
    s = np.where(redo, np.where(a_ok, np.clip((b * t - c) / safe_a, 0.0, 1.0), 0.0), s)
    diff = r + s * d1 - t * d2
    return np.sqrt(dot(diff, diff))


def segment_box_distance(
    a: NDArray[np.float64], b: NDArray[np.float64], half: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance from segments [a, b] to centred axis-aligned boxes, exactly.

    Along the segment, the squared distance to the box is piecewise quadratic:
    its pieces end where a coordinate crosses a face plane (±half). The minimum
    of this convex function is at an end point, at a crossing, or at the vertex
    of one piece's quadratic, so all of those are tried.

    Args:
        a: segment starts in the box frame, shape (3, N) [m].
        b: segment ends in the box frame, shape (3, N).
        half: box half-sizes, shape (3, 1) or (3, N) [m].

    Returns:
        Distances (N,) [m], 0 where the segment touches the box.
    """
    d = b - a
    n = a.shape[1]

    def f(t: NDArray[np.float64]) -> NDArray[np.float64]:  # (K, N) → (K, N)
        p = a[:, None] + t[None] * d[:, None]  # (3, K, N)
        out = np.maximum(np.abs(p) - half[:, None], 0.0)
        return np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])

    with np.errstate(divide="ignore", invalid="ignore"):
        cross = np.concatenate([(half - a) / d, (-half - a) / d])  # (6, N)
    cross = np.clip(np.nan_to_num(cross, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
    ts = np.sort(np.concatenate([np.zeros((1, n)), np.ones((1, n)), cross]), axis=0)
    lo, hi = ts[:-1], ts[1:]  # (7, N) pieces
    mid = a[:, None] + ((lo + hi) / 2)[None] * d[:, None]  # (3, 7, N)
    face = np.where(
        mid > half[:, None], half[:, None], np.where(mid < -half[:, None], -half[:, None], np.nan)
    )
    active = ~np.isnan(face)
    offset = np.where(active, a[:, None] - np.nan_to_num(face), 0.0)
    slope = np.where(active, np.broadcast_to(d[:, None], active.shape), 0.0)
    num = -(slope * offset).sum(axis=0)
    den = (slope * slope).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(den > 0, num / den, lo)
    vertex = np.clip(vertex, lo, hi)
    return np.minimum(f(ts).min(axis=0), f(vertex).min(axis=0))
