"""The grid axis of the seeded ssik sweep: traced arcs cut into in-limit runs, joined at seeds.

:func:`cut_runs` checks every point of the densified arcs by FK, cuts each arc into
its runs inside the joint limits, joins runs that start or end at a seed (inside
the limits) into one piece (:func:`~scipy.sparse.csgraph.connected_components`),
and lays out each piece's points together, one empty cell after each piece, so
the grid graph's components are the pieces
(:class:`~smm_pin.sweep.ssik.seeded.SeededSweep`). :class:`SeededLayout` holds
the axis with its diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...kinematics.angles import wrap_to_pi
from .near_limits import ACCEPT_ERROR
from .trace import TracedLoops

__all__ = ["SeededLayout", "cut_runs"]


@dataclass
class SeededLayout:
    """The one grid axis of a seeded sweep at one trace step h, with its diagnostics.

    Attributes:
        traced: the loops as traced (:class:`~.trace.TracedLoops`, steps up to ``coarse``).
        q: the points of the axis (C, 7) [rad]: each piece's runs in turn, a NaN row
            (an empty cell) after each piece.
        valid: (C,) False on the empty cells.
        runs: each in-limit run's points in order (L, 7), wrapped.
        wide_steps: steps still wider than h after densifying (0: the promise holds).
        max_chord: the largest distance between consecutive points of a run [rad].
        max_step: the largest joint change between them [rad] (≤ ``max_chord``).
    """

    traced: TracedLoops
    q: NDArray[np.float64]
    valid: NDArray[np.bool_]
    runs: list[NDArray[np.float64]] = field(default_factory=list)
    wide_steps: int = 0
    max_chord: float = 0.0
    max_step: float = 0.0


def cut_runs(btask, within, traced: TracedLoops, keep, arcs: list[NDArray[np.float64]]):
    """The grid axis of the traced arcs: their in-limit runs, joined at shared seeds.

    Args:
        btask: the batched pose task (every point is checked by FK).
        within: the sweep's joint-limit filter (:func:`~smm_pin.sweep.grid.limit_fixer`;
            None: no bounded joint); it shifts bounded joints by 2π in place.
        traced: the :class:`~.trace.TracedLoops`.
        keep: the arcs of ``traced`` used (:meth:`~.trace.TracedLoops.one_way`).
        arcs: ``arcs[i]`` is arc ``keep[i]``, densified and refined (L, 7), unwrapped.

    Returns:
        ``(q, valid, runs, dropped)``: the axis points (C, 7) with a NaN row after each
        piece, their validity (C,), each in-limit run's points (L, 7), and how many
        points the FK check dropped.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    k = traced.seed_count
    sizes = np.array([arc.shape[0] for arc in arcs], dtype=int)
    q_all = wrap_to_pi(np.concatenate(arcs)) if arcs else np.zeros((0, 7))
    ok = btask.errors(q_all) <= ACCEPT_ERROR  # one batch for every arc
    dropped = int((~ok).sum())
    if within is not None and ok.any():
        sub = q_all[ok]
        inside = within(sub)  # shifts bounded joints by 2π in place
        q_all[ok] = sub
        ok[np.flatnonzero(ok)] = inside
    if not ok.any():
        return np.zeros((0, 7)), np.zeros(0, dtype=bool), [], dropped
    # the runs: maximal stretches of valid points inside one arc
    ends = np.cumsum(sizes)
    first = np.zeros(q_all.shape[0], dtype=bool)
    first[ends - sizes] = True
    last = np.zeros(q_all.shape[0], dtype=bool)
    last[ends - 1] = True
    begin = ok & (first | ~np.concatenate([[False], ok[:-1]]))
    stop = ok & (last | ~np.concatenate([ok[1:], [False]]))
    i0, i1 = np.flatnonzero(begin), np.flatnonzero(stop)
    arc = np.asarray(keep)[np.searchsorted(ends, i0, side="right")]
    node = k + np.arange(i0.size)
    # a run from an arc's first (last) point joins the arc's first (last) seed
    e_start = np.stack([node[first[i0]], traced.starts[arc[first[i0]]]], axis=1)
    tied = last[i1] & (traced.ends[arc] >= 0)
    e_end = np.stack([node[tied], traced.ends[arc[tied]]], axis=1)
    e = np.concatenate([e_start, e_end]).astype(np.int64)
    size = k + i0.size
    graph = coo_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(size, size))
    _, label = connected_components(graph, directed=False)
    # each piece's points together (runs in order), one empty cell after each piece
    run_of = np.cumsum(begin) - 1
    pts = np.flatnonzero(ok)
    lab = label[k:][run_of[pts]]
    order = np.argsort(lab, kind="stable")
    piece, slot = np.unique(lab[order], return_inverse=True)
    pos = np.arange(order.size) + slot
    q_out = np.full((order.size + piece.size, 7), np.nan)
    q_out[pos] = q_all[pts[order]]
    valid = np.zeros(q_out.shape[0], dtype=bool)
    valid[pos] = True
    runs = [q_all[a : b + 1] for a, b in zip(i0, i1, strict=True)]
    return q_out, valid, runs, dropped
