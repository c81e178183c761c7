"""The link check: two face-adjacent cells are one component only if M joins their points.

Face adjacency (:meth:`~smm_pin.ca.grid.CellGrid.face_components`) joins two
occupied cells whose representatives can be up to √(n + 3)·h apart, so two
components of M closer than that are counted as one (the Panda pose of seed 91,
:func:`tests.reference.random_reachable`: sheets 0.086 rad apart at cell 0.1, nine
components counted as five, ``complete: true``). The check decides every
link (a, b) on M itself, by a *descent on M* from a's representative towards b's:

    x ← Π(x + P(x) Δ),  Δ = b − x (wrap-aware),  P(x) = I − J⁺J (tangent projector),

with Π the Newton projection onto M and the tangent step capped at the link's
length. On the sheet that holds b the distance to b falls quadratically and the
walk reaches b (``‖Δ‖∞ ≤`` :data:`REACHED`): the link holds. On another sheet the
walk stops at the point of its own sheet nearest b, where Δ is normal to M (the
tangent part of Δ falls below :data:`NORMAL` ‖Δ‖, or no step of length ≥
:data:`STALLED` gets closer, while ``‖Δ‖∞ >`` :data:`REACHED`). Near a singular point
M bends sharply and a walk can stall at the bend on b's own sheet, so a stalled link is
walked back from b to a, and cut only when that walk stalls too. A
walk that does neither in :data:`ITERATIONS` steps (a singular point, a projection that
fails) is *undecided*: the link is kept, and the caller does not claim completeness. A
link with an end where the task Jacobian is rank-deficient (:data:`SINGULAR_RTOL`) is not
walked — M is no manifold there — and keeps face adjacency.

Cutting links can also break a component wrongly: a cell holds one representative,
so where another sheet passes through a cell occupied from the first, that sheet's
cells on either side link only to the foreign representative. So when the cut links
leave more pieces than face adjacency had, pairs of cells of different pieces within
:data:`REJOIN_CELLS` cell diagonals of each other (near a cut link) are checked the same
way, and pieces a walk joins are one component again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from ..kinematics.angles import wrapped_delta
from ..kinematics.batch_task import BLOCK_ROWS, BatchTask, newton_project

__all__ = [
    "ITERATIONS",
    "LinkCheck",
    "MAX_CORRECTION",
    "NORMAL",
    "REACHED",
    "REJOIN_CELLS",
    "SINGULAR_RTOL",
    "STALLED",
    "STEP_CELLS",
    "check_links",
    "descend",
]

#: Descent steps per link at most (halved steps included).
ITERATIONS = 40
#: The walk has reached b when every joint is this close to it [rad].
REACHED = 1e-7
#: The walk has stalled (on another sheet) when its step length falls below this [rad].
STALLED = 1e-9
#: The walk is at the point of its sheet nearest b when the tangent part of Δ is below
#: this fraction of ‖Δ‖ (on the sheet holding b, near b, Δ is nearly all tangent).
NORMAL = 1e-3
#: The projection may move the predicted point at most this fraction of the step (the
#: sagitta of a sheet over one step is ≈ κ·step²/2; farther: a jump to another sheet).
MAX_CORRECTION = 0.25
#: The walk's steps are at most this many cell sides (per joint): short against the gap
#: between two sheets the grid could not tell apart, so a projection cannot jump across.
STEP_CELLS = 0.5
#: Cells of different pieces closer than this many cell diagonals are checked again.
REJOIN_CELLS = 2.0

#: A link end whose task Jacobian has σ_min below this fraction of σ_max is singular (the
#: CA's own rank rule, :data:`smm_pin.ca.automaton.RANK_RTOL`).
SINGULAR_RTOL = 1e-4

#: Outcome codes of :func:`descend` (a singular link keeps face adjacency).
JOINED, CUT, UNDECIDED, SINGULAR = 0, 1, 2, 3


@dataclass(frozen=True)
class LinkCheck:
    """Outcome of :func:`check_links`.

    Attributes:
        labels: component label per cell (P,), in no particular order (the caller
            numbers them by size: :meth:`~smm_pin.ca.grid.CellGrid.size_order`).
        links: face links.
        walks: face links walked (a shortest spanning forest, then the links between the
            pieces its confirmed links leave).
        cut: face links whose walk ended on another sheet.
        undecided: walks (face and rejoin) that neither reached nor stalled.
        rejoin_checked: pairs of cells of different pieces checked after cutting.
        rejoined: those a walk joined.
    """

    labels: NDArray[np.int64]
    links: int
    walks: int
    cut: int
    undecided: int
    rejoin_checked: int
    rejoined: int


def descend(
    btask: BatchTask, a: NDArray[np.float64], b: NDArray[np.float64], *, cap: float
) -> NDArray[np.int64]:
    """Walk on M from each ``a`` towards ``b`` (module docstring); outcome per pair.

    A step is taken only if it brings the walk closer to b (Euclidean, wrap-aware);
    otherwise its length halves (near a singular point M curves sharply and a full
    tangent step overshoots). A length below :data:`STALLED` is a stall: no tangent
    step gets closer, the walk is at the point of its sheet nearest b.

    Args:
        btask: the batched task.
        a: starts on M, (L, n) [rad].
        b: goals on M, (L, n) [rad].
        cap: largest tangent step [rad] (per joint).

    Returns:
        :data:`JOINED`, :data:`CUT`, :data:`UNDECIDED` or :data:`SINGULAR` per pair, (L,).
    """
    if a.shape[0] > BLOCK_ROWS:  # pairs are independent: cache-sized blocks
        cuts = range(0, a.shape[0], BLOCK_ROWS)
        return np.concatenate(
            [descend(btask, a[i : i + BLOCK_ROWS], b[i : i + BLOCK_ROWS], cap=cap) for i in cuts]
        )
    periodic = btask.robot.periodic
    out = np.full(a.shape[0], UNDECIDED, dtype=np.int64)
    # at a singular end M is no manifold and the walk is undefined: face adjacency stands
    singular = _singular(btask, a) | _singular(btask, b)
    out[singular] = SINGULAR
    rows = np.flatnonzero(~singular)
    a = a[rows]
    x = np.array(a, dtype=float)
    scale = np.ones(a.shape[0])
    d = wrapped_delta(b[rows], x, periodic)
    dist = np.linalg.norm(d, axis=1)
    for _ in range(ITERATIONS):
        reached = np.abs(d).max(axis=1) <= REACHED
        out[rows[reached]] = JOINED
        keep = ~reached
        rows, x, d, dist, scale = rows[keep], x[keep], d[keep], dist[keep], scale[keep]
        if rows.size == 0:
            break
        _, jac = btask.residual_and_jacobian(x)
        gram = np.einsum("aij,akj->aik", jac, jac)
        jd = np.einsum("aij,aj->ai", jac, d)
        with np.errstate(all="ignore"):
            try:
                y = np.linalg.solve(gram, jd[..., None])[..., 0]
            except np.linalg.LinAlgError:  # a singular Jacobian in the block: least squares
                y = np.einsum("aij,aj->ai", np.linalg.pinv(gram), jd)
        t = d - np.einsum("aij,ai->aj", jac, y)
        size = np.abs(t).max(axis=1)
        length = scale * np.minimum(size, cap)
        bad = ~np.isfinite(size)
        # at the point of its sheet nearest b, Δ is normal to M: no tangent part left
        stalled = ~bad & ((length <= STALLED) | (size <= NORMAL * dist))
        out[rows[stalled]] = CUT
        go = ~bad & ~stalled
        rows, x, d, dist, scale = rows[go], x[go], d[go], dist[go], scale[go]
        t, length, size = t[go], length[go], size[go]
        if rows.size == 0:
            break
        pred = x + t * (length / size)[:, None]
        proj = newton_project(btask, pred, max_iter=20, clip=False)
        d_new = wrapped_delta(b[rows], proj.q, periodic)
        dist_new = np.linalg.norm(d_new, axis=1)
        # a correction larger than a fraction of the step is a jump to another sheet
        jump = np.abs(wrapped_delta(proj.q, pred, periodic)).max(axis=1) > MAX_CORRECTION * length
        better = proj.converged & ~jump & (dist_new < dist)
        x[better], d[better], dist[better] = proj.q[better], d_new[better], dist_new[better]
        scale = np.where(better, np.minimum(1.0, 2.0 * scale), 0.5 * scale)
    return out


def _singular(btask: BatchTask, q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Rows where the task Jacobian is rank-deficient: σ_min < :data:`SINGULAR_RTOL` σ_max."""
    if q.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    _, jac = btask.residual_and_jacobian(q)
    ev = np.linalg.eigvalsh(np.einsum("aij,akj->aik", jac, jac))  # σ², ascending
    return ~(ev[:, 0] > (SINGULAR_RTOL**2) * ev[:, -1])


