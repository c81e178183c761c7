"""The cellular automaton (Wu, Zhao & Xie 2023): occupied cells propagate along the manifold.

State: a cell of the :class:`~smm_pin.ca.grid.CellGrid` is *occupied* when it
holds a certified point of the manifold M: a configuration q inside the closed
cell with ‖f(q)‖ ≤ ``tol`` (Newton-converged; its :meth:`Task.error` ≤ 10 tol).
That point is the cell's representative. Only occupied cells and the cells
tested (visited) are stored, in hash maps keyed by int64 cell keys
(:class:`~smm_pin.ca.keyset.KeyMap`).

Transition rule (the automaton's evolution): a generic r-dimensional M enters
a neighbouring cell only through a shared (n−1)-face — passing through a
lower-dimensional face (an edge or corner of the grid) is non-generic, it
happens at isolated points of M at most — so the cells M meets form a
face-connected set per component. Hence for each occupied cell C and each of
its 2n face neighbours C' not yet occupied (:mod:`smm_pin.ca.faces`):

1. *Cheap linear bound.* With x the representative and P(x) = I − J⁺J the
   projector onto the tangent space, the tangent plane T = x + range P meets
   the face plane {q_i = b} in an (r−1)-flat. The face is kept as a candidate
   only when that flat meets the face enlarged by ``margin`` cell sides in the
   other coordinates (exact interval test for r = 1 and r = 2, a distance
   bound for r ≥ 3). The margin covers the deviation ½κd² of M from T over the
   cell (d ≤ one diagonal, √n·h): with the default 0.5 that holds for radii of
   curvature 1/κ ≥ n·h (0.25 rad for dh5 at h = 0.05). A false candidate costs
   one Newton solve; a face missed where M curves more sharply is usually
   entered from another side (the cell is found later); against the N = 300
   sweep at the paper's target every sweep point's cell is found (h = 0.1, 0.05).
2. *Occupancy test.* Batched pseudo-inverse Newton (step ≤ half a diagonal,
   at most two diagonals from the start) projects the candidate's start — the
   middle of the flat's segment inside the face, so thin clipped corners are
   entered — onto M ∩ {q_i = b}, holding q_i on the face plane. A converged
   point p lies on that plane, so it is in the closures of both cells on
   either side of it where it landed (C and C' when it stays on the face);
   both are occupied with p as representative.

   Tolerances. Residual: ‖f(p)‖ ≤ ``tol`` = 1e-12 by default; Newton converges
   quadratically, so this costs about one step more than 1e-9 and leaves three
   orders of magnitude below the 1e-9 m a result must meet (every
   representative's error is evaluated again at the end: ``max_residual``).
   Membership: no geometric tolerance is needed — p_i *is* the face plane and
   the other coordinates are binned by ``floor``, so p lies in its closed cell
   up to rounding (checked within 1e-9 rad by :meth:`CellGrid.contains`).

Evolution stops when no occupied cell is left unprocessed (or at
``max_cells``). Components are the face-adjacency components of the occupied
cells (wrap-around aware; :meth:`CellGrid.face_links`) whose links M confirms:
points of two face-adjacent cells are up to √(n + 3)·h apart, so face adjacency
alone would join two manifolds closer than that; :mod:`smm_pin.ca.links` walks on
M between the two points and cuts the links no walk joins (every round, before
the hits are counted).

Collisions (a collision model on the robot, ``robot.collisions``): a converged
seed or face point that collides (:meth:`CollisionModel.is_free` false) occupies
no cell, so a cell is occupied only with a collision-free representative and
the automaton never propagates from a colliding one; a cell it reaches only
through collisions stays empty (it may still be occupied from another face
with a free point). Seed hits count collision-free seeds only, so ``complete``
and the unseen mass speak of the components of the collision-free part of the
manifold, resolved to about a cell (:data:`COLLISION_BOUND`).

Seeds come from :mod:`smm_pin.ca.seeding`, in rounds until the stopping rule of
:mod:`smm_pin.ca.stopping` holds (box, limit faces, face pairs). Singular components — sets on
which J is rank-deficient everywhere, like dh5's isolated circle at
[0, 0, 0.5] — are occupied like any other (Newton converges onto them, only
more slowly) and flagged ``singular`` with their numerical rank.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..components.unseen import DEFAULT_UNSEEN_BOUND, completeness_summary
from ..exceptions import InvalidParameter
from ..kinematics.batch_task import BatchTask
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from ..validation import check_covered_dimension, check_memory
from .faces import face_starts, face_tests, tangent_projectors
from .grid import CellGrid
from .keyset import KeyMap, OccupiedCells
from .links import check_links
from .seeding import project_seeds
from .stopping import (
    BOX,
    LOCAL,
    MAX_REEXAMINED,
    PAIRS,
    SeedPlan,
    bound_statement,
    stopping_verdict,
    top_up_size,
)

__all__ = [
    "COLLISION_BOUND",
    "DEFAULT_SEEDS",
    "RANK_RTOL",
    "SEED_BYTES_PER_COORDINATE",
    "cellular_automata",
]

#: Relative threshold of the numerical rank: singular values σ_i > RANK_RTOL · σ_1 count.
#: Regular dh5 points have σ_min/σ_1 ≥ 5e-3 at [0, 0, 0.5]; the singular circle's
#: certified points (residual ≤ 1e-12, so ~1e-6 rad off it) have ≤ 1e-6.
RANK_RTOL = 1e-4
#: Peak memory of the seed sample and its projection per seed coordinate [bytes]: up to
#: 1.5 S samples, index grids, copies and projections, ≈ 15 float64 arrays of S × n
#: (measured: S = 10⁶ on dh5 peaks ≈ 0.5 GB above the start).
SEED_BYTES_PER_COORDINATE = 120
#: Box samples of a full seeding round, wherever the automaton runs (``smm ca``, the finder
#: of the hybrid and of ``atlas --all-components``, maps): one rule, one budget (issue 19).
DEFAULT_SEEDS = 4096
#: What ``complete`` means with a collision model (``info["complete_bound"]``).
COLLISION_BOUND = (
    "components of the collision-free set, at cell resolution: seeds and face points that "
    "collide occupy no cell, so the automaton does not propagate through colliding cells; "
    "two free parts separated by a colliding band thinner than about one cell may be one"
)


def _component_ranks(
    btask: BatchTask, q: NDArray[np.float64], labels: NDArray[np.int64], n_comp: int
) -> list[int]:
    """Largest numerical rank of the task Jacobian over (up to 64 of) each component's points.

    Numerical rank: the number of singular values σ_i > RANK_RTOL · σ_1.
    """
    ranks = []
    for k in range(n_comp):
        rows = np.nonzero(labels == k)[0]
        rows = rows[np.linspace(0, rows.size - 1, min(rows.size, 64)).astype(np.intp)]
        _, jac = btask._soa(np.ascontiguousarray(q[rows].T))
        sv = np.linalg.svd(np.moveaxis(jac, -1, 0), compute_uv=False)
        ranks.append(int((sv > RANK_RTOL * sv[:, :1]).sum(axis=1).max()))
    return ranks


def cellular_automata(
    task: Task,
    *,
    cell: float | ArrayLike = 0.05,
    seeds: int = DEFAULT_SEEDS,
    seed: int = 0,
    max_cells: int = 2_000_000,
    margin: float = 0.5,
    batch: int = 1024,
    tol: float = 1e-12,
    unseen_bound: float = DEFAULT_UNSEEN_BOUND,
    max_rounds: int = 8,
    limit_share: float = 0.25,
    progress: bool = False,
    record_clearance: bool = True,
) -> ManifoldSet:
    """Every self-motion manifold inside the joint box, by cellular-automaton grid search.

    Seeding runs in rounds, each projecting samples of the strata whose part of the
    stopping rule still fails (the box, every joint-limit face, face pairs for r ≥ 2;
    :mod:`smm_pin.ca.stopping`), occupying their cells and evolving the automaton until
    no new cell is found; every converged sample is a *hit* on its cell's component.
    ``complete`` is true only when the rule holds (bound: ``info["complete_bound"]``)
    within ``max_rounds`` and the ``max_cells`` cap was not hit.

    Args:
        task: the task (position, pose or axis) on any URDF robot.
        cell: cell side h [rad], or one per joint (n,) (each side is shrunk so the
            joint's range is an integer number of cells; prismatic joints in m).
        seeds: stratified box samples per round (see :mod:`smm_pin.ca.seeding`); a
            round that only tops up the hits is smaller (:func:`top_up_size`).
        seed: random seed of the sample.
        max_cells: stop after this many occupied cells (``info["complete"]`` False).
        margin: enlargement of a face, in cell sides, for the linear candidate bound.
        batch: occupied cells processed per vectorised block.
        tol: residual tolerance of every representative [m / rad].
        unseen_bound: bound on the Good–Turing unseen mass for ``complete``, in (0, 1).
        max_rounds: seeding rounds at most (the budget: each round draws at most
            ``seeds`` box samples, m per face and m face-pair samples, m = ⌈3 / bound⌉).
        limit_share: face samples per face and round at least, as a fraction of
            ``seeds`` spread over the faces (the rule's m per face usually dominates).
        progress: show a tqdm progress bar on stderr.
        record_clearance: with a collision model, record every point's clearance
            (:func:`~smm_pin.collision.record.record_collisions`, one distance query
            per point); False: record only that every point was checked free
            (:func:`~smm_pin.collision.record.record_checked_free`), as the hybrid's
            finder does.

    Returns:
        A :class:`ManifoldSet` with method ``"ca"``: one representative per
        occupied cell (``q``), face-adjacency component labels, ``info`` with
        ``cells_visited``, ``cells_occupied``, ``components``,
        ``cells_per_second``, the seeding figures, the completeness fields
        (``complete``, ``component_hits``, ``samples``, ``unseen_mass``,
        ``unseen_bound``, ``seed_rounds``, ``component_singular``,
        ``component_rank``, ``empty_reason`` when empty), and ``arrays["cells"]``
        (P, n) int64 cell indices (row i is the cell of ``q[i]``). With a collision
        model on the robot: ``info["seeds_colliding"]``, ``info["face_points_colliding"]``,
        ``info["complete_bound"]`` and the fields of
        :func:`~smm_pin.collision.record.record_collisions` (``arrays["clearance"]``,
        ``arrays["closest_pair"]``, ``info["collision_pairs"]``, ``info["collisions"]``).
    """

    def integer(v: object) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    def number(v: object) -> bool:
        return isinstance(v, (int, float, np.number)) and bool(np.isfinite(v))

    for name, value, ok, valid in (
        ("seeds", seeds, integer(seeds) and seeds >= 1, "an integer >= 1"),
        ("seed", seed, integer(seed), "an integer"),
        ("max_cells", max_cells, integer(max_cells) and max_cells >= 1, "an integer >= 1"),
        ("batch", batch, integer(batch) and batch >= 1, "an integer >= 1"),
        ("margin", margin, number(margin) and margin >= 0, "a finite number >= 0 [cell sides]"),
        ("tol", tol, number(tol) and 0 < tol <= 1e-9, "a number in (0, 1e-9] [m / rad]"),
        (
            "unseen_bound",
            unseen_bound,
            number(unseen_bound) and 0 < unseen_bound < 1,
            "a number in (0, 1)",
        ),
        ("max_rounds", max_rounds, integer(max_rounds) and max_rounds >= 1, "an integer >= 1"),
        (
            "limit_share",
            limit_share,
            number(limit_share) and 0 <= limit_share <= 1,
            "a number in [0, 1]",
        ),
        ("record_clearance", record_clearance, isinstance(record_clearance, bool), "True or False"),
    ):
        if not ok:
            raise InvalidParameter(name, value, valid)
    check_covered_dimension(task, "the cellular automaton")
    t_start = time.perf_counter()
    min_hits = math.ceil(3.0 / unseen_bound)
    robot = task.robot
    # the seed sample and its projections: about SEED_BYTES_PER_COORDINATE per coordinate
    need = float(seeds) * robot.nq * SEED_BYTES_PER_COORDINATE
    check_memory(f"a seed sample of {seeds:,} points", need, "use fewer seeds", "seeds")
    btask = BatchTask(task)
    grid = CellGrid(robot, cell)
    n, r = robot.nq, robot.nq - task.dim
    rng = np.random.default_rng(seed)
    plan = SeedPlan(robot, r, int(seeds), min_hits, float(limit_share))
    seed_strata = np.zeros(0, dtype=np.int64)  # the stratum of every converged sample
    seed_q, seed_held = np.zeros((0, n)), np.zeros((0, n), dtype=bool)
    reexamined: set[int] = set()  # rows of singleton hits re-examined
    local = None  # the next round's re-examination starts
    faces_on = pairs_on = True
    n_local = found_unseen = 0
    verdict: dict = {}
    cells = OccupiedCells(grid)
    visited = KeyMap()
    step, reach = 0.5 * grid.diagonal, 2.0 * grid.diagonal
    mu = margin * grid.side
    axes = np.repeat(np.arange(n), 2)  # the 2n faces: (axis, side) pairs
    sides = np.tile([-1, 1], n)
    n_tests = n_iters = 0
    head = 0  # cells[head:size] are occupied and not yet processed: the frontier
    seed_keys = np.zeros(0, dtype=np.int64)  # the cell of every converged sample
    n_samples = 0
    best_error = np.inf
    rounds = 0
    round_seeds = int(seeds)  # box samples of the next round
    summary: dict = {}
    labels = np.zeros(0, dtype=np.int64)
    link = None
    collisions = robot.collisions  # None: no collision checks
    n_seed_colliding = n_rep_colliding = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=None, unit="cell", file=sys.stderr, desc="ca", dynamic_ncols=True)
    while True:
        rounds += 1
        starts, held, ids = plan.draw(rng, round_seeds, faces_on, pairs_on)
        if local is None and not starts.shape[0]:
            rounds -= 1
            break  # nothing left to draw (every part of the rule met, nothing to re-examine)
        if local is not None:  # re-examination of singletons: not counted as hits
            starts = np.concatenate([starts, local[0]])
            held = np.concatenate([held, local[1]])
            ids = np.concatenate([ids, np.full(local[0].shape[0], LOCAL, dtype=np.int64)])
            n_local += local[0].shape[0]
        sp = project_seeds(btask, starts, tol=tol, fixed=held)
        n_samples += starts.shape[0]
        if sp.error.size:
            best_error = min(best_error, float(np.nanmin(sp.error)))
        good = sp.converged & robot.within_limits(sp.q)
        if collisions is not None and good.any():  # a colliding seed is not a hit
            before = int(good.sum())
            good[good] = collisions.is_free(sp.q[good])
            n_seed_colliding += before - int(good.sum())
        # a hair past a limit (within within_limits' 1e-9) is clamped onto it
        q_seed = np.where(robot.periodic, sp.q[good], np.clip(sp.q[good], robot.lower, robot.upper))
        seed_idx = grid.index(q_seed)
        cells.add(seed_idx, q_seed)
        seed_keys = np.concatenate([seed_keys, grid.key(seed_idx)])
        seed_strata = np.concatenate([seed_strata, ids[good]])
        seed_q = np.concatenate([seed_q, q_seed])
        seed_held = np.concatenate([seed_held, held[good]])
        visited.add(grid.key(seed_idx))
        while head < cells.size and cells.size < max_cells:
            rows = np.arange(head, min(head + batch, cells.size))
            head = rows[-1] + 1
            idx = cells.idx[rows]
            x = grid.local(cells.q[rows], idx)
            _, jac = btask._soa(np.ascontiguousarray(x.T))
            with np.errstate(all="ignore"):  # singular cells: flagged, never candidates
                proj, singular = tangent_projectors(jac)
            # every (cell, face) pair whose neighbour is inside the box and not occupied
            src = np.repeat(np.arange(rows.size), 2 * n)
            ax = np.tile(axes, rows.size)
            sd = np.tile(sides, rows.size)
            nb = idx[src].copy()
            f_rows = np.arange(src.size)
            nb[f_rows, ax] += sd
            k_max = grid.shape[ax]
            inside = np.where(
                grid.periodic[ax], k_max > 1, (nb[f_rows, ax] >= 0) & (nb[f_rows, ax] < k_max)
            )
            nb[f_rows, ax] %= k_max
            nb_keys = grid.key(nb)
            todo = np.nonzero(inside & ~cells.keys.contains(nb_keys))[0]
            src, ax, sd, nb, nb_keys = src[todo], ax[todo], sd[todo], nb[todo], nb_keys[todo]
            lo = grid.cell_lower(idx[src])
            plane = lo[np.arange(src.size), ax] + np.where(sd > 0, grid.side[ax], 0.0)
            with np.errstate(all="ignore"):
                cand, st = face_starts(
                    x[src], lo, proj[:, :, src], singular[src], ax, plane, grid.side, mu, r, reach
                )
            if cand.any():
                c = np.nonzero(cand)[0]
                visited.add(nb_keys[c])
                found, reps, iters = face_tests(
                    btask,
                    grid,
                    st[c],
                    ax[c],
                    idx[src[c], ax[c]],
                    nb[c, ax[c]],
                    tol=tol,
                    step=step,
                    reach=reach,
                )
                n_tests += c.size
                n_iters += iters
                if collisions is not None and reps.shape[0]:  # a colliding point occupies nothing
                    # a point is checked only if it could occupy a cell (one of its two cells
                    # is still empty); the others would be dropped by cells.add anyway
                    half = reps.shape[0] // 2
                    empty = ~cells.keys.contains(grid.key(found))
                    check = empty[:half] | empty[half:]
                    free = np.ones(half, dtype=bool)
                    free[check] = collisions.is_free(reps[:half][check])
                    ok = np.tile(free, 2)
                    n_rep_colliding += int(half - free.sum())
                    found, reps = found[ok], reps[ok]
                cells.add(found, reps)
                visited.add(grid.key(found))
            if bar is not None:
                bar.update(rows.size)
                bar.set_postfix(occupied=cells.size, frontier=cells.size - head, refresh=False)
        keys_now = grid.key(cells.idx[: cells.size])
        link = check_links(btask, cells.q[: cells.size], grid.face_links(keys_now), grid.side)
        labels = grid.size_order(keys_now, link.labels)
        n_comp = int(labels.max()) + 1 if labels.size else 0
        order_now = np.argsort(keys_now)
        hit_rows = order_now[np.searchsorted(keys_now[order_now], seed_keys)]
        seed_comp = labels[hit_rows] if seed_keys.size else np.zeros(0, dtype=np.int64)
        counted = seed_strata != LOCAL
        hits = np.bincount(seed_comp[counted], minlength=n_comp)
        summary = completeness_summary(hits, bound=unseen_bound)
        verdict = stopping_verdict(plan, seed_comp[counted], seed_strata[counted], n_comp,
                                   unseen_bound)  # fmt: skip
        summary["unseen_mass"] = verdict["unseen_mass"]
        # components only the re-examination found: the strata missed mass there
        unseen = int(np.count_nonzero(hits == 0))
        singles = [
            int(i)
            for i in np.flatnonzero(counted & (hits[seed_comp] == 1))
            if int(i) not in reexamined
        ][:MAX_REEXAMINED]
        summary["complete"] = bool(verdict["met"] and not singles and not unseen)
        capped = head < cells.size
        nothing = not seed_keys.size  # no sample converged: more rounds would not help
        if summary["complete"] or capped or nothing or rounds >= max_rounds:
            break
        local = None
        if unseen:  # evidence of mass the strata missed: a full round everywhere
            found_unseen = max(found_unseen, unseen)
            round_seeds, faces_on, pairs_on = int(seeds), True, True
            continue
        box = verdict["box"]
        round_seeds = (
            0
            if box["met"]
            else top_up_size(
                {"unseen_mass": box["unseen_mass"], "unseen_bound": unseen_bound},
                min_hits,
                box["hits"],
                max(box["samples"], 1),
                int(seeds),
            )
        )
        faces_on, pairs_on = not verdict["faces"]["met"], not verdict["pairs"]["met"]
        if singles:
            local = plan.local_starts(seed_q[singles], seed_held[singles], grid.side, rng)
            reexamined.update(singles)
    if bar is not None:
        bar.close()
    complete = bool(summary["complete"]) and head >= cells.size and not (link and link.undecided)
    q = robot.wrap(cells.q[: cells.size])
    idx = cells.idx[: cells.size]
    keys = grid.key(idx)
    order = np.lexsort((keys, labels))
    q, idx, labels = q[order], idx[order], labels[order]
    errors = btask.errors(q) if q.shape[0] else np.zeros(0)
    n_comp = int(labels.max()) + 1 if labels.size else 0
    ranks = _component_ranks(btask, q, labels, n_comp)
    seconds = time.perf_counter() - t_start
    info = {
        "cells": int(cells.size),
        "cells_visited": len(visited),
        "cells_occupied": int(cells.size),
        "components": n_comp,
        "cells_per_second": float(cells.size / seconds) if seconds > 0 else 0.0,
        "grid_shape": [int(k) for k in grid.shape],
        "cell_side": [float(s) for s in grid.side],
        "seed_samples": int(n_samples),
        "seed_samples_box": int(plan.drawn[BOX]),
        "seed_samples_limit_faces": int(sum(plan.drawn[f] for f in range(len(plan.faces)))),
        "seed_samples_face_pairs": int(plan.drawn[PAIRS]),
        "seed_samples_reexamination": int(n_local),
        "limit_faces": len(plan.faces),
        "face_pairs": len(plan.pairs),
        "strata": {k: verdict[k] for k in ("box", "faces", "pairs")} if verdict else {},
        "faces_short": int(verdict.get("faces_short", 0)),
        "singletons_reexamined": len(reexamined),
        "components_found_by_reexamination_only": int(found_unseen),
        "complete_bound": bound_statement(unseen_bound, r, links=True),
        "links": {k: getattr(link, k) for k in ("links", "walks", "cut", "undecided", "rejoined")},
        "seed_rounds": int(rounds),
        "seeds_converged": int(seed_keys.size),
        "seed_hits": summary["component_hits"],
        "face_tests": int(n_tests),
        "newton_iterations": int(n_iters),
        **summary,
        "complete": complete,
        "min_hits": int(min_hits),
        "max_cells_hit": bool(head < cells.size),
        "component_rank": ranks,
        "component_singular": [k < task.dim for k in ranks],
        "rank_threshold": f"sigma_i > {RANK_RTOL:g} sigma_1",
    }
    singular_msgs = [
        f"component {k}: task Jacobian numerical rank {v} < {task.dim} at all of its "
        f"sampled points (up to 64; rank = #singular values > {RANK_RTOL:g}·σ_1)"
        for k, v in enumerate(ranks)
        if v < task.dim
    ]
    if singular_msgs:
        info["singular_components"] = singular_msgs
    if collisions is not None:
        info["seeds_colliding"] = n_seed_colliding
        info["face_points_colliding"] = n_rep_colliding
        info["complete_bound"] += "; " + COLLISION_BOUND
    if n_comp == 0 and n_seed_colliding:
        info["empty_reason"] = (
            f"every converged sample collides ({n_seed_colliding} of {n_samples} samples): "
            "no collision-free point of the task's manifold was found"
        )
    elif n_comp == 0:
        info["empty_reason"] = (
            f"no point of the task's manifold in the joint box: none of {n_samples} projected "
            f"samples converged (smallest residual reached {best_error:.3g}); the target is "
            "likely out of reach"
        )
    result = ManifoldSet(
        q=q,
        component=labels,
        method="ca",
        robot=robot.source,
        task=task.to_dict(),
        joint_names=list(robot.joint_names),
        params={
            "cell": float(cell) if np.ndim(cell) == 0 else [float(c) for c in np.ravel(cell)],
            "seeds": int(seeds),
            "seed": int(seed),
            "max_cells": int(max_cells),
            "margin": float(margin),
            "batch": int(batch),
            "tol": float(tol),
            "unseen_bound": float(unseen_bound),
            "max_rounds": int(max_rounds),
            "limit_share": float(limit_share),
        },
        seconds=seconds,
        max_residual=float(errors.max()) if errors.size else 0.0,
        locked_joints=list(robot.locked_joints),
        info=info,
        arrays={"cells": idx},
    )
    if collisions is None:
        return result
    from ..collision.record import record_checked_free, record_collisions

    return (record_collisions if record_clearance else record_checked_free)(result, robot)
