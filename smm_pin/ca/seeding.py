"""Seeds of the cellular automaton: a stratified global sample projected onto the manifold.

Sampling: the joint box is cut into k_1 × … × k_n strata (k_i proportional to
the range of coordinate i, ∏ k_i ≈ the requested count S) and one point is
drawn uniformly in every stratum (a jittered grid). Each point is projected
onto the manifold by the damped, box-clipped batched Newton projection
(:func:`smm_pin.kinematics.batch_task.newton_project`); every converged projection
seeds the cell it lands in.

Miss probability: let the *basin* of a component be the set of box points
whose projection converges onto it, and v its volume fraction of the box. A
plain uniform sample of S points misses the component with probability
(1 − v)^S ≤ e^(−vS). The stratified sample with v_c the basin's fraction of
stratum c misses it with probability ∏_c (1 − v_c) ≤ (1 − v)^S (AM–GM, since
Σ v_c = vS), and never misses a component whose basin contains a whole stratum.
Basins are at least tubes: if every point within ρ of a component of r-volume A
projects onto it, then v ≥ A · ω_{n−r} ρ^{n−r} / V_box (ω_k the volume of the
unit k-ball), which gives :func:`miss_probability` in terms of component size.

Joint-limit faces: a component that ends at a joint limit (the Panda's pose
arcs end at joint 7's) meets the face {q_i = limit} of the box. Small such
components have small basins in the box, but on the face M ∩ {q_i = b} is a
set of dimension r − 1 that Newton with q_i held at b converges onto from
its own basin *in the face*: :func:`limit_face_sample` spreads a share of each
round's samples over the 2·(bounded joints) faces, and those starts are
projected with their face coordinate held fixed (:func:`project_seeds`
``fixed``).

Rounds and stopping: the automaton draws rounds of samples until the
Good–Turing unseen mass of the seed hits (:mod:`smm_pin.components.unseen`) is below
its bound; the estimate is over the mixture of the box and face samples.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter
from ..kinematics.batch_task import BLOCK_ROWS, BatchProjection, BatchTask, newton_project
from ..kinematics.robot import Robot
from ..validation import check_memory

__all__ = [
    "limit_face_sample",
    "miss_probability",
    "project_seeds",
    "strata_counts",
    "stratified_sample",
]

_SEEDS_HINT = "use fewer seeds (--seeds)"


def strata_counts(span: NDArray[np.float64], count: int) -> NDArray[np.int64]:
    """Strata per coordinate, k_i ∝ span_i, with ∏ k_i within a factor 1.5 of ``count``.

    A coordinate whose share would be below one stratum (a range of 1e-12 beside ranges
    of 2π) gets exactly one, and the others share ``count`` among themselves: the
    proportional scale is computed over the coordinates left, until none falls below one
    (so ∏ k_i never grows with a tiny range; it stays within [S / 1.5, 1.5 S] or is the
    nearest the integer steps allow).

    Args:
        span: ranges upper − lower per coordinate (n,), all > 0 [rad / m].
        count: the number of points wanted S ≥ 1.

    Returns:
        k (n,), int64, every entry ≥ 1.
    """
    n = span.size
    free = np.ones(n, dtype=bool)
    scale = 0.0
    while free.any():
        scale = math.exp((math.log(count) - float(np.sum(np.log(span[free])))) / free.sum())
        small = free & (span * scale < 1.0)
        if not small.any():
            break
        free &= ~small
    k = np.ones(n, dtype=np.int64)
    k[free] = np.maximum(1, np.round(span[free] * scale)).astype(np.int64)

    def total() -> int:
        return math.prod(int(v) for v in k)

    # adjust the strata counts until ∏ k is not above 1.5 S nor below S / 1.5
    while total() > 1.5 * count and k.max() > 1:
        k[int(np.argmax(np.where(k > 1, k / span, -np.inf)))] -= 1
    while total() < count / 1.5:
        k[int(np.argmin(k / span))] += 1
    return k


def stratified_sample(robot: Robot, count: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """One uniform point in each stratum of a jittered grid over the joint box.

    Args:
        robot: the robot (its joint box).
        count: requested number of points S ≥ 1; the grid has k_i ∝ range_i
            strata per coordinate with ∏ k_i as close to S as rounding allows.
        rng: random generator.

    Returns:
        Points, shape (∏ k_i, n), in random order.
    """
    if count < 1:
        raise InvalidParameter("seeds", count, "an integer >= 1")
    span = np.asarray(robot.upper - robot.lower, dtype=float)
    k = strata_counts(span, count)
    total = math.prod(int(v) for v in k)
    check_memory(  # the corner indices, their jitter and the points (float64 / int64)
        f"a stratified sample of {total:,} points", 4.0 * total * span.size * 8, _SEEDS_HINT
    )
    grids = np.meshgrid(*[np.arange(int(v)) for v in k], indexing="ij")
    corner = np.stack([g.ravel() for g in grids], axis=1)
    pts = robot.lower + (corner + rng.random(corner.shape)) * (span / k)
    return pts[rng.permutation(pts.shape[0])]


def limit_face_sample(
    robot: Robot, count: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Stratified points on the joint-limit faces of the box, about ``count`` in all.

    Args:
        robot: the robot (its joint box; periodic joints have no faces).
        count: total number of points wanted, split evenly over the 2·b faces of the b
            bounded joints (at least one point per face).
        rng: random generator.

    Returns:
        Points (F, n) with q_i on a limit, and the face coordinate i of each (F,),
        to be held fixed in the projection; empty when every joint is periodic.
    """
    bounded = np.nonzero(~robot.periodic)[0]
    if bounded.size == 0 or count < 1:
        return np.zeros((0, robot.nq)), np.zeros(0, dtype=np.int64)
    per_face = max(1, round(count / (2 * bounded.size)))
    pts, axes = [], []
    for i in bounded:
        for bound in (robot.lower[i], robot.upper[i]):
            p = stratified_sample(robot, per_face, rng)
            p[:, i] = bound
            pts.append(p)
            axes.append(np.full(p.shape[0], i, dtype=np.int64))
    return np.concatenate(pts), np.concatenate(axes)


