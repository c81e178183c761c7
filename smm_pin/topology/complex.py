"""Cell complexes built from a result: the type, and the sweep-grid builder.

A :class:`CellComplex` holds the cells of one result's manifolds, every cell
labelled with the component it belongs to, so that each component's shape is
read off its own cells:

- the **sweep grid** (:func:`grid_complex`): vertices are the valid (grid cell,
  IK branch) points; a d-cube of the grid is a d-cell when its 2^d corners are
  valid for one branch. Vertices are identified (i) across the seam of a
  periodic swept joint (grid index N − 1 is the angle of index 0), (ii) across a
  fold: two branches that meet on fold k are glued at every cell next to a
  violation of fold margin k (in the 3^r − 1 neighbourhood, so that the sheets'
  boundary curves along the fold are identified whole). The result is a
  cubical r-complex (r = number of swept axes) whose |cells| give the Euler
  characteristic, whose squares (r = 2) give boundary curves and orientation.
- the **occupied cells** of the cellular automaton (:mod:`smm_pin.topology.cubes`): the union
  of closed n-cubes that meet the manifold, a thickening with the homotopy type
  of the component;
- the **atlas charts** (:mod:`smm_pin.topology.charts`): the dual of the chart
  polygons, a triangle per polygon vertex shared by three charts.

Decisions named here:

- *Nearly-touching components*: each component's complex is made of its own
  points only; a cell whose corners carry two labels is dropped (it would join
  what the method separated) and counted in ``notes``.
- *Singular points inside a component* (where branches meet away from a fold, the
  dh5 junctions a' = 0): no cells are invented there; the component's complex
  then falls apart or keeps a hole, which :mod:`smm_pin.topology.invariants`
  detects (``pieces`` > 1, edges in more than two squares) and reports with a low
  confidence instead of a number that looks certain.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..components.union_find import graph_components
from ..exceptions import InvalidParameter

__all__ = ["CellComplex", "JUNCTION_STEPS", "first_rows", "grid_complex", "near_violation"]

#: Two branches meeting at a junction are glued where their points are this many
#: grid steps apart or closer (the median neighbour distance along the first axis).
JUNCTION_STEPS = 3.0


@dataclass
class CellComplex:
    """Cells of the manifolds of one result, each labelled with its component.

    Attributes:
        q: vertex configurations (V, n) [rad / m].
        label: component label per vertex (V,), −1 for noise.
        periodic: mask (n,) of joints on the circle.
        lower: joint lower limits (n,) [rad / m].
        upper: joint upper limits (n,) [rad / m].
        edges: vertex pairs (E, 2) of the 1-cells (for full turns and boundaries).
        faces: 2-cells (F, k) as vertex cycles (k = 4 squares or 3 triangles), in
            a cyclic order that orients them; (0, 4) when the complex has none
            used for orientation (thickenings, curves).
        counts: per component label, the number of cells per dimension
            (the f-vector f_0, f_1, …) of the complex that χ is summed over.
        kind: ``"sweep grid"``, ``"occupied cells"``, ``"chart complex"``, ``"chart curve"``.
        dimension: the manifold dimension r.
        resolution: how fine the complex is (``{"n": 300}``, ``{"cell": 0.05}``,
            ``{"sigma": 0.3}``).
        thickening: True when the complex is an n-dimensional thickening of the
            manifold (occupied cells): χ and full turns hold, faces do not exist.
        boundary_vertex: for thickenings, vertices at a bounded joint's box face
            (V,) bool; None otherwise (boundaries come from edges in one face).
        notes: what the builder met that may weaken the answer (dropped cells, …).
        point: per vertex, the index of a result point it stands for (V,), or None.
    """

    q: NDArray[np.float64]
    label: NDArray[np.int64]
    periodic: NDArray[np.bool_]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    edges: NDArray[np.int64]
    faces: NDArray[np.int64]
    counts: dict[int, list[int]]
    kind: str
    dimension: int
    resolution: dict
    thickening: bool = False
    boundary_vertex: NDArray[np.bool_] | None = None
    notes: list[str] = field(default_factory=list)
    point: NDArray[np.int64] | None = None

    def euler_characteristic(self, k: int) -> int:
        """χ = Σ_d (−1)^d f_d of component ``k``'s cells."""
        return int(sum((-1) ** d * c for d, c in enumerate(self.counts.get(k, []))))


