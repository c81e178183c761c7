"""Chord geometry of the loop tracer: seeds passed, tracks met, jumps (wrap-aware).

A track of :func:`~.trace.trace_loops` moves along its loop by chords q0 → q1
(consecutive points, unwrapped). This module answers, for a batch of chords:

- :class:`SeedIndex` ``.hits``: which seeds a chord passes (within a radius, ahead of
  its start), candidates from a k-d tree of the seeds on the torus;
- :func:`distinct`: the seeds without near-duplicates;
- :func:`meetings`: which pairs of tracks, running towards each other along one
  stretch, met in this round (their chords overlap);
- :func:`side_distance`: how far a chord's end lies off the line along the mean
  of its two tangents (a jump to another loop passing near).

Differences of angles are taken to the nearest turn (−π and π are one angle).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["SeedIndex", "TWO_PI", "distinct", "meetings", "side_distance", "torus", "wrap"]

TWO_PI = 2.0 * math.pi


def wrap(d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angle differences to the nearest turn, in place (and returned) [rad]."""
    d -= TWO_PI * np.rint(d / TWO_PI)
    return d


def side_distance(chord: NDArray[np.float64], mean: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of each chord's end from the line along ``mean`` through its start (A,).

    Args:
        chord: q1 − q0 per track (A, n) [rad].
        mean: τ0 + τ1, the sum of the unit tangents at both ends (A, n).

    On a smooth curve the chord is parallel to the mean tangent up to ≈ κ′ L³
    (exactly on a circle); after a corrector jumped to another loop passing near
    with a parallel tangent, the distance between the two loops.
    """
    u = mean / np.linalg.norm(mean, axis=1, keepdims=True)
    off = chord - np.einsum("ij,ij->i", chord, u)[:, None] * u
    return np.linalg.norm(off, axis=1)


def torus(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles in [0, 2π), the coordinates of a k-d tree with ``boxsize`` 2π."""
    pos = np.mod(q, TWO_PI)
    pos[pos >= TWO_PI] = 0.0
    return pos


def distinct(q: NDArray[np.float64], tol: float) -> NDArray[np.intp]:
    """Indices of the rows of ``q`` (K, n) to keep, in order.

    A row is kept when it lies farther than ``tol`` (in some joint) from every kept
    row before it.
    """
    from scipy.spatial import cKDTree

    if q.shape[0] < 2:
        return np.arange(q.shape[0])
    pairs = cKDTree(torus(q), boxsize=TWO_PI).query_pairs(tol, p=np.inf, output_type="ndarray")
    gone = np.zeros(q.shape[0], dtype=bool)
    for i, j in sorted(map(tuple, np.sort(pairs, axis=1).tolist()), key=lambda p: p[1]):
        if not gone[i]:  # j is within tol of a kept row before it
            gone[j] = True
    return np.flatnonzero(~gone)


class SeedIndex:
    """The seeds in a k-d tree on the torus: which seeds a batch of chords passes.

    Args:
        seeds: configurations (K, n) [rad].
    """

    def __init__(self, seeds: NDArray[np.float64]) -> None:
        from scipy.spatial import cKDTree

        self.seeds = seeds
        self.tree = cKDTree(torus(seeds), boxsize=TWO_PI) if seeds.shape[0] else None

    def hits(self, q0, q1, radius: float) -> NDArray[np.bool_]:
        """(A, K): the chord q0→q1 of each track passes within ``radius`` of seed k.

        Passes: the seed's projection on the chord's line falls on (q0, q1] and is
        within ``radius`` of it. Candidates: the seeds within ``|q1 − q0| / 2 + radius``
        of the chord's midpoint.
        """
        out = np.zeros((q0.shape[0], self.seeds.shape[0]), dtype=bool)
        if self.tree is None or q0.shape[0] == 0:
            return out
        d = q1 - q0  # unwrapped chords
        reach = 0.5 * np.linalg.norm(d, axis=1) + radius
        found = self.tree.query_ball_point(torus(q0 + 0.5 * d), reach, return_sorted=False)
        sizes = np.array([len(f) for f in found])
        if sizes.sum() == 0:
            return out
        i = np.repeat(np.arange(q0.shape[0]), sizes)
        k = np.concatenate([f for f in found if f]).astype(np.intp)
        a = wrap(self.seeds[k] - q0[i])  # nearest image of the seed
        dd = np.einsum("ij,ij->i", d[i], d[i])
        u = np.einsum("ij,ij->i", a, d[i]) / np.maximum(dd, 1e-300)
        gap = a - u[:, None] * d[i]
        # only seeds ahead of the chord's start: a seed just behind it (closer than the
        # radius: ssik's seeds crowd near singular points) is the previous arc's end
        out[i, k] = (np.einsum("ij,ij->i", gap, gap) <= radius * radius) & (u > 0.0) & (u <= 1.0)
        return out


def _on_chord(a0, a1, p, radius: float) -> NDArray[np.bool_]:
    """Point p lies within ``radius`` of the chord a0→a1, its projection on [a0, a1]."""
    d = a1 - a0
    v = wrap(p - a0)
    dd = np.einsum("ij,ij->i", d, d)
    moved = dd > 0.0
    u = np.where(moved, np.einsum("ij,ij->i", v, d) / np.where(moved, dd, 1.0), 0.0)
    gap = v - u[:, None] * d
    return (np.einsum("ij,ij->i", gap, gap) <= radius * radius) & (u >= 0.0) & (u <= 1.0)


def meetings(q0, q1, tau, radius: float, reach: float, origin, steps, min_steps: int, turn: float):
    """Pairs of tracks that met in this round, running towards each other on one stretch.

    Tracks i and j met when their tangents point against each other (within ``2 turn``
    of opposite: two points of one loop at most two chords apart) and their chords
    of this round (q0 → q1; a track that did not move has a chord of one point)
    overlap: an end of one lies within ``radius`` of the other. On one stretch,
    tracks from its two ends that had not crossed before have crossed exactly when
    their chords overlap. Two tracks that did
    not move did not meet now; the two tracks of one seed meet only after both took
    ``min_steps`` steps (they start back to back: a loop with one seed).

    Args:
        q0: each track's point before the round (A, n), unwrapped.
        q1: each track's point after it (A, n).
        tau: each track's unit tangent after the round (A, n).
        radius: how close counts [rad].
        reach: the longest chord [rad] (pairs farther apart cannot meet).
        origin: each track's seed (A,).
        steps: each track's points so far (A,).
        min_steps: points both tracks of one seed need before they can meet.
        turn: the largest tangent turn across one chord [rad].

    Returns:
        ``(i, j, drop_i, drop_j)``: each track in at most one pair, closest pairs
        first; ``drop_i`` where i's new point lies past j's chord, so the two tracks
        join without going back (i up to q0, then j from its q1 or q0), ``drop_j``
        likewise.
    """
    from scipy.spatial import cKDTree

    none = np.zeros(0, dtype=np.intp)
    nothing = none, none, np.zeros(0, dtype=bool), np.zeros(0, dtype=bool)
    if q1.shape[0] < 2:
        return nothing
    pairs = cKDTree(torus(q1), boxsize=TWO_PI).query_pairs(
        2.0 * reach + radius, output_type="ndarray"
    )
    if pairs.shape[0] == 0:
        return nothing
    i, j = pairs[:, 0], pairs[:, 1]
    keep = np.einsum("ij,ij->i", tau[i], tau[j]) <= -math.cos(min(2.0 * turn, 0.5 * math.pi))
    still = (q0 == q1).all(axis=1)
    keep &= ~(still[i] & still[j])
    keep &= (origin[i] != origin[j]) | (np.minimum(steps[i], steps[j]) >= min_steps)
    i, j = i[keep], j[keep]
    j1_on_i = _on_chord(q0[i], q1[i], q1[j], radius)
    i1_on_j = _on_chord(q0[j], q1[j], q1[i], radius)
    met = j1_on_i | i1_on_j
    met |= _on_chord(q0[i], q1[i], q0[j], radius) | _on_chord(q0[j], q1[j], q0[i], radius)
    # join i up to q0 then j from q1 when j's new point is on i's chord; i up to q1 then
    # j from q0 when i's new point is on j's; else (they leapt over each other) q0 to q0
    drop_i = j1_on_i | ~i1_on_j
    drop_j = ~j1_on_i
    i, j, drop_i, drop_j = i[met], j[met], drop_i[met], drop_j[met]
    dist = np.linalg.norm(wrap(q1[i] - q1[j]), axis=1)
    used = np.zeros(q1.shape[0], dtype=bool)
    chosen = []
    for c in np.argsort(dist, kind="stable"):  # a handful of pairs per round
        if not used[i[c]] and not used[j[c]]:
            used[i[c]] = used[j[c]] = True
            chosen.append(c)
    chosen = np.array(chosen, dtype=np.intp)
    return i[chosen], j[chosen], drop_i[chosen], drop_j[chosen]
