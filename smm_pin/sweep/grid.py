"""The raw grid sweep: N values per swept joint, every branch of every cell, chunk by chunk.

:func:`run_grid` is the first half of the sweep (:func:`~smm_pin.sweep.driver.sweep`
clusters what it returns; :func:`~smm_pin.sweep.refine.refine_folds` runs it again
on coarse grids); :func:`sweep_bytes` estimates its peak memory before it starts;
:func:`limit_fixer` is the joint-limit filter both the driver and the ssik plugin
apply to closed-form solutions.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter
from .collisions import collision_check, collision_filter
from .plugin import SweepPlugin

__all__ = ["SweepGrid", "limit_fixer", "run_grid", "sweep_bytes"]


class SweepGrid:
    """The raw grid sweep: points, and per-cell validity and fold flags for clustering.

    Attributes:
        q: points, shape (P, n), grid order.
        valid: shape (*grid, B), True where a branch gave a point.
        fold_ok: shape (*grid, K), True where fold margin k holds.
        axes: swept joint values per axis [rad].
        closed: per axis, True for a full turn with both ends included.
        solved_cells: cells where the plugin found a solution.
        colliding: solutions dropped because they collide (0 without a collision model).
        clearance: with a collision model, the clearance [m] and closest pair of each
            point, ``(distance (P,), pair (P,))`` (``record_collisions``); else None.
    """

    def __init__(self, q, valid, fold_ok, axes, closed) -> None:
        self.q = q
        self.valid = valid
        self.fold_ok = fold_ok
        self.axes = axes
        self.closed = closed
        self.solved_cells = 0
        self.colliding = 0
        self.clearance = None

    def index_of(self, params) -> NDArray[np.float64]:
        """Fractional grid indices of swept joint values, shape (r,) (axes may be non-uniform)."""
        out = []
        for v, a, c in zip(np.asarray(params, dtype=float), self.axes, self.closed, strict=True):
            lo, step = a[0], (a[-1] - a[0]) / max(a.size - 1, 1)
            if c:
                v = lo + np.mod(v - lo, a[-1] - a[0])
            out.append(float(np.interp(v, a, np.arange(a.size))) if step > 0 else 0.0)
        return np.array(out)


def limit_fixer(
    robot, skip: Sequence[int] = ()
) -> Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None:
    """A filter for bounded joints (None when every joint is periodic).

    A bounded revolute joint's angle may sit in its range only after a turn of
    2π (limits such as [0, 4]); the filter shifts it in place when that helps.

    Args:
        robot: the robot (limits, periodic flags, joint kinds).
        skip: joints whose limits the filter ignores (left as they are).
    """
    bounded = np.flatnonzero(~robot.periodic)
    bounded = bounded[~np.isin(bounded, np.asarray(skip, dtype=int))]
    if bounded.size == 0:
        return None
    lo, hi = robot.lower[bounded], robot.upper[bounded]
    revolute = np.array([robot.joint_kinds[j] == "revolute" for j in bounded])

    def within(q: NDArray[np.float64]) -> NDArray[np.bool_]:
        sub = q[..., bounded]
        for sign in (1.0, -1.0):
            shifted = sub + sign * 2.0 * math.pi
            better = revolute & (sub < lo) if sign > 0 else revolute & (sub > hi)
            better = better & (shifted >= lo) & (shifted <= hi)
            sub = np.where(better, shifted, sub)
        q[..., bounded] = sub
        return np.all((sub >= lo - 1e-12) & (sub <= hi + 1e-12), axis=-1)

    return within


def run_grid(
    plugin: SweepPlugin,
    robot,
    target: NDArray[np.float64],
    n: int,
    *,
    chunk_cells: int = 1 << 18,
    progress: bool = False,
    collisions: bool = True,
    clearance: bool = True,
) -> SweepGrid:
    """Sweep the plugin's joints over an N-per-axis grid, chunk by chunk.

    Args:
        plugin: the closed form.
        robot: the robot (ranges, periodic flags, limits).
        target: the task target.
        n: grid points per swept joint, both ends included.
        chunk_cells: cells per chunk (whole rows of the first axis).
        progress: show a tqdm bar on stderr.
        collisions: drop colliding solutions when the robot has a collision model
            (False: keep them, as for the memory estimate).
        clearance: also compute the clearance and closest pair of every kept
            solution (``grid.clearance``); False: only the free/colliding verdict,
            ≈ 100× cheaper (a finder that does not record clearance).

    Returns:
        The raw sweep.
    """
    axes, closed = plugin.grid_axes(robot, n)
    shape = tuple(a.size for a in axes)
    nb, nj, nk = plugin.n_branches, robot.nq, len(plugin.folds)
    row_cells = math.prod(shape[1:])
    cells = math.prod(shape)
    rows_per_chunk = max(1, chunk_cells // max(row_cells, 1))
    # Upper bound on the points; pages never written are never resident.
    try:
        buf = np.empty(cells * nb * nj)
    except MemoryError as err:
        gb = cells * nb * nj * 8 / 2**30
        raise InvalidParameter("n", n, f"a grid whose points fit in memory ({gb:.0f} GB)") from err
    valid_cell = np.zeros(cells, dtype=bool)
    per_branch = None  # (cells, B), only once some cell has invalid branches
    fold_ok = np.zeros((nk, cells), dtype=bool)
    within = limit_fixer(robot)
    screen = None
    if collisions and clearance:
        screen = collision_check(robot)
    elif collisions and (verdict := collision_filter(robot)) is not None:

        def screen(q, verdict=verdict):  # the verdict only: no distances
            return verdict(q), None, None

    colliding = 0
    kept_clearance: list[tuple[NDArray, NDArray]] = []  # per chunk, of the kept points
    starts = range(0, shape[0], rows_per_chunk)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=shape[0], unit="row", desc=f"sweep N={n}", leave=False)
    p = n_cells = 0
    for r0 in starts:
        r1 = min(r0 + rows_per_chunk, shape[0])
        out = buf[p * nj :]
        sol = plugin.solve_grid(target, (axes[0][r0:r1], *axes[1:]), out=out)
        c0 = r0 * row_cells
        q, ok = sol.q, np.asarray(sol.valid, dtype=bool)
        if within is not None and q.size:
            ok = ok & within(q)
        inside = None
        if screen is not None and ok.any():  # after the limits: only in-limit solutions
            inside = q[ok]
            free, dist, pair = screen(inside)  # the clearance of inside[free], in order
            if dist is not None:
                kept_clearance.append((dist, pair))
            colliding += int(ok.sum() - free.sum())
            kept = np.zeros_like(ok)
            kept[ok] = free
            ok, inside = kept, inside[free]
        k = int(ok.sum())
        dest = buf[p * nj : (p + k) * nj].reshape(k, nj)
        if ok.all():
            if k and q.ctypes.data != dest.ctypes.data:  # the plugin did not write in place
                dest[...] = q.reshape(-1, nj)
        else:
            dest[...] = q[ok] if inside is None else inside
        where = c0 + sol.cells
        if ok.all():
            valid_cell[where] = True
            if per_branch is not None:
                per_branch[where] = True
        else:
            if per_branch is None:
                per_branch = np.repeat(valid_cell[:, None], nb, axis=1)
            per_branch[where] = ok
            valid_cell[where] = ok.any(axis=1)
        n_cells += int(sol.cells.size)
        if nk:
            fold_ok[:, c0 : r1 * row_cells] = sol.fold_ok
        p += k
        del sol, q, out
        if bar is not None:
            bar.update(r1 - r0)
    if bar is not None:
        bar.close()
    points = buf[: p * nj].reshape(p, nj)
    # Every branch shares its cell's validity unless joint limits cut some: a broadcast
    # view then stands for the (cells, B) mask without storing it.
    valid = (
        per_branch if per_branch is not None else np.broadcast_to(valid_cell[:, None], (cells, nb))
    )
    grid = SweepGrid(
        points,
        valid.reshape(*shape, nb),
        np.moveaxis(fold_ok.reshape(nk, *shape), 0, -1),
        axes,
        closed,
    )
    grid.solved_cells = n_cells
    grid.colliding = colliding
    if screen is not None and clearance:
        empty = (np.zeros(0), np.zeros(0, dtype=np.int64))
        grid.clearance = tuple(np.concatenate(a) for a in zip(empty, *kept_clearance, strict=True))
    return grid


def sweep_bytes(plugin: SweepPlugin, robot, target: NDArray[np.float64], n: int) -> float:
    """Estimated peak memory of a sweep with grid clustering at N = n [bytes].

    The cells are the product of the plugin's axis sizes at N = n
    (:meth:`~SweepPlugin.grid_axes`). The points P are estimated from a coarse
    sweep (N = 33: the fraction of cell-branches with a solution, times the cells
    and branches at N = n, plus
    10 %; skipped when the bound with every branch valid is under 64 MB). The
    peak holds the points and their labels, P (8 n_joints + 8) bytes,
    and per cell the validity, fold and label arrays, (1 + K + 5 B) bytes for B
    branches and K folds (measured at N = 6000: 3.1 GB; this gives 3.6 GB).
    """
    nb, nk = plugin.n_branches, len(plugin.folds)
    coarse = 33
    if n <= coarse:
        return 0.0
    # the axes' own sizes: a plugin may add values to N (ssik's exact t axis)
    cells = float(math.prod(a.size for a in plugin.grid_axes(robot, n)[0]))
    upper = cells * nb * (8 * robot.nq + 8) + cells * (1 + nk + 5 * nb)  # every branch valid
    if upper < 2**26:  # 64 MB: no need to estimate (an r = 1 sweep)
        return upper
    # without the collision filter: fewer points with it, so this bounds them
    small = run_grid(plugin, robot, target, coarse, collisions=False)
    fill = small.q.shape[0] / (math.prod(small.valid.shape[:-1]) * nb)
    points = min(1.0, 1.1 * fill) * cells * nb
    return points * (8 * robot.nq + 8) + cells * (1 + nk + 5 * nb)