def near_violation(ok: NDArray[np.bool_], closed: Sequence[bool]) -> NDArray[np.bool_]:
    """Cells where ``ok`` holds and a cell of its 3^r − 1 neighbourhood does not.

    Args:
        ok: boolean grid (*S).
        closed: per axis, True when index S − 1 is the angle of index 0 (the
            neighbours of index 0 are 1 and S − 2, as in the grid graph).

    Returns:
        The mask (*S).
    """
    bad = ~ok
    for axis, is_closed in enumerate(closed):  # a box dilation is separable
        n = bad.shape[axis]
        grown = bad.copy()
        if n >= 2:
            lo = [slice(None)] * bad.ndim
            hi = [slice(None)] * bad.ndim
            lo[axis], hi[axis] = slice(0, n - 1), slice(1, n)
            grown[tuple(lo)] |= bad[tuple(hi)]
            grown[tuple(hi)] |= bad[tuple(lo)]
            if is_closed and n > 2:
                first = [slice(None)] * bad.ndim
                last = [slice(None)] * bad.ndim
                first[axis], last[axis] = 0, n - 1
                wrap = [slice(None)] * bad.ndim
                wrap[axis] = n - 2
                one = [slice(None)] * bad.ndim
                one[axis] = 1
                grown[tuple(first)] |= bad[tuple(wrap)]
                grown[tuple(last)] |= bad[tuple(one)]
        bad = grown
    return ok & bad


