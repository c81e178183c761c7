"""The atlas's complex: the dual of its chart polygons (r = 2), or its chart curve (r = 1).

Each chart c of a 2-D atlas has a convex polygon domain in its tangent plane,
cut by the bisector of every neighbour j within 2σ: the line
r_jᵀ x = ‖r_j‖²/2, r_j = Φ_cᵀ (q_j ⊖ q_c) (eq. 22). A polygon edge lying on
neighbour j's line is shared with chart j (a dual edge c–j); two consecutive
polygon edges shared with j1 and j2 meet at a polygon vertex shared by c, j1,
j2 (a dual triangle, oriented by c's polygon order). Edges cut by a boundary
(a joint limit, a collision, a singularity) are shared with no chart and give
none. Vertices are the chart centres. Where four or more polygons meet at one
vertex the triangles overlap and edges lie in three or more of them: the
invariants report those as singular cells. A triangle is kept when at least
:data:`MIN_VIEWS` of its three charts produce it (measured on the paper's case:
96 % of triangles are produced by all three, and keeping those seen by two gives
the sweep's χ = −8 on the large component but 2 instead of 0 on the torus, with
edges in three triangles: the chart complex's χ is reported with low confidence
whenever such singular edges remain; its full turns, read off the chart graph,
agree with the sweep's).

r = 1: the chart curve itself (consecutive centres, the closing edge of a loop).
r ≥ 3: no cells above edges are built; χ is not computed (stated in the report).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..kinematics.angles import wrapped_delta
from .complex import CellComplex

__all__ = ["BISECTOR_TOL", "MIN_VIEWS", "chart_complex"]

#: A polygon edge lies on a bisector when both its ends are within this of it
#: (relative to ‖r_j‖², tangent units).
BISECTOR_TOL = 1e-6
#: A dual triangle is kept when this many of its three charts produce it.
MIN_VIEWS = 2


def chart_complex(
    arrays: dict[str, NDArray],
    labels: NDArray[np.int64],
    *,
    periodic: NDArray[np.bool_],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    resolution: dict | None = None,
) -> CellComplex:
    """The chart complex of an atlas result (see the module docstring).

    Args:
        arrays: the result's chart arrays (``chart_centres``, ``chart_bases``,
            ``chart_vertices``, ``chart_vertex_offsets``, ``chart_edges``).
        labels: component per chart (K,).
        periodic: mask (n,).
        lower: joint lower limits (n,).
        upper: joint upper limits (n,).
        resolution: recorded as given (``{"sigma": 0.3}``).

    Returns:
        The complex over the K charts.
    """
    centres = np.asarray(arrays["chart_centres"], dtype=float)
    bases = np.asarray(arrays["chart_bases"], dtype=float)
    verts = np.asarray(arrays["chart_vertices"], dtype=float)
    off = np.asarray(arrays["chart_vertex_offsets"], dtype=np.int64)
    cedges = np.asarray(arrays["chart_edges"], dtype=np.int64).reshape(-1, 2)
    k = centres.shape[0]
    r = bases.shape[2] if bases.ndim == 3 else 1
    labels = np.asarray(labels, dtype=np.int64)[:k]
    counts: dict[int, list[int]] = {}
    notes: list[str] = []
    if r != 2:
        for c in np.unique(labels[labels >= 0]):
            mine = labels == c
            e = int(np.sum(mine[cedges[:, 0]] & mine[cedges[:, 1]]))
            counts[int(c)] = [int(mine.sum()), e] if r == 1 else []
        if r >= 3:
            notes.append("r ≥ 3 atlas: no cells above edges, χ not computed")
        return CellComplex(
            q=centres, label=labels, periodic=periodic, lower=lower, upper=upper,
            edges=cedges, faces=np.zeros((0, 4), dtype=np.int64),
            counts={c: v for c, v in counts.items() if v}, kind="chart curve" if r == 1
            else "chart graph", dimension=r, resolution=dict(resolution or {}), notes=notes,
            point=np.arange(k, dtype=np.int64),
        )  # fmt: skip
    neigh: list[list[int]] = [[] for _ in range(k)]
    for a, b in cedges.tolist():
        neigh[a].append(b)
        neigh[b].append(a)
    dual: list[tuple[int, int]] = []
    tris: list[tuple[int, int, int]] = []
    for c in range(k):
        poly = verts[off[c] : off[c + 1]]
        nb = np.array(neigh[c], dtype=np.int64)
        if poly.shape[0] < 3 or nb.size == 0:
            continue
        rj = wrapped_delta(centres[nb], centres[c], periodic) @ bases[c]  # (J, 2)
        sj = np.einsum("jr,jr->j", rj, rj)
        gap = np.abs(poly @ rj.T - 0.5 * sj) <= BISECTOR_TOL * np.maximum(sj, 1e-12)  # (m, J)
        on = gap & np.roll(gap, -1, axis=0)  # polygon edge (v_i, v_i+1) on neighbour j's line
        owner = np.where(on.any(axis=1), nb[np.argmax(on, axis=1)], -1)
        for j in owner[owner >= 0].tolist():
            dual.append((min(c, j), max(c, j)))
        m = owner.size
        for i in range(m):
            j1, j2 = int(owner[i]), int(owner[(i + 1) % m])
            if j1 >= 0 and j2 >= 0 and j1 != j2:
                tris.append((c, j1, j2))
    edges = np.unique(np.array(dual, dtype=np.int64).reshape(-1, 2), axis=0)
    faces = np.array(tris, dtype=np.int64).reshape(-1, 3)
    if faces.size:
        # a polygon vertex is a triangle when at least two of its three charts see it
        srt = np.sort(faces, axis=1)
        order = np.lexsort(srt.T[::-1])
        s = srt[order]
        start = np.ones(len(s), dtype=bool)
        start[1:] = np.any(s[1:] != s[:-1], axis=1)
        run = np.cumsum(start) - 1
        seen = np.bincount(run)
        keep = np.zeros(len(faces), dtype=bool)
        keep[order[start & (seen[run] >= MIN_VIEWS)]] = True
        faces = faces[keep]
    # χ counts the 2-complex of the triangles (their edges); the full turns walk the
    # whole chart graph (every neighbour pair within 2σ)
    fe = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [0, 2]]]), axis=1)
    fe = np.unique(fe.reshape(-1, 2), axis=0)
    fe = fe[labels[fe[:, 0]] == labels[fe[:, 1]]]
    edges = np.unique(np.concatenate([edges, fe, np.sort(cedges, axis=1)]), axis=0)
    same_e = labels[edges[:, 0]] == labels[edges[:, 1]]
    same_f = (
        (labels[faces] == labels[faces[:, :1]]).all(axis=1) if faces.size else np.zeros(0, bool)
    )
    if (~same_e).any() or (~same_f).any():
        notes.append(f"{int((~same_e).sum())} chart edges between two components dropped")
    edges, faces = edges[same_e], faces[same_f] if faces.size else faces
    for c in np.unique(labels[labels >= 0]):
        counts[int(c)] = [
            int(np.sum(labels == c)),
            int(np.sum(labels[fe[:, 0]] == c)),
            int(np.sum(labels[faces[:, 0]] == c)) if faces.size else 0,
        ]
    return CellComplex(
        q=centres,
        label=labels,
        periodic=periodic,
        lower=lower,
        upper=upper,
        edges=edges,
        faces=faces,
        counts=counts,
        kind="chart complex",
        dimension=2,
        resolution=dict(resolution or {}),
        notes=notes,
        point=np.arange(k, dtype=np.int64),
    )
