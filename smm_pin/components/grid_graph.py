"""The sweep's grid-graph connectivity: components in time linear in the cells.

Each IK branch b over the grid of swept joints is a set of valid cells; its
face-connected regions ("sheets") are nodes of a small graph. Sheets are
joined (i) across the seam of a periodic swept joint, where the first and
last grid index are the same angle, (ii) across a fold: in a cell whose
neighbour violates fold margin k, the branch pairs that meet on fold k are
joined, and (iii) at junctions the plugin names (dh5: a' = 0). Linear in the
number of cells, usable at N = 6000. No scikit-learn here, so a sweep with
grid clustering never imports it.

Labels follow :mod:`smm_pin.components.labels` (size order, noise rule).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter
from .labels import check_min_points, order_by_size
from .union_find import SMALL_GRID_CELLS, graph_components, label_grid, unique_rows, unique_values

__all__ = ["GridComponents", "grid_components"]


@dataclass
class GridComponents:
    """Result of :func:`grid_components`.

    Attributes:
        labels: component per valid (cell, branch), C order over cells then
            branches (the sweep's point order), shape (P,), −1 for noise.
        sizes: points per component, label order.
        sheets: face-connected regions of valid cells, summed over branches.
        seam_joins: sheet pairs joined across periodic seams.
        fold_joins: sheet pairs joined across folds.
        junction_joins: sheet pairs joined at junctions.
        noise_components: components dropped by the noise rule.
        noise_points: points in them.
    """

    labels: NDArray[np.int64]
    sizes: list[int]
    sheets: int
    seam_joins: int
    fold_joins: int
    junction_joins: int
    noise_components: int
    noise_points: int

    @property
    def n_components(self) -> int:
        """Number of components (noise excluded)."""
        return len(self.sizes)


def _next_to_violation(ok: NDArray[np.bool_], closed: Sequence[bool]) -> NDArray[np.bool_]:
    """Cells where ``ok`` holds and a face neighbour (seams wrapped) violates it."""
    bad = ~ok
    near = np.zeros_like(ok)
    full = (slice(None),) * ok.ndim
    for axis, is_closed in enumerate(closed):
        n = ok.shape[axis]
        if n < 2:
            continue

        def at(sl, axis=axis):
            return (*full[:axis], sl, *full[axis + 1 :])

        near[at(slice(1, None))] |= bad[at(slice(None, -1))]
        near[at(slice(None, -1))] |= bad[at(slice(1, None))]
        if is_closed and n > 2:  # index n-1 is index 0: neighbours of 0 are 1 and n-2
            near[at(0)] |= bad[at(n - 2)]
            near[at(n - 1)] |= bad[at(1)]
    near &= ok
    return near


def _cells_near(
    location: NDArray[np.float64], shape: tuple[int, ...], closed: Sequence[bool], radius: float
) -> tuple[NDArray[np.intp], ...]:
    """Grid cells within ``radius`` (index units) of a fractional index location."""
    per_axis = []
    for c, n, is_closed in zip(location, shape, closed, strict=True):
        offs = np.arange(math.floor(c - radius), math.ceil(c + radius) + 1)
        if is_closed and n > 1:
            idx = np.mod(offs, n - 1)
            # index 0 is also index n-1 (the same angle)
            offs = np.concatenate([offs, offs[idx == 0]])
            idx = np.concatenate([idx, np.full(int(np.sum(idx == 0)), n - 1)])
        else:
            keep = (offs >= 0) & (offs < n)
            offs, idx = offs[keep], offs[keep]
        per_axis.append((offs.astype(float) - c, idx))
    mesh_d = np.meshgrid(*[d for d, _ in per_axis], indexing="ij")
    mesh_i = np.meshgrid(*[i for _, i in per_axis], indexing="ij")
    near = sum(d * d for d in mesh_d) <= radius * radius
    return tuple(m[near] for m in mesh_i)


def _scipy_label(mask: NDArray[np.bool_]) -> tuple[NDArray[np.int32], int]:
    """:func:`~smm_pin.components.union_find.label_grid` by ``scipy.ndimage`` (faster, large)."""
    from scipy import ndimage

    lab = np.zeros(mask.shape, dtype=np.int32)
    structure = ndimage.generate_binary_structure(mask.ndim, 1)
    count = ndimage.label(mask, structure=structure, output=lab)
    return lab, int(count)


def grid_components(
    valid: ArrayLike,
    fold_ok: ArrayLike | None = None,
    fold_pairs: Sequence[Sequence[tuple[int, int]]] = (),
    closed: Sequence[bool] | None = None,
    *,
    junctions: Sequence[tuple[ArrayLike, Sequence[Sequence[int]]]] = (),
    junction_radius: float = 3.0,
    min_points: int = 1,
    chunk_cells: int = 1 << 20,
) -> GridComponents:
    """Components of the sweep's grid graph: sheets joined across seams and folds.

    Args:
        valid: shape (*grid, B): True where branch b has a solution in the cell.
        fold_ok: shape (*grid, K): True where fold margin k is ≥ 0 (None: no folds).
        fold_pairs: per fold k, the branch pairs that coincide on it.
        closed: per grid axis, True when the axis spans a full turn with both
            ends included (index N−1 is the same angle as index 0).
        junctions: points of the grid where the swept joints stop parametrising
            the manifold and branches meet (dh5: a' = 0, where a circle of q3
            sits over one cell): ``(location, groups)`` with the location in
            fractional grid indices, shape (r,), and groups of branches; every
            sheet of a group's branches with a valid cell within
            ``junction_radius`` cells of the location is joined.
        junction_radius: radius around a junction [grid cells].
        min_points: the noise rule: components with fewer points become −1.
        chunk_cells: cells per block when writing the point labels.

    Returns:
        Labels in the sweep's point order and the graph's figures.
    """
    valid = np.asarray(valid, dtype=bool)
    if valid.ndim < 2:
        raise InvalidParameter("valid", valid.shape, "shape (*grid, branches)")
    shape, nb = valid.shape[:-1], valid.shape[-1]
    closed = tuple(closed) if closed is not None else (False,) * len(shape)
    if len(closed) != len(shape):
        raise InvalidParameter("closed", closed, f"one flag per grid axis ({len(shape)})")
    min_points = check_min_points(min_points)
    # small grids (the paper's N = 300) are labelled without importing SciPy (≈ 0.3 s)
    label = label_grid if math.prod(shape) <= SMALL_GRID_CELLS else _scipy_label

    # Sheets: face-connected valid cells of each branch (branches with equal masks share work).
    flat = valid.reshape(-1, nb)
    # a broadcast view (stride 0 over branches) is shared by construction
    shared = nb == 1 or valid.strides[-1] == 0 or bool(np.all(flat == flat[:, :1]))
    masks: list[NDArray[np.bool_]] = []
    labels_of: list[NDArray[np.int32]] = []
    counts_of: list[NDArray[np.int64]] = []
    which: list[int] = []  # label array of each branch
    base = np.zeros(nb + 1, dtype=np.int64)
    for b in range(nb):
        if shared and masks:
            same = 0
        else:
            mask = np.ascontiguousarray(valid[..., b])
            same = next((d for d, m in enumerate(masks) if np.array_equal(m, mask)), None)
        if same is None:
            lab, count = label(mask)
            masks.append(mask)
            labels_of.append(lab)
            counts_of.append(np.bincount(lab.reshape(-1), minlength=count + 1)[1:])
            same = len(masks) - 1
        which.append(same)
        base[b + 1] = base[b] + counts_of[same].size
    n_nodes = int(base[-1])
    node_size = np.concatenate([counts_of[which[b]] for b in range(nb)]) if nb else np.zeros(0)

    def node(b: int, lab: NDArray[np.int32]) -> NDArray[np.int64]:
        return base[b] + lab.astype(np.int64) - 1

    edges: list[NDArray[np.int64]] = []
    seam_joins = 0
    for axis, is_closed in enumerate(closed):
        if not is_closed:
            continue
        for b in range(nb):
            lab = labels_of[which[b]]
            l0, l1 = lab.take(0, axis=axis), lab.take(-1, axis=axis)
            sel = (l0 > 0) & (l1 > 0)
            e = unique_rows(np.stack([node(b, l0[sel]), node(b, l1[sel])], axis=1))
            seam_joins += int(np.sum(e[:, 0] != e[:, 1]))
            edges.append(e)
    fold_joins = 0
    if fold_ok is not None and len(fold_pairs):
        fold_ok = np.asarray(fold_ok, dtype=bool)
        if fold_ok.shape[:-1] != shape or fold_ok.shape[-1] != len(fold_pairs):
            raise InvalidParameter(
                "fold_ok", fold_ok.shape, f"shape {(*shape, len(fold_pairs))} matching fold_pairs"
            )
        for k, pairs in enumerate(fold_pairs):
            edge_cells = _next_to_violation(np.ascontiguousarray(fold_ok[..., k]), closed)
            shared_labels: dict[int, NDArray[np.int32]] = {}
            for b0, b1 in pairs:
                if which[b0] == which[b1]:  # same mask and labels: join sheet l of b0 to l of b1
                    d = which[b0]
                    if d not in shared_labels:
                        shared_labels[d] = unique_values(labels_of[d][edge_cells & masks[d]])
                    l0 = l1 = shared_labels[d]
                else:
                    sel = edge_cells & masks[which[b0]] & masks[which[b1]]
                    l0, l1 = labels_of[which[b0]][sel], labels_of[which[b1]][sel]
                e = unique_rows(np.stack([node(b0, l0), node(b1, l1)], axis=1))
                fold_joins += int(e.shape[0])
                edges.append(e)
    junction_joins = 0
    for location, groups in junctions:
        cells = _cells_near(np.asarray(location, dtype=float), shape, closed, junction_radius)
        for group in groups:
            nodes = unique_values(
                np.concatenate(
                    [node(b, labels_of[which[b]][cells][masks[which[b]][cells]]) for b in group]
                )
            )
            if nodes.size > 1:
                edges.append(np.stack([nodes[:-1], nodes[1:]], axis=1))
                junction_joins += nodes.size - 1
    e = np.concatenate(edges) if edges else np.zeros((0, 2), dtype=np.int64)
    comp = graph_components(e, n_nodes)  # a small graph: one node per sheet
    n_comp = int(comp.max()) + 1 if n_nodes else 0
    sizes = np.bincount(comp, weights=node_size, minlength=n_comp).astype(np.int64)
    first = np.full(n_comp, n_nodes, dtype=np.int64)
    np.minimum.at(first, comp, np.arange(n_nodes))
    final = order_by_size(sizes, first, min_points)[comp] if n_nodes else comp

    # Point labels in the sweep's order (cells in C order, branches within a cell).
    flat_labels = [lab.reshape(-1) for lab in labels_of]
    cells = flat.shape[0]
    total = int(sum(int(counts_of[which[b]].sum()) for b in range(nb)))
    out = np.empty(total, dtype=np.int64)
    p = 0
    if shared:  # one mask: labels of a cell's branches are a row of a small table
        table = final.reshape(nb, -1).T.copy() if n_nodes else np.zeros((0, nb), np.int64)
        mask_flat = masks[0].reshape(-1)
        for c0 in range(0, cells, chunk_cells):
            lv = flat_labels[0][c0 : c0 + chunk_cells][mask_flat[c0 : c0 + chunk_cells]]
            k = lv.size * nb
            out[p : p + k] = table[lv - 1].reshape(-1)
            p += k
    else:
        maps = [np.concatenate([[-1], final[base[b] : base[b + 1]]]) for b in range(nb)]
        for c0 in range(0, cells, chunk_cells):
            c1 = min(c0 + chunk_cells, cells)
            v = flat[c0:c1]
            block = np.stack([maps[b][flat_labels[which[b]][c0:c1]] for b in range(nb)], axis=1)
            k = int(v.sum())
            out[p : p + k] = block[v]
            p += k
    kept = sizes >= min_points
    return GridComponents(
        labels=out,
        sizes=sorted((int(s) for s in sizes[kept]), reverse=True),
        sheets=n_nodes,
        seam_joins=seam_joins,
        fold_joins=fold_joins,
        junction_joins=junction_joins,
        noise_components=int(np.sum(~kept)),
        noise_points=int(sizes[~kept].sum()),
    )
