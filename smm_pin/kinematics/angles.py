"""Angle wrap-around: periodic joints live on the circle, −π ≡ π.

All functions take a boolean mask ``periodic`` of shape (n,) saying which
coordinates are angles on the circle; the others are treated as plain reals.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TWO_PI", "wrap", "wrap_to_pi", "wrapped_delta", "wrapped_distance"]

TWO_PI = 2.0 * np.pi


def wrap_to_pi(x: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to the half-open interval [−π, π).

    Args:
        x: angles [rad], any shape.

    Returns:
        The same angles in [−π, π), same shape.
    """
    x = np.asarray(x, dtype=float)
    return (x + np.pi) % TWO_PI - np.pi


def wrap(q: ArrayLike, periodic: ArrayLike) -> NDArray[np.float64]:
    """Wrap the periodic coordinates of configurations to [−π, π).

    Args:
        q: configurations, shape (..., n) [rad or m].
        periodic: mask of shape (n,), True for coordinates on the circle.

    Returns:
        A copy of ``q`` with periodic coordinates wrapped.
    """
    q = np.array(q, dtype=float)
    mask = np.asarray(periodic, dtype=bool)
    if mask.any():  # nothing to wrap (e.g. the panda): the copy, without mask indexing
        q[..., mask] = wrap_to_pi(q[..., mask])
    return q


def wrapped_delta(a: ArrayLike, b: ArrayLike, periodic: ArrayLike) -> NDArray[np.float64]:
    """Shortest difference ``a − b`` respecting wrap-around.

    Args:
        a: configurations, shape (..., n).
        b: configurations, broadcastable to ``a``.
        periodic: mask of shape (n,).

    Returns:
        ``a − b`` with periodic coordinates in [−π, π).
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    mask = np.asarray(periodic, dtype=bool)
    if mask.all():  # the same numbers without the gather and scatter
        return wrap_to_pi(d)
    if mask.any():
        d[..., mask] = wrap_to_pi(d[..., mask])
    return d


def wrapped_distance(a: ArrayLike, b: ArrayLike, periodic: ArrayLike) -> NDArray[np.float64]:
    """Euclidean distance on the product of circles and lines.

    Args:
        a: configurations, shape (..., n).
        b: configurations, broadcastable to ``a``.
        periodic: mask of shape (n,).

    Returns:
        Distances, shape (...,).
    """
    return np.linalg.norm(wrapped_delta(a, b, periodic), axis=-1)