def grid_complex(
    q: ArrayLike,
    valid: ArrayLike,
    labels: ArrayLike,
    closed: Sequence[bool],
    *,
    periodic: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    fold_ok: ArrayLike | None = None,
    fold_pairs: Sequence[Sequence[tuple[int, int]]] = (),
    junctions: Sequence[tuple[ArrayLike, Sequence[tuple[int, int]]]] = (),
    junction_radius: float = 3.0,
    resolution: dict | None = None,
) -> CellComplex:
    """The cubical complex of a sweep grid (see the module docstring).

    Args:
        q: the grid points (P, n) in the sweep's order: cells in C order, the
            valid branches of a cell together [rad / m].
        valid: (*S, B) True where branch b has a point in the cell; P = valid.sum().
        labels: component label per point (P,), −1 for noise.
        closed: per grid axis, True when it spans a full turn with both ends kept.
        periodic: mask (n,) of joints on the circle.
        lower: joint lower limits (n,).
        upper: joint upper limits (n,).
        fold_ok: (*S, K) True where fold margin k ≥ 0 (None: no folds).
        fold_pairs: per fold k, the branch pairs that meet on it.
        junctions: the plugin's junctions (folds it finds while solving, the ssik
            arms): ``(location, pairs)``, the location in fractional grid indices
            (r,), the branch pairs that meet there. A pair is glued at the cells
            next to the edge of both branches' validity where their points
            coincide within :data:`JUNCTION_STEPS` grid steps (joint-space
            distance), along the line of such cells that reaches within
            ``junction_radius`` cells of the location.
        junction_radius: that radius [grid cells].
        resolution: recorded as given (``{"n": 300}``).

    Returns:
        The complex, with per-component f-vectors up to dimension r = len(S).

    Raises:
        InvalidParameter: shapes that do not agree.
    """
    valid = np.asarray(valid, dtype=bool)
    q = np.asarray(q, dtype=np.float64)
    labels = np.asarray(labels, dtype=np.int64).reshape(-1)
    if valid.ndim < 2:
        raise InvalidParameter("valid", valid.shape, "shape (*grid, branches)")
    shape = valid.shape[:-1]
    r = len(shape)
    p = int(valid.sum())
    if q.ndim != 2 or q.shape[0] != p or labels.shape[0] != p:
        raise InvalidParameter("q / labels", (q.shape, labels.shape), f"{p} grid points")
    if len(closed) != r:
        raise InvalidParameter("closed", list(closed), f"one flag per grid axis ({r})")
    vid = np.full(valid.shape, -1, dtype=np.int64)
    vid[valid] = np.arange(p)
    pairs: list[NDArray[np.int64]] = []
    for axis, is_closed in enumerate(closed):
        if is_closed and shape[axis] > 2:
            a, b = vid.take(0, axis=axis).reshape(-1), vid.take(-1, axis=axis).reshape(-1)
            ok = (a >= 0) & (b >= 0)
            pairs.append(np.stack([a[ok], b[ok]], axis=1))
    if fold_ok is not None and len(fold_pairs):
        fold_ok = np.asarray(fold_ok, dtype=bool)
        if fold_ok.shape != (*shape, len(fold_pairs)):
            raise InvalidParameter("fold_ok", fold_ok.shape, f"{(*shape, len(fold_pairs))}")
        for k, branch_pairs in enumerate(fold_pairs):
            near = near_violation(np.ascontiguousarray(fold_ok[..., k]), closed)
            for b0, b1 in branch_pairs:
                a, b = vid[..., b0][near], vid[..., b1][near]
                ok = (a >= 0) & (b >= 0)
                pairs.append(np.stack([a[ok], b[ok]], axis=1))
    if junctions:
        pairs += _junction_glue(q, vid, closed, junctions, periodic, junction_radius)
    glue = np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.int64)
    cls = graph_components(glue, p)  # class of each point, classes numbered by first point
    n_cls = int(cls.max()) + 1 if p else 0
    first = np.full(n_cls, p, dtype=np.int64)
    np.minimum.at(first, cls, np.arange(p))
    v_label = labels[first]
    notes: list[str] = []
    mixed = int(np.sum(labels != v_label[cls]))
    if mixed:
        notes.append(f"{mixed} grid points glued to a point of another component (label kept)")
    cvid = np.where(vid >= 0, cls[np.maximum(vid, 0)], -1) if p else vid
    glued = np.bincount(cls, minlength=n_cls) > 1  # classes of more than one grid point

    n_lab = int(v_label.max()) + 1 if v_label.size else 0
    sizes = np.bincount(v_label[v_label >= 0], minlength=n_lab)
    counts = {int(k): [int(sizes[k])] for k in np.flatnonzero(sizes)}
    edges = np.zeros((0, 2), dtype=np.int64)
    faces = np.zeros((0, 4), dtype=np.int64)
    dropped = 0
    # per grid vertex: its label (−2 where invalid) and whether it is glued, so that
    # corner tests are slices of the grid, and only the kept cells are gathered
    lab_grid = np.where(cvid >= 0, v_label[np.maximum(cvid, 0)], -2) if p else cvid - 1
    glued_grid = (cvid >= 0) & glued[np.maximum(cvid, 0)] if p else cvid >= 0
    for d in range(1, r + 1):
        blocks, glue_blocks = [], []
        for axes in itertools.combinations(range(r), d):
            slices = []
            for offset in _cycle_order(d):
                sl = [slice(None)] * r
                for a, o in zip(axes, offset, strict=True):
                    sl[a] = slice(o, shape[a] - 1 + o)
                slices.append(tuple(sl))
            first_lab = lab_grid[slices[0]]
            same = first_lab >= 0
            some = first_lab >= 0
            all_glued = glued_grid[slices[0]].copy()
            for sl in slices[1:]:
                lab_c = lab_grid[sl]
                same &= lab_c == first_lab
                some |= lab_c >= 0
                all_glued &= glued_grid[sl]
            valid_all = np.ones(first_lab.shape, dtype=bool)
            for sl in slices:
                valid_all &= lab_grid[sl] >= -1
            dropped += int(np.sum(valid_all & some & ~same))
            blocks.append(np.stack([cvid[sl][same] for sl in slices], axis=1))
            glue_blocks.append(all_glued[same])
        cell = np.concatenate(blocks)
        all_glued = np.concatenate(glue_blocks)
        # only cells whose every corner is glued can coincide with another cell
        cand = cell[all_glued]
        srt = np.sort(cand, axis=1)
        cand = _unique_cells(cand[(np.diff(srt, axis=1) > 0).all(axis=1)])
        cell = np.concatenate([cell[~all_glued], cand])
        per_label = np.bincount(v_label[cell[:, 0]], minlength=n_lab)
        for k in counts:
            counts[k].append(int(per_label[k]))
        if d == 1:
            edges = cell
        elif d == 2:
            faces = cell
    if dropped:
        notes.append(f"{dropped} grid cells with corners on two components dropped")
    return CellComplex(
        q=q[first],
        label=v_label,
        periodic=np.asarray(periodic, dtype=bool),
        lower=np.asarray(lower, dtype=float),
        upper=np.asarray(upper, dtype=float),
        edges=edges,
        faces=faces if r == 2 else np.zeros((0, 4), dtype=np.int64),
        counts=counts,
        kind="sweep grid",
        dimension=r,
        resolution=dict(resolution or {}),
        notes=notes,
        point=first,
    )


