"""Redensification of a sweep along its folds (the paper's future work, §5).

Where the manifold folds over the grid of swept joints (a fold margin of the
plugin crosses zero: A = 0 or |cos q3| = 1 for dh5), the other joints move
like the square root of the distance to the fold, so a uniform grid leaves
gaps of order √h there (the sparse regions of the paper's Fig. 6a). For every
grid edge that crosses a fold, :func:`refine_folds`

1. finds the fold point on the edge by bisection of the margin (exact
   manifold point where the paired branches meet),
2. adds a "rib" of points from the fold back to the grid cell, at swept values
   ``p_f + (p_c − p_f)·u²`` with u uniform, so that their joint-space spacing
   is even (u ∝ √distance), with as many points as it takes to bring the
   spacing down to ``spacing``;
3. adds the q3 circles over the plugin's junctions (dh5: a' = 0);
4. adds the plugin's own points (:meth:`SweepPlugin.refine_points`; none for dh5).

Every refined point is an exact closed-form solution (same residual check as
the grid) and inherits the component of the grid point it grew from.

Collisions: with a collision model on the robot, refined points pass the same
filter as the grid (joint limits, then ``robot.collisions.is_free``), so
refinement never adds a colliding point. A rib keeps only its points from the
grid cell up to the first colliding one (the part beyond a collision may belong
to another component of the free set, so it does not inherit the cell's label).
The sweep does not refine along joint-limit or collision boundaries: there the
grid leaves gaps up to one grid step (the manifold is sampled on the grid only).

Coverage (:func:`coverage`): the largest wrap-around joint-space distance from
a dense reference set on the manifold to the nearest point of a sweep, i.e. the
one-sided Hausdorff distance ``max_r min_s ‖r − s‖`` [rad] computed with
:func:`smm_pin.components.neighbors.coverage_distance`; :func:`reference_set` builds the
reference from random (non-grid) swept values plus a finely refined sweep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..components.neighbors import coverage_distance
from .collisions import collision_filter
from .plugin import SweepPlugin

__all__ = ["Refined", "coverage", "reference_set", "refine_folds", "rib_keep"]

#: Bisection steps on a fold margin (the edge shrinks by 2^-40).
BISECTIONS = 40
#: Most rib points per fold crossing and branch.
MAX_RIB = 64


@dataclass
class Refined:
    """Points added by :func:`refine_folds`.

    Attributes:
        q: configurations, shape (R, n).
        parent: index of the grid point each one grew from, shape (R,).
        spacing: the target spacing used [rad].
        crossings: grid edges that cross a fold.
    """

    q: NDArray[np.float64]
    parent: NDArray[np.int64]
    spacing: float
    crossings: int


class _PointIndex:
    """Index in the sweep's point order of valid (cell, branch) pairs."""

    def __init__(self, valid_flat: NDArray[np.bool_]) -> None:
        self.valid_flat = valid_flat
        per_cell = valid_flat.sum(axis=1, dtype=np.int64)
        self.start = np.cumsum(per_cell) - per_cell

    def __call__(self, cells: NDArray[np.intp], branch: NDArray[np.intp]) -> NDArray[np.int64]:
        v = self.valid_flat[cells]
        before = np.cumsum(v, axis=1) - v  # valid branches before b in the cell
        return self.start[cells] + before[np.arange(cells.size), branch]


def _crossings(grid, k: int):
    """Grid edges (cell_ok, cell_bad) across which fold margin k changes sign."""
    ok = grid.fold_ok[..., k]
    valid_any = grid.valid.any(axis=-1)
    shape = ok.shape
    pairs = []
    for axis in range(ok.ndim):
        n = shape[axis]
        if n < 2:
            continue
        a = [slice(None)] * ok.ndim
        b = [slice(None)] * ok.ndim
        a[axis], b[axis] = slice(0, n - 1), slice(1, n)
        lo_ok, hi_ok = ok[tuple(a)], ok[tuple(b)]
        lo_v, hi_v = valid_any[tuple(a)], valid_any[tuple(b)]
        base = np.arange(ok.size).reshape(shape)
        lo_i, hi_i = base[tuple(a)], base[tuple(b)]
        for src_ok, src_v, src, dst in ((lo_ok, lo_v, lo_i, hi_i), (hi_ok, hi_v, hi_i, lo_i)):
            other_ok = hi_ok if src is lo_i else lo_ok
            sel = src_ok & src_v & ~other_ok
            pairs.append(np.stack([src[sel], dst[sel]], axis=1))
    return np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.intp)


