"""Bounding capsules of collision geometries and their distances, in NumPy.

Every geometry gets a capsule that contains it: a segment (two end points in
the geometry's parent-joint frame) and a radius [m]. The distance between two
capsules is a lower bound of the distance between the geometries they contain,
so a pair whose capsules are farther apart than the clearance is provably free
and needs no call to coal. For spheres and capsules the bound is the exact
distance (it is what coal computes for them).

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

__all__ = ["Capsule", "bounding_capsule", "segment_distance"]

_EPS = 1e-14


@dataclass(frozen=True, eq=False)
class Capsule:
    """A bounding capsule in a geometry's own frame.

    Attributes:
        a: first end point, shape (3,) [m].
        b: second end point, shape (3,) [m] (equal to ``a`` for a sphere).
        radius: radius [m].
        exact: True when the capsule *is* the geometry (sphere, capsule).
    """

    a: NDArray[np.float64]
    b: NDArray[np.float64]
    radius: float
    exact: bool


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
        return Capsule(zero, zero, float(geometry.radius), True)
    if isinstance(geometry, (coal.Capsule, coal.Cylinder)):
        h = np.array([0.0, 0.0, float(geometry.halfLength)])
        return Capsule(-h, h, float(geometry.radius), isinstance(geometry, coal.Capsule))
    if isinstance(geometry, coal.Box):
        half = np.asarray(geometry.halfSide, dtype=float)
        k = int(np.argmax(half))
        axis = np.zeros(3)
        axis[k] = half[k]
        others = np.delete(half, k)
        return Capsule(-axis, axis, float(np.linalg.norm(others)), False)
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
    §5.1.9), vectorised; degenerate segments (points) are handled.

    Args:
        p1: first segment starts, shape (..., 3) [m].
        q1: first segment ends, shape (..., 3).
        p2: second segment starts, shape (..., 3).
        q2: second segment ends, shape (..., 3).

    Returns:
        Distances, shape (...) [m].
    """
    d1 = q1 - p1
    d2 = q2 - p2
    r = p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    f = np.einsum("...i,...i->...", d2, r)
    c = np.einsum("...i,...i->...", d1, r)
    b = np.einsum("...i,...i->...", d1, d2)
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
    diff = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    return np.sqrt(np.einsum("...i,...i->...", diff, diff))