def project_seeds(
    btask: BatchTask,
    starts: NDArray[np.float64],
    *,
    tol: float = 1e-12,
    max_step: float = 0.5,
    max_iter: int = 60,
    batch: int = BLOCK_ROWS,
    fixed: NDArray[np.int64] | None = None,
) -> BatchProjection:
    """Project seed starts onto the manifold (damped Newton, steps ≤ ``max_step`` rad).

    Args:
        btask: the batched task.
        starts: configurations (S, n).
        tol: residual tolerance [m / rad].
        max_step: step bound [rad]: a damped start, so far starts approach gradually.
        max_iter: step budget.
        batch: rows per vectorised block at most (equal blocks).
        fixed: per start, a coordinate held at its start value (−1: none), shape (S,).

    Returns:
        The projections of all starts (concatenated :class:`BatchProjection`).
    """
    # equal blocks of at most ``batch`` rows (no short last block that costs a whole
    # block's per-iteration overhead for a few rows)
    count = starts.shape[0]
    cuts = np.linspace(0, count, max(1, -(-count // batch)) + 1).astype(int).tolist()
    parts = [
        newton_project(
            btask,
            starts[lo:hi],
            tol=tol,
            max_iter=max_iter,
            max_step=max_step,
            fixed=None if fixed is None else fixed[lo:hi],
        )
        for lo, hi in pairwise(cuts)
    ]
    return BatchProjection.concatenate(parts)


def miss_probability(
    samples: int,
    *,
    volume_fraction: float | None = None,
    area: float | None = None,
    radius: float | None = None,
    n: int | None = None,
    r: int | None = None,
    box_volume: float | None = None,
) -> float:
    """Upper bound on the probability that seeding misses a component.

    Either give the basin's ``volume_fraction`` v, or a component size: its
    r-volume ``area`` A [rad^r], a ``radius`` ρ [rad] within which every point
    projects onto it, the dimensions ``n`` and ``r`` and the box volume; then
    v = A ω_{n−r} ρ^{n−r} / V.

    Args:
        samples: number of seed samples S.
        volume_fraction: basin volume fraction v ∈ [0, 1].
        area: r-volume of the component [rad^r].
        radius: tube radius ρ [rad].
        n: joint-space dimension.
        r: manifold dimension.
        box_volume: joint box volume V [rad^n].

    Returns:
        (1 − v)^S, a bound for the stratified sample as well.
    """
    if volume_fraction is None:
        if None in (area, radius, n, r, box_volume):
            raise InvalidParameter(
                "miss_probability arguments",
                "incomplete",
                "volume_fraction, or area, radius, n, r and box_volume",
            )
        k = int(n) - int(r)
        ball = math.pi ** (k / 2) / math.gamma(k / 2 + 1)
        volume_fraction = float(area) * ball * float(radius) ** k / float(box_volume)
    v = min(max(float(volume_fraction), 0.0), 1.0)
    return float((1.0 - v) ** int(samples))
