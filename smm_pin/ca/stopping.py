"""When the cellular automaton may stop seeding: one rule, one budget (issue 19).

The seeds of the automaton come from *strata*, each a stratified sample projected
onto the manifold M by Newton with some coordinates held fixed
(:func:`~smm_pin.kinematics.batch_task.newton_project` ``fixed``):

- ``box``: the joint box, nothing held (:func:`~smm_pin.ca.seeding.stratified_sample`);
- one stratum per **limit face** {q_i = lower_i} or {q_i = upper_i} of a bounded joint,
  q_i held on the limit: the projection converges onto M ∩ face, a set of dimension
  r − 1 searched directly;
- ``pairs`` (r ≥ 2 only): the intersections of two faces {q_i, q_j both at limits},
  pooled into one stratum, both held: M ∩ (two faces) has dimension r − 2. For r = 1 it
  is empty for a generic target (a curve meets a codimension-2 set nowhere), so r = 1
  draws no pairs.

Why faces: every arc of a one-dimensional M (r = 1) that is not a closed curve ends on
limit faces at both ends, and there M ∩ face is a set of isolated points; a point's
Newton basin in the face has a size set by the local geometry, not by the arc's length.
So a short arc between two limits (the 0.13 rad arc on the Rizon, the 0.5 rad arc on the
Panda in issue 19), whose basin in the box is tiny, is as likely to be hit from a face as
a long one. The same holds one dimension up for r = 2 patches cut by limits (their
boundary curves lie on faces, their corners on pairs).

The rule (:func:`stopping_verdict`), with m = ⌈3 / bound⌉:

1. the box has ≥ m hits and Good–Turing unseen mass U_box = (components hit exactly
   once from the box) / (box hits) ≤ bound (:mod:`smm_pin.components.unseen`);
2. **every** limit face has drawn ≥ m samples, and the faces' pooled hits have
   U_faces ≤ bound, where a face singleton is a component hit once in all strata (a
   component the box hits often and a face once is not rare);
3. r ≥ 2: the pairs have drawn ≥ m samples (pooled), and U_pairs ≤ bound (the same way);
4. every component hit exactly once (all strata together) has been *re-examined*: 64
   starts jittered about its hit (two cell sides, the same coordinates held) are
   projected; a component found that way and never hit by the strata is evidence that
   the strata missed mass — another full round is drawn, and the rule is evaluated again.

The bound this gives (``info["complete_bound"]``): each stratum drew ≥ m samples, so a
component whose Newton basin holds a fraction ≥ ``bound`` of the box, or of one limit
face it meets, or (r ≥ 2) of the pooled pairs, is missed with probability
≤ (1 − bound)^m ≤ e⁻³ ≈ 0.05, and the Good–Turing estimates of what each stratum has
not yet seen are ≤ ``bound``. The budget: rounds draw only for strata whose part of the
rule fails, at most ``max_rounds`` rounds; the same rule and defaults
(:data:`~smm_pin.ca.automaton.DEFAULT_SEEDS`) apply wherever the automaton runs — alone
(``smm ca``), as the finder of the hybrid and of ``atlas --all-components``, in maps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
from numpy.typing import NDArray

from ..kinematics.robot import Robot
from .seeding import stratified_sample

__all__ = [
    "LOCAL_STARTS",
    "MIN_TOP_UP",
    "SeedPlan",
    "bound_statement",
    "stopping_verdict",
    "top_up_size",
]

#: Fewest box samples of a top-up round (see :func:`top_up_size`).
MIN_TOP_UP = 64
#: Starts per re-examined singleton component.
LOCAL_STARTS = 64
#: Spread of the re-examination starts about the hit, in cell sides (per coordinate σ).
LOCAL_SPREAD = 2.0
#: Singletons re-examined per round at most.
MAX_REEXAMINED = 64
#: Stratum id of the box, and of the pooled face pairs (faces are 0 … 2b − 1).
BOX, PAIRS, LOCAL = -1, -2, -3


def bound_statement(bound: float, r: int, *, links: bool = False) -> str:
    """The bound behind ``complete`` (``info["complete_bound"]``), in one sentence.

    Args:
        bound: the unseen-mass bound.
        r: manifold dimension.
        links: the cells' links were decided on M (:mod:`smm_pin.ca.links`).
    """
    m = math.ceil(3.0 / bound)
    pairs = ", or of the pooled pairs of limit faces (two joints at limits)" if r >= 2 else ""
    return (
        f"a component whose Newton basin holds ≥ {bound:g} of the box sample, or of the sample "
        f"of one joint-limit face it meets{pairs}, is missed with probability ≤ e^-3 "
        f"(every stratum drew ≥ {m} samples); the Good–Turing unseen mass of the box hits and "
        f"of the face hits is ≤ {bound:g}; components hit once were re-examined locally. Arcs "
        "ending at limits are hit at their ends, whose face basins do not shrink with length"
        + (
            "; two neighbouring cells are one component only where a descent on the manifold "
            "joins their points (no undecided link), so close components are not merged"
            if links
            else ""
        )
    )


@dataclass
class SeedPlan:
    """The strata of one run and the samples drawn on each so far.

    Args:
        robot: the robot (its joint box).
        r: manifold dimension.
        seeds: box samples of a full round.
        min_samples: m = ⌈3 / bound⌉.
        limit_share: face samples of a round at least, as a fraction of ``seeds``
            (spread over the faces).
    """

    robot: Robot
    r: int
    seeds: int
    min_samples: int
    limit_share: float = 0.25
    faces: list[tuple[int, float]] = field(default_factory=list)
    pairs: list[tuple[int, float, int, float]] = field(default_factory=list)
    drawn: dict[int, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        bounded = np.flatnonzero(~self.robot.periodic).tolist()
        lo, hi = self.robot.lower, self.robot.upper
        self.faces = [(i, float(b)) for i in bounded for b in (lo[i], hi[i])]
        if self.r >= 2:
            self.pairs = [
                (i, float(a), j, float(b))
                for i, j in combinations(bounded, 2)
                for a in (lo[i], hi[i])
                for b in (lo[j], hi[j])
            ]
        self.drawn = {BOX: 0, PAIRS: 0, **{f: 0 for f in range(len(self.faces))}}

    def draw(
        self, rng: np.random.Generator, box: int, faces: bool, pairs: bool
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.int64]]:
        """One round: ``box`` box samples, and the faces / pairs when asked.

        Each face gets what it lacks of m samples, at least ⌈m / 2⌉ once it has m (when
        asked again: the faces' Good–Turing estimate is above the bound) and at least its
        ``limit_share`` part; the pairs get m more in all, at least one per pair.

        Returns:
            Starts (S, n), the held coordinates (S, n) and the stratum id of each (S,).
        """
        n = self.robot.nq
        pts, held, ids = [], [], []
        if box > 0:
            p = stratified_sample(self.robot, box, rng)
            pts.append(p)
            held.append(np.zeros(p.shape, dtype=bool))
            ids.append(np.full(p.shape[0], BOX, dtype=np.int64))
        m = self.min_samples
        if faces and self.faces:
            share = math.ceil(self.limit_share * self.seeds / len(self.faces))
            for f, (i, b) in enumerate(self.faces):
                need = m - self.drawn[f] if self.drawn[f] < m else math.ceil(m / 2)
                want = max(need, share, 1)
                # exactly ``want``: a random subset (the sample is in random order) of a
                # stratified sample of ≥ want points (it gives ∏k ∈ [S/1.5, 1.5 S])
                p = stratified_sample(self.robot, math.ceil(1.5 * want), rng)[:want]
                p[:, i] = b
                h = np.zeros(p.shape, dtype=bool)
                h[:, i] = True
                pts.append(p)
                held.append(h)
                ids.append(np.full(p.shape[0], f, dtype=np.int64))
        if pairs and self.pairs:
            per = max(1, math.ceil(m / len(self.pairs)))
            for i, a, j, b in self.pairs:
                p = stratified_sample(self.robot, per, rng)[:per]
                p[:, i], p[:, j] = a, b
                h = np.zeros(p.shape, dtype=bool)
                h[:, [i, j]] = True
                pts.append(p)
                held.append(h)
                ids.append(np.full(p.shape[0], PAIRS, dtype=np.int64))
        if not pts:
            return np.zeros((0, n)), np.zeros((0, n), dtype=bool), np.zeros(0, dtype=np.int64)
        ids_all = np.concatenate(ids)
        for s, c in zip(*np.unique(ids_all, return_counts=True), strict=True):
            self.drawn[int(s)] += int(c)
        return np.concatenate(pts), np.concatenate(held), ids_all

    def local_starts(
        self, q: NDArray[np.float64], held: NDArray[np.bool_], side: NDArray, rng
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """:data:`LOCAL_STARTS` starts about each hit q (K, n), held coordinates kept."""
        starts = np.repeat(q, LOCAL_STARTS, axis=0)
        mask = np.repeat(held, LOCAL_STARTS, axis=0)
        jitter = rng.normal(0.0, 1.0, starts.shape) * (LOCAL_SPREAD * side)
        starts = np.where(mask, starts, starts + jitter)
        bounded = ~self.robot.periodic
        starts[:, bounded] = np.clip(
            starts[:, bounded], self.robot.lower[bounded], self.robot.upper[bounded]
        )
        return starts, mask


def _stratum(hits_by_comp: NDArray[np.int64], total: NDArray[np.int64] | None = None) -> dict:
    """Figures of one stratum.

    With ``total`` (hits per component over all strata), a singleton is a component hit
    once in all (a component the box hits often and a face once is not rare on the face).
    """
    h = np.asarray(hits_by_comp, dtype=np.int64)
    once = (h == 1) if total is None else (h > 0) & (np.asarray(total) == 1)
    n1 = int(np.count_nonzero(once))
    return {
        "component_hits": [int(v) for v in h],
        "hits": int(h.sum()),
        "singletons": n1,
        "unseen_mass": n1 / float(h.sum()) if h.sum() else 0.0,
    }


def stopping_verdict(
    plan: SeedPlan,
    comp: NDArray[np.int64],
    strata: NDArray[np.int64],
    n_comp: int,
    bound: float,
) -> dict:
    """Which parts of the rule hold, from the stratified hits so far.

    Args:
        plan: the strata and their sample counts.
        comp: the component of every stratified hit (H,).
        strata: its stratum id (H,): ``BOX``, a face index, or ``PAIRS``.
        n_comp: components found.
        bound: the unseen-mass bound.

    Returns:
        ``{"box", "faces", "pairs"}`` (each: ``samples``, ``hits``, ``component_hits``
        (per component), ``singletons``, ``unseen_mass``, ``met``), ``faces_short``
        (faces below m samples),
        ``unseen_mass`` (the largest estimate), and ``met`` (all three parts).
    """
    m = plan.min_samples

    def counts(sel: NDArray[np.bool_]) -> NDArray[np.int64]:
        return np.bincount(comp[sel], minlength=n_comp)

    total = counts(np.ones(comp.size, dtype=bool))
    box = _stratum(counts(strata == BOX))
    box["samples"] = plan.drawn[BOX]
    box["met"] = box["hits"] >= m and box["unseen_mass"] <= bound
    faces = _stratum(counts(strata >= 0), total)
    short = [f for f in range(len(plan.faces)) if plan.drawn[f] < m]
    faces["samples"] = sum(plan.drawn[f] for f in range(len(plan.faces)))
    faces["met"] = not short and faces["unseen_mass"] <= bound
    pairs = _stratum(counts(strata == PAIRS), total)
    pairs["samples"] = plan.drawn[PAIRS]
    pairs["met"] = (not plan.pairs) or (plan.drawn[PAIRS] >= m and pairs["unseen_mass"] <= bound)
    return {
        "box": box,
        "faces": faces,
        "pairs": pairs,
        "faces_short": len(short),
        "unseen_mass": max(box["unseen_mass"], faces["unseen_mass"], pairs["unseen_mass"]),
        "met": bool(box["met"] and faces["met"] and pairs["met"]),
    }


def top_up_size(summary: dict, min_hits: int, hits: int, samples: int, seeds: int) -> int:
    """Box samples of the next seeding round.

    A full round (``seeds``) unless the Good–Turing bound already holds and only
    hits are short of ``min_hits``: then twice the samples those missing hits
    need at the hit rate so far (at least :data:`MIN_TOP_UP`, at most ``seeds``).
    The stopping rule is unchanged (the next round's hits are counted and U
    recomputed; a new singleton makes the round after it full again).

    Args:
        summary: :func:`~smm_pin.components.unseen.completeness_summary` of the hits so far.
        min_hits: hits the bound needs, ⌈3 / bound⌉.
        hits: converged samples so far.
        samples: samples drawn so far (box and limit faces).
        seeds: box samples of a full round.

    Returns:
        The number of box samples to draw (the limit faces get their share of it).
    """
    if hits == 0 or summary["unseen_mass"] > summary["unseen_bound"] or hits >= min_hits:
        return seeds
    need = 2.0 * (min_hits - hits) * samples / hits
    return int(min(seeds, max(MIN_TOP_UP, math.ceil(need))))