def _junction_glue(
    q: NDArray[np.float64],
    vid: NDArray[np.int64],
    closed: Sequence[bool],
    junctions: Sequence[tuple[ArrayLike, Sequence[tuple[int, int]]]],
    periodic: ArrayLike,
    radius: float,
) -> list[NDArray[np.int64]]:
    """Point pairs of two branches that meet at a junction (see :func:`grid_complex`)."""
    from scipy import ndimage

    per = np.asarray(periodic, dtype=bool)
    shape = vid.shape[:-1]
    a, b = vid[:-1].reshape(-1), vid[1:].reshape(-1)
    ok = (a >= 0) & (b >= 0)
    steps = np.linalg.norm(_wrapped(q[a[ok]] - q[b[ok]], per), axis=1) if ok.any() else [1.0]
    tol = JUNCTION_STEPS * float(np.median(steps))
    index = np.indices(shape).reshape(len(shape), -1).T.reshape(*shape, len(shape))
    structure = ndimage.generate_binary_structure(len(shape), len(shape))
    out = []
    for location, pairs in junctions:
        loc = np.asarray(location, dtype=float)
        seed = np.sum((index - loc) ** 2, axis=-1) <= radius * radius
        for b0, b1 in pairs:
            both = (vid[..., b0] >= 0) & (vid[..., b1] >= 0)
            if not both.any():
                continue
            edge = near_violation(both, closed)
            p0, p1 = vid[..., b0], vid[..., b1]
            close = np.zeros(shape, dtype=bool)
            d = _wrapped(q[p0[edge]] - q[p1[edge]], per)
            close[edge] = np.linalg.norm(d, axis=1) <= tol
            # the meeting line: coinciding edge cells connected to the junction
            lab, _ = ndimage.label(close, structure=structure)
            keep = np.isin(lab, np.unique(lab[seed & close]))
            keep &= lab > 0
            out.append(np.stack([p0[keep], p1[keep]], axis=1))
    return out


def _wrapped(d: NDArray[np.float64], periodic: NDArray[np.bool_]) -> NDArray[np.float64]:
    d = d.copy()
    d[:, periodic] = (d[:, periodic] + np.pi) % (2 * np.pi) - np.pi
    return d


def _cycle_order(d: int) -> list[tuple[int, ...]]:
    """Corner offsets of a d-cube; for d = 2 in cyclic order (an oriented square)."""
    if d == 2:
        return [(0, 0), (1, 0), (1, 1), (0, 1)]
    return list(itertools.product((0, 1), repeat=d))


def first_rows(rows: ArrayLike) -> NDArray[np.intp]:
    """Indices of the first occurrence of each distinct row of a 2-D array, ascending.

    As ``np.unique(rows, axis=0, return_index=True)[1]`` sorted, by a lexicographic
    sort (several times faster on integer rows).
    """
    r = np.asarray(rows)
    if r.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    order = np.lexsort(r.T[::-1])
    s = r[order]
    new = np.ones(r.shape[0], dtype=bool)
    new[1:] = np.any(s[1:] != s[:-1], axis=1)
    # the first occurrence within a run of equal rows: lexsort is stable
    return np.sort(order[new])


def _unique_cells(cells: NDArray[np.int64]) -> NDArray[np.int64]:
    """Cells with the same vertex set once (first occurrence kept)."""
    return cells[first_rows(np.sort(cells, axis=1))]
