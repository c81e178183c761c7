"""The cellular automaton's complex: the union of its occupied closed n-cubes.

The occupied cells of one component (cells of side h that meet the manifold)
cover a neighbourhood of it; the union of those closed cubes is a thickening
with the component's homotopy type once h is small next to the manifold's
reach (the cubes are convex, so the union is homotopy equivalent to the nerve
of the cover, itself that of the manifold for a fine enough cover). Its Euler
characteristic is counted exactly on the doubled lattice: the faces of cube k
are the points 2k + 1 + d, d ∈ {−1, 0, 1}^n (wrapped on periodic joints), a
face's dimension the number of its odd coordinates; χ = Σ (−1)^dim over the
distinct faces of the component's cubes. Each component's faces are counted
on its own, so two components whose cubes touch at a corner (nearly touching
manifolds) are not merged. The 1-skeleton used for full turns joins occupied
cells that share a face (2n neighbours, wrapped).

Cost: 3^n faces per cube; components with more than :data:`MAX_FACES` faces in
all get χ = None (stated in the notes).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter
from .complex import CellComplex

__all__ = ["MAX_FACES", "cube_complex"]

#: Most cube faces (cells × 3^n) counted for χ (int64 keys, ≈ 8 bytes each, sorted).
MAX_FACES = 60_000_000


def cube_complex(
    cells: ArrayLike,
    labels: ArrayLike,
    shape: ArrayLike,
    *,
    q: ArrayLike,
    periodic: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    dimension: int,
    resolution: dict | None = None,
) -> CellComplex:
    """The occupied-cell complex (see the module docstring).

    Args:
        cells: occupied cell indices (P, n), integers in [0, shape).
        labels: component per cell (P,), −1 for noise.
        shape: cells per joint K (n,).
        q: a configuration per cell (P, n) [rad / m] (the CA's representatives).
        periodic: mask (n,) of wrapping joints.
        lower: joint lower limits (n,).
        upper: joint upper limits (n,).
        dimension: the manifold dimension r.
        resolution: recorded as given (``{"cell": 0.05}``).

    Returns:
        A thickening: counts are (χ-equivalent) ``[χ]`` per component, edges the
        face adjacency, ``boundary_vertex`` the cells at a bounded joint's first or
        last index.

    Raises:
        InvalidParameter: cells outside the grid or shapes that disagree.
    """
    cells = np.asarray(cells, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    shape = np.asarray(shape, dtype=np.int64).reshape(-1)
    periodic = np.asarray(periodic, dtype=bool)
    p, n = cells.shape if cells.ndim == 2 else (0, shape.size)
    if cells.ndim != 2 or n != shape.size or labels.shape[0] != p:
        raise InvalidParameter("cells", cells.shape, f"(P, {shape.size}) with one label per cell")
    if p and (cells.min() < 0 or np.any(cells >= shape)):
        raise InvalidParameter("cells", "indices", f"integers in [0, {shape.tolist()})")
    strides = np.ones(n, dtype=np.int64)
    for j in range(n - 2, -1, -1):
        strides[j] = strides[j + 1] * shape[j + 1]
    key = cells @ strides
    order = np.argsort(key)
    sk = key[order]
    edges = []
    for j in range(n):
        nb = cells.copy()
        nb[:, j] += 1
        ok = nb[:, j] < shape[j]
        if periodic[j]:
            nb[:, j] %= shape[j]
            ok[:] = shape[j] > 2
        nkey = nb @ strides
        pos = np.clip(np.searchsorted(sk, nkey), 0, max(p - 1, 0))
        hit = ok & (sk[pos] == nkey) if p else ok
        other = order[pos]
        hit &= labels == labels[other]
        edges.append(np.stack([np.flatnonzero(hit), other[hit]], axis=1))
    edges_arr = np.concatenate(edges) if edges else np.zeros((0, 2), dtype=np.int64)
    notes: list[str] = []
    counts: dict[int, list[int]] = {}
    faces_total = p * 3**n
    for k in np.unique(labels[labels >= 0]):
        mine = cells[labels == k]
        if mine.shape[0] * 3**n > MAX_FACES:
            notes.append(
                f"component {int(k)}: χ not counted ({mine.shape[0]} cells × 3^{n} faces "
                f"> {MAX_FACES:,})"
            )
            continue
        counts[int(k)] = [_cube_union_chi(mine, shape, periodic)]
    del faces_total
    at = np.zeros(p, dtype=bool)
    for j in np.flatnonzero(~periodic):
        at |= (cells[:, j] == 0) | (cells[:, j] == shape[j] - 1)
    return CellComplex(
        q=np.asarray(q, dtype=np.float64).reshape(p, n),
        label=labels,
        periodic=periodic,
        lower=np.asarray(lower, dtype=float),
        upper=np.asarray(upper, dtype=float),
        edges=edges_arr,
        faces=np.zeros((0, 4), dtype=np.int64),
        counts=counts,
        kind="occupied cells",
        dimension=int(dimension),
        resolution=dict(resolution or {}),
        thickening=True,
        boundary_vertex=at,
        notes=notes,
        point=np.arange(p, dtype=np.int64),
    )


def _cube_union_chi(cells: np.ndarray, shape: np.ndarray, periodic: np.ndarray) -> int:
    """χ of the union of the closed unit cubes at ``cells`` (doubled-lattice face count)."""
    n = cells.shape[1]
    size = np.where(periodic, 2 * shape, 2 * shape + 1)  # doubled coordinates per axis
    offsets = np.stack(np.meshgrid(*[[-1, 0, 1]] * n, indexing="ij"), axis=-1).reshape(-1, n)
    base = 2 * cells + 1
    keys = []
    odd_of = []
    for block in np.array_split(np.arange(cells.shape[0]), max(1, cells.shape[0] // 4096)):
        pts = base[block][:, None, :] + offsets[None, :, :]
        pts = np.where(periodic, np.mod(pts, size), pts)
        flat = pts.reshape(-1, n)
        kk = np.zeros(flat.shape[0], dtype=np.int64)
        for j in range(n):
            kk = kk * size[j] + flat[:, j]
        keys.append(kk)
        odd_of.append(np.sum(flat & 1, axis=1))
    kk = np.concatenate(keys)
    odd = np.concatenate(odd_of)
    _, first = np.unique(kk, return_index=True)
    return int(np.sum(np.where(odd[first] % 2 == 0, 1, -1)))