def _feasible(robot, q: NDArray[np.float64], *, collisions: bool = True) -> NDArray[np.bool_]:
    """Within the joint limits and (``collisions`` and a collision model) free: mask (P,)."""
    ok = robot.within_limits(q) if np.any(~robot.periodic) else np.ones(q.shape[0], bool)
    free = collision_filter(robot) if collisions else None
    if free is not None and ok.any():
        ok[ok] = free(q[ok])
    return ok


def rib_keep(
    blocked: NDArray[np.bool_],
    ok: NDArray[np.bool_],
    j: NDArray[np.int64],
    start: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """Rib points to keep: ``ok``, with no blocked point between them and the grid cell.

    Args:
        blocked: shape (R, B): rib point r on branch b collides (a solution, within the
            limits, in collision); a rib ends at its blocked point nearest the cell.
        ok: shape (R, B): rib point r on branch b is a feasible solution.
        j: position of each rib point on its rib, 0 at the fold, increasing toward
            the grid cell, shape (R,).
        start: index of the first point of each rib (ribs are consecutive, non-empty), (E,).

    Returns:
        Shape (R, B): ``ok`` and farther from the fold than the rib's last blocked
        point on that branch.
    """
    last_bad = np.maximum.reduceat(np.where(blocked, j[:, None], -1), start, axis=0)
    rib = np.repeat(np.arange(start.size), np.diff(np.append(start, j.size)))
    return ok & (j[:, None] > last_bad[rib])


def _params(grid, cells: NDArray[np.intp]) -> NDArray[np.float64]:
    idx = np.unravel_index(cells, grid.valid.shape[:-1])
    return np.stack([a[i] for a, i in zip(grid.axes, idx, strict=True)], axis=1)


def refine_folds(
    plugin: SweepPlugin,
    robot,
    target: NDArray[np.float64],
    grid,
    *,
    spacing: float | None = None,
    junction_points: int | None = None,
) -> Refined:
    """Add points along the folds of a sweep (and over its junctions).

    Args:
        plugin: the sweep's plugin.
        robot: the robot (periodic flags, limits).
        target: the task target.
        grid: the raw sweep (:class:`~smm_pin.sweep.grid.SweepGrid`).
        spacing: target joint-space spacing of rib points [rad]; default the grid step.
        junction_points: points per junction circle; default 2π / spacing.

    Returns:
        The added points and the grid point each grew from.
    """
    steps = [(a[-1] - a[0]) / max(a.size - 1, 1) for a in grid.axes]
    spacing = float(spacing) if spacing is not None else float(max(steps))
    nb = plugin.n_branches
    valid_flat = grid.valid.reshape(-1, nb)
    index = _PointIndex(valid_flat)
    periodic = robot.periodic
    qs, parents = [], []
    crossings = 0
    for k, pairs in enumerate(plugin.folds):
        branches = np.array(sorted({b for pair in pairs for b in pair}))
        edges = _crossings(grid, k)
        crossings += edges.shape[0]
        if edges.size == 0:
            continue
        p_ok, p_bad = _params(grid, edges[:, 0]), _params(grid, edges[:, 1])
        lo, hi = p_ok.copy(), p_bad.copy()
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            good = plugin.solve(target, mid).margins[:, k] >= 0.0
            lo[good] = mid[good]
            hi[~good] = mid[~good]
        fold = plugin.solve(target, lo)
        cell_q = np.full((edges.shape[0], nb, robot.nq), np.nan)
        cell_valid = valid_flat[edges[:, 0]]
        # rib lengths: joint-space distance from the fold point to the grid point, per branch
        grid_sol = plugin.solve(target, p_ok)
        cell_q[...] = grid_sol.q
        delta = fold.q - cell_q
        delta[..., periodic] = (delta[..., periodic] + math.pi) % (2 * math.pi) - math.pi
        dist = np.linalg.norm(delta, axis=-1)[:, branches]
        use = fold.valid[:, branches] & cell_valid[:, branches] & np.isfinite(dist)
        dist = np.where(use, dist, 0.0).max(axis=1)
        count = np.clip(np.ceil(dist / spacing).astype(np.int64), 1, MAX_RIB)
        edge_of = np.repeat(np.arange(edges.shape[0]), count)
        start = np.cumsum(count) - count
        j = np.arange(edge_of.size) - start[edge_of]
        u = (j / count[edge_of])[:, None]
        params = lo[edge_of] + (p_ok[edge_of] - lo[edge_of]) * u * u
        sol = plugin.solve(target, params)
        keep = sol.valid[:, branches] & cell_valid[edge_of][:, branches]
        limits = np.zeros_like(keep)
        limits[keep] = _feasible(robot, sol.q[:, branches][keep], collisions=False)
        free = limits.copy()
        free[limits] = _feasible(robot, sol.q[:, branches][limits])
        keep = rib_keep(limits & ~free, free, j, start)  # only collisions end a rib
        q = sol.q[:, branches][keep]
        rows, cols = np.nonzero(keep)
        parent = index(edges[edge_of[rows], 0], branches[cols])
        qs.append(q)
        parents.append(parent)
    if len(plugin.folds) >= 2 and grid.valid.ndim == 3:
        corner_q, corner_parent = _corners(plugin, robot, target, grid, index, spacing)
        qs.append(corner_q)
        parents.append(corner_parent)
    for par, groups in plugin.junctions(target):
        count = junction_points or max(8, math.ceil(2 * math.pi / spacing))
        circles = plugin.junction_points(target, par, count)
        loc = grid.index_of(par)
        near = np.round(loc).astype(np.intp)
        for g, group in enumerate(groups):
            if g >= circles.shape[0]:
                break
            parent = _nearest_valid(grid, index, near, group)
            if parent is None:
                continue
            q = circles[g]
            ok = _feasible(robot, q)
            qs.append(q[ok])
            parents.append(np.full(int(ok.sum()), parent, dtype=np.int64))
    extra_q, extra_parent = plugin.refine_points(target, grid, spacing)
    free = collision_filter(robot)
    if free is not None and len(extra_q):
        ok = free(extra_q)
        extra_q, extra_parent = extra_q[ok], extra_parent[ok]
    if len(extra_q):
        qs.append(extra_q)
        parents.append(extra_parent)
    q = np.concatenate(qs) if qs else np.zeros((0, robot.nq))
    parent = np.concatenate(parents).astype(np.int64) if parents else np.zeros(0, np.int64)
    return Refined(q, parent, spacing, crossings)


def _corners(plugin, robot, target, grid, index, spacing):
    """Polar samples around the points where two folds meet (r = 2 only).

    Near a corner p_c both margins vanish and the joints move like the square
    root of the distance, so points ``p_c + ρ·(cos φ, sin φ)`` with
    ``ρ = 2h·u²`` (u, φ uniform) are evenly spaced on the manifold.
    """
    shape = grid.valid.shape[:-1]
    steps = np.array([(a[-1] - a[0]) / max(a.size - 1, 1) for a in grid.axes])
    empty = np.zeros((0, robot.nq)), np.zeros(0, np.int64)
    near = []
    for k in range(len(plugin.folds)):
        edges = _crossings(grid, k)
        mark = np.zeros(math.prod(shape), dtype=bool)
        mark[edges.reshape(-1)] = True
        near.append(ndimage.binary_dilation(mark.reshape(shape), iterations=2))
    cand = np.flatnonzero(np.logical_and.reduce(near).reshape(-1) if near else [])
    if cand.size == 0:
        return empty
    x = _params(grid, cand)
    start = x.copy()
    pair = (0, 1)
    for _ in range(30):  # Newton on (m_0, m_1) = 0, finite-difference Jacobian
        m0 = plugin.solve(target, x).margins[:, pair]
        jac = np.empty((x.shape[0], 2, 2))
        for i in range(2):
            dx = np.zeros(2)
            dx[i] = 1e-7
            jac[:, :, i] = (plugin.solve(target, x + dx).margins[:, pair] - m0) / 1e-7
        det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
        det = np.where(np.abs(det) < 1e-300, np.inf, det)
        step0 = (jac[:, 1, 1] * m0[:, 0] - jac[:, 0, 1] * m0[:, 1]) / det
        step1 = (-jac[:, 1, 0] * m0[:, 0] + jac[:, 0, 0] * m0[:, 1]) / det
        x = x - np.stack([step0, step1], axis=1)
    res = np.abs(plugin.solve(target, x).margins[:, pair]).max(axis=1)
    ok = (res < 1e-10) & np.all(np.abs(x - start) <= 3 * steps, axis=1)
    if not ok.any():
        return empty
    corners = np.unique(np.round(x[ok], 9), axis=0)
    radius = 2.0 * float(steps.max())
    n_u = max(4, math.ceil(math.sqrt(radius) * 4 / spacing))
    rings = []
    for j in range(1, n_u + 1):  # ring j: radius ∝ (j/n_u)², about j·(2π/n_u)·… points
        count = max(8, math.ceil(2 * math.pi * j * 4 * math.sqrt(radius) / (n_u * spacing)))
        phi = np.linspace(0.0, 2 * math.pi, count, endpoint=False)
        rings.append(radius * (j / n_u) ** 2 * np.stack([np.cos(phi), np.sin(phi)], axis=1))
    disc = np.concatenate(rings)
    qs, parents = [], []
    for c in corners:
        sol = plugin.solve(target, c + disc)
        loc = np.round(grid.index_of(c)).astype(np.intp)
        for b in range(plugin.n_branches):
            parent = _nearest_valid(grid, index, loc, (b,))
            sel = sol.valid[:, b]
            if parent is None or not sel.any():
                continue
            q = sol.q[sel, b]
            q = q[_feasible(robot, q)]
            qs.append(q)
            parents.append(np.full(q.shape[0], parent, dtype=np.int64))
    if not qs:
        return empty
    return np.concatenate(qs), np.concatenate(parents)


def _nearest_valid(grid, index: _PointIndex, near: NDArray[np.intp], group) -> int | None:
    """Point index of a valid (cell, branch in group) closest to grid index ``near``."""
    shape = grid.valid.shape[:-1]
    valid_flat = index.valid_flat
    for radius in range(0, max(shape)):
        idx = []
        for c, n, closed in zip(near, shape, grid.closed, strict=True):
            offs = np.arange(c - radius, c + radius + 1)
            idx.append(np.mod(offs, n - 1) if closed and n > 1 else offs[(offs >= 0) & (offs < n)])
        mesh = np.meshgrid(*idx, indexing="ij")
        cells = np.ravel_multi_index(tuple(m.reshape(-1) for m in mesh), shape)
        for b in group:
            hit = cells[valid_flat[cells, b]]
            if hit.size:
                return int(index(hit[:1], np.array([b]))[0])
        if radius > 8:
            return None
    return None


def reference_set(
    plugin: SweepPlugin,
    robot,
    target: NDArray[np.float64],
    *,
    random_cells: int = 200_000,
    n: int = 1201,
    spacing: float | None = None,
    seed: int = 0,
) -> NDArray[np.float64]:
    """A dense reference set on the manifold, independent of the sweeps it judges.

    The union of (a) every branch at ``random_cells`` uniformly random swept
    values (not on any grid) and (b) a sweep at ``n`` per axis refined along
    its folds to ``spacing`` (default a quarter of that grid's step).

    Returns:
        Configurations, shape (R, n_joints).
    """
    from .grid import run_grid

    rng = np.random.default_rng(seed)
    lo = np.array([robot.lower[j] for j in plugin.swept])
    hi = np.array([robot.upper[j] for j in plugin.swept])
    params = rng.uniform(lo, hi, size=(random_cells, lo.size))
    sol = plugin.solve(target, params)
    rand = sol.q[sol.valid]
    grid = run_grid(plugin, robot, target, n)
    step = max((a[-1] - a[0]) / (a.size - 1) for a in grid.axes)
    ref = refine_folds(plugin, robot, target, grid, spacing=spacing or step / 4)
    out = np.concatenate([rand, grid.q, ref.q])
    return out[_feasible(robot, out)]


def coverage(
    reference: NDArray[np.float64], points: NDArray[np.float64], periodic
) -> dict[str, float]:
    """Coverage of ``points`` over ``reference``: max and 99th percentile distance [rad]."""
    d = coverage_distance(reference, points, periodic)
    return {"max": float(d.max()), "p99": float(np.quantile(d, 0.99)), "mean": float(d.mean())}
