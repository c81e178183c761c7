"""Invariants of one component's complex: χ, boundary, orientability, genus.

For a component with cells of its own (:class:`~smm_pin.topology.complex.CellComplex`):

- ``euler_characteristic`` χ = Σ_d (−1)^d f_d over its cells (any r);
- r = 2 with faces: an edge in one face is on the boundary, in two inside, in
  three or more *singular* (the complex is not a surface there). Boundary curves
  are the connected pieces of the boundary edges. The faces are oriented by
  propagation across interior edges; ``orientable`` is whether every interior
  edge is then crossed in opposite directions by its two faces;
- r = 1: end points are the vertices of degree 1, branch points those of
  degree ≥ 3 (singular);
- thickenings (occupied n-cubes): faces do not exist; the boundary is where
  the cells meet a bounded joint's box face, its pieces counted as boundary
  curves (r = 2) or end points (r = 1); orientability is not read from cells;
- ``genus`` = (2 − χ)/2 for a closed orientable surface, else None;
- what cuts a boundary: a bounded joint j whose limit is within one edge step
  of a boundary vertex (the largest |Δq_j| over the component's edges); with a
  collision model, what no limit explains is a collision; otherwise
  ``"unexplained"`` (the complex's own resolution), which lowers confidence.

r ≥ 3: χ and connectivity only; boundary, orientability and genus are None.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .complex import CellComplex

__all__ = ["ComponentInvariants", "component_invariants"]


@dataclass
class ComponentInvariants:
    """Combinatorial invariants of one component's cells.

    Attributes:
        vertices: vertices of the component's complex.
        pieces: connected pieces of its 1-skeleton (1 for a sound complex).
        f_vector: cells per dimension.
        euler_characteristic: χ.
        boundary: boundary curves (r = 2) or end points (r = 1), each
            ``{"vertices": int, "cut_by": [...]}``; None when r ≥ 3.
        singular_cells: edges in ≥ 3 faces (r = 2) or branch points (r = 1).
        orientable: True / False from the faces, None when not read from cells.
        q: the component's vertex configurations (V_k, n).
        edges: its 1-skeleton in local vertex numbers (E_k, 2).
    """

    vertices: int
    pieces: int
    f_vector: list[int]
    euler_characteristic: int
    boundary: list[dict] | None
    singular_cells: int
    orientable: bool | None
    q: NDArray[np.float64] = field(repr=False)
    edges: NDArray[np.int64] = field(repr=False)


def component_invariants(
    cx: CellComplex, k: int, *, collisions: bool = False
) -> ComponentInvariants:
    """The invariants of component ``k`` of ``cx`` (see the module docstring).

    Args:
        cx: the complex.
        k: component label.
        collisions: the result had a collision model (boundaries no limit explains
            are collisions).
    """
    mine = np.flatnonzero(cx.label == k)
    local = np.full(cx.label.shape[0], -1, dtype=np.int64)
    local[mine] = np.arange(mine.size)
    e = local[cx.edges] if cx.edges.size else np.zeros((0, 2), dtype=np.int64)
    e = e[(e >= 0).all(axis=1)]
    f = local[cx.faces] if cx.faces.size else np.zeros((0, 4), dtype=np.int64)
    f = f[(f >= 0).all(axis=1)]
    q = cx.q[mine]
    v = mine.size
    pieces = _pieces(v, e)
    step = _steps(q, e, cx.periodic)
    boundary: list[dict] | None = None
    singular = 0
    orientable: bool | None = None
    r = cx.dimension
    if cx.thickening and r <= 2:
        at = cx.boundary_vertex[mine] if cx.boundary_vertex is not None else np.zeros(v, bool)
        boundary = _curves(v, e, at, q, cx, step, collisions)
    elif r == 1:
        deg = np.bincount(e.reshape(-1), minlength=v)
        singular = int(np.sum(deg >= 3))
        ends = np.flatnonzero(deg == 1)
        boundary = [_cut(q[[i]], cx, step, collisions) for i in ends]
    elif r == 2:
        boundary, singular, orientable = _surface(v, f, q, cx, step, collisions)
    counts = cx.counts.get(k, [v])
    return ComponentInvariants(
        vertices=int(v),
        pieces=pieces,
        f_vector=list(counts),
        euler_characteristic=cx.euler_characteristic(k),
        boundary=boundary,
        singular_cells=singular,
        orientable=orientable,
        q=q,
        edges=e,
    )


def _steps(q: NDArray, e: NDArray, periodic: NDArray) -> NDArray:
    """The largest |Δq_j| over the edges, per bounded joint (0 on periodic ones) (n,)."""
    out = np.zeros(q.shape[1])
    bounded = np.flatnonzero(~periodic)
    if e.size and bounded.size:
        out[bounded] = np.abs(q[e[:, 1]][:, bounded] - q[e[:, 0]][:, bounded]).max(axis=0)
    return out


def _graph(v: int, e: NDArray) -> coo_matrix:
    g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(v, v)).tocsr()
    return g + g.T


def _pieces(v: int, e: NDArray) -> int:
    if v == 0:
        return 0
    return int(connected_components(_graph(v, e), directed=False)[0])


def _cut(qs: NDArray, cx: CellComplex, step: NDArray, collisions: bool) -> dict:
    """What cuts a boundary piece with vertices ``qs``: limits within one step, else the rest."""
    tol = np.maximum(step, 1e-9) * (1 + 1e-9)
    bounded = ~cx.periodic
    near_lo = (qs - cx.lower <= tol) & bounded
    near_hi = (cx.upper - qs <= tol) & bounded
    joints = np.flatnonzero((near_lo | near_hi).any(axis=0))
    cut = [f"joint limit {int(j)}" for j in joints]
    if not cut:
        cut = ["collision"] if collisions else ["unexplained"]
    return {"vertices": int(qs.shape[0]), "cut_by": cut}


def _curves(
    v: int, e: NDArray, at: NDArray, q: NDArray, cx: CellComplex, step: NDArray, collisions: bool
) -> list[dict]:
    """Pieces of the vertices flagged ``at`` (joined by edges between two of them)."""
    idx = np.flatnonzero(at)
    if idx.size == 0:
        return []
    local = np.full(v, -1, dtype=np.int64)
    local[idx] = np.arange(idx.size)
    be = local[e] if e.size else np.zeros((0, 2), dtype=np.int64)
    be = be[(be >= 0).all(axis=1)]
    _, lab = connected_components(_graph(idx.size, be), directed=False)
    return [_cut(q[idx[lab == c]], cx, step, collisions) for c in range(int(lab.max()) + 1)]


def _surface(
    v: int, f: NDArray, q: NDArray, cx: CellComplex, step: NDArray, collisions: bool
) -> tuple[list[dict], int, bool | None]:
    """Boundary curves, singular edges and orientability of a face set."""
    if f.shape[0] == 0:
        return [], 0, None
    k = f.shape[1]
    a = f.reshape(-1)
    b = np.roll(f, -1, axis=1).reshape(-1)
    face = np.repeat(np.arange(f.shape[0]), k)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    direction = np.where(a < b, 1, -1)
    key = lo * np.int64(v) + hi
    order = np.argsort(key, kind="stable")
    key, face, direction, lo, hi = key[order], face[order], direction[order], lo[order], hi[order]
    new = np.ones(key.size, dtype=bool)
    new[1:] = key[1:] != key[:-1]
    start = np.flatnonzero(new)
    count = np.diff(np.append(start, key.size))
    singular = int(np.sum(count >= 3))
    once = start[count == 1]
    bedges = np.stack([lo[once], hi[once]], axis=1)
    at = np.zeros(v, dtype=bool)
    at[bedges.reshape(-1)] = True
    curves = _curves(v, bedges, at, q, cx, step, collisions)
    twice = start[count == 2]
    f0, f1 = face[twice], face[twice + 1]
    flip = direction[twice] == direction[twice + 1]  # same direction: the second face flips
    orientable = _orient(f.shape[0], f0, f1, flip)
    return curves, singular, orientable


def _orient(nf: int, f0: NDArray, f1: NDArray, flip: NDArray) -> bool:
    """Whether signs s ∈ {±1} on faces exist with s1 = −s0 exactly where ``flip``.

    On the orientation double cover (nodes (f, +) and (f, −); a pair of faces
    joins equal signs unless it flips): orientable iff no (f, +) is joined to (f, −).
    """
    same = ~flip
    a = np.concatenate([f0, f0 + nf])
    b = np.concatenate([np.where(same, f1, f1 + nf), np.where(same, f1 + nf, f1)])
    g = coo_matrix((np.ones(a.size), (a, b)), shape=(2 * nf, 2 * nf))
    _, lab = connected_components(g, directed=False)
    return bool(np.all(lab[:nf] != lab[nf:]))