def _labels(n_cells: int, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> NDArray[np.int64]:
    """Connected components of the links, without the size order."""
    graph = coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n_cells,) * 2)
    return connected_components(graph, directed=False)[1]


def _both_ways(
    btask: BatchTask, a: NDArray[np.float64], b: NDArray[np.float64], *, cap: float
) -> NDArray[np.int64]:
    """:func:`descend` from a towards b, and from b towards a where that walk cut the link.

    The descent is not symmetric: near a singular point M bends sharply, and the walk
    from one end can stall at the bend (the nearest point of its sheet to the goal)
    while the walk from the other end reaches it (the Panda pose of seed 14,
    :func:`tests.reference.random_reachable`, conditioning ≈ 5e-4: one curve cut in
    two, nine components for eight, ``complete: true``). A walk that arrives is a
    chain on M, so either direction joining joins; a link is cut only when both stall.
    """
    out = descend(btask, a, b, cap=cap)
    back = np.flatnonzero(out == CUT)
    if back.size:
        again = descend(btask, b[back], a[back], cap=cap)
        out[back[again != CUT]] = again[again != CUT]
    return out


def check_links(
    btask: BatchTask,
    q: NDArray[np.float64],
    links: tuple[NDArray[np.int64], NDArray[np.int64]],
    side: NDArray[np.float64],
) -> LinkCheck:
    """Labels of the cells under the face links M confirms (module docstring).

    Args:
        btask: the batched task.
        q: the cells' representatives (P, n) [rad].
        links: face-adjacent pairs of cells (rows, cols), each (L,).
        side: cell side per joint (n,) [rad].

    Returns:
        The :class:`LinkCheck`.
    """
    from ..components.neighbors import WrappedKDTree

    rows, cols = links
    p = q.shape[0]
    cap = STEP_CELLS * float(np.min(side))
    before = _labels(p, rows, cols)
    # first the links of a shortest spanning forest, then every link between the pieces
    # the confirmed ones leave: links inside a confirmed piece cannot change the labels
    length = np.linalg.norm(wrapped_delta(q[rows], q[cols], btask.robot.periodic), axis=1)
    forest = minimum_spanning_tree(coo_matrix((length + 1e-12, (rows, cols)), shape=(p, p)))
    fr, fc = forest.nonzero()
    first = _both_ways(btask, q[fr], q[fc], cap=cap)
    ok = first != CUT
    pieces = _labels(p, fr[ok], fc[ok])
    walked = np.isin(
        np.minimum(rows, cols) * p + np.maximum(rows, cols),
        np.minimum(fr, fc) * p + np.maximum(fr, fc),
    )
    across = (pieces[rows] != pieces[cols]) & ~walked
    second = _both_ways(btask, q[rows[across]], q[cols[across]], cap=cap)
    ok2 = second != CUT
    kept_r = np.concatenate([fr[ok], rows[across][ok2]])
    kept_c = np.concatenate([fc[ok], cols[across][ok2]])
    raw = _labels(p, kept_r, kept_c)
    walks = int(fr.size + second.size)
    cut = int(np.count_nonzero(~ok) + np.count_nonzero(~ok2))
    undecided = int(np.count_nonzero(first == UNDECIDED) + np.count_nonzero(second == UNDECIDED))
    checked = rejoined = 0
    if raw.max(initial=-1) > before.max(initial=-1):  # a cut left more pieces: rejoin walks
        radius = REJOIN_CELLS * float(np.linalg.norm(side))
        ends = np.unique(np.concatenate([fr[~ok], fc[~ok], rows[across][~ok2], cols[across][~ok2]]))
        tree = WrappedKDTree(q, btask.robot.periodic)
        # only cells near a cut link can be split from their own sheet by it
        balls = tree.query_ball_point(q[ends], 2.0 * radius)
        near = np.unique(np.concatenate([np.asarray(v, dtype=np.int64) for v in balls]))
        pairs = WrappedKDTree(q[near], btask.robot.periodic).query_pairs(radius)
        i, j = near[pairs[:, 0]], near[pairs[:, 1]]
        cand = (raw[i] != raw[j]) & (before[i] == before[j])
        i, j = i[cand], j[cand]
        checked = int(i.size)
        if checked:
            out = _both_ways(btask, q[i], q[j], cap=cap)
            undecided += int(np.count_nonzero(out == UNDECIDED))
            join = out == JOINED
            rejoined = int(np.count_nonzero(join))
            raw = _labels(p, np.concatenate([kept_r, i[join]]), np.concatenate([kept_c, j[join]]))
    return LinkCheck(
        labels=raw.astype(np.int64),
        links=int(rows.size),
        walks=walks,
        cut=cut,
        undecided=undecided,
        rejoin_checked=checked,
        rejoined=rejoined,
    )
