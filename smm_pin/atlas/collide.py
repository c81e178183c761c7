"""Collision boundaries for continuation: where a step leaves free space.

With a collision model on the robot (``robot.collisions``,
:class:`smm_pin.collision.CollisionModel`), a configuration in collision is not
on the feasible manifold. The builders (:class:`~smm_pin.atlas.atlas.AtlasBuilder`,
:class:`~smm_pin.atlas.curve.CurveBuilder`) treat it as they treat a joint limit:

- a candidate chart centre is checked last, once it has passed Newton, C1, C2,
  the limits and the rank test (only points that would become charts are
  checked, each once);
- a colliding candidate at step fraction α starts a search of the step
  between the chart centre (free, α = 0) and α (a bisection generalised to
  :data:`SECTIONS` points per round, checked in order): each point
  is projected onto the manifold (φ_c) and checked, and the bracket shrinks to
  the gap before the first blocked point, until the free and the colliding step
  fractions are at most :data:`COLLISION_RESOLUTION` [rad] of tangent length
  apart (so the collision boundary is located along the manifold to that
  resolution: the arc is at most resolution / cos θ);
- the step then shrinks to 0.95 of the free fraction (a chart just inside the
  boundary), and a direction that cannot advance is cut at the free fraction,
  logged with cause ``collision`` and the closest pair
  (:class:`~smm_pin.atlas.cuts.CutLog`).

A point where Newton fails or that leaves the joint limits counts as blocked
(the search moves toward the centre), so the free side is always a verified
free configuration.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter

__all__ = [
    "COLLISION_RESOLUTION",
    "CollisionBoundary",
    "CollisionGuard",
    "check_resolution",
    "step_boundary",
]

#: Default resolution of the collision boundary along a step [rad of tangent length].
COLLISION_RESOLUTION = 1e-3
#: Points per round of the boundary search (1: a bisection). With the checker's NumPy
#: pass a batch of up to ~32 configurations cost about one single check, and 8 points
#: per round, checked in one call, won (atlas part on the Panda axis task with the table:
#: 7.6 s bisection, 5.5 s with 8, CPU). The checker now checks up to
#: :data:`~smm_pin.collision.direct.DIRECT_MAX` configurations directly, at a cost per
#: configuration, and a round stops at its first blocked point, so the fewest checks
#: win: atlas part 2.21 s (1), 2.75 s (2), 2.91 s (4), medians of 3 interleaved.
SECTIONS = 1


def check_resolution(value: float) -> float:
    """Validate a collision resolution [rad]; returns it as a float.

    Raises:
        InvalidParameter: not a finite number in (0, 0.1].
    """
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and 0.0 < value <= 0.1):
        raise InvalidParameter("collision_resolution", value, "a length in (0, 0.1] [rad]")
    return float(value)


@dataclass(frozen=True)
class CollisionBoundary:
    """Where a step meets a collision, located by :meth:`CollisionGuard.boundary`.

    Attributes:
        alpha_free: largest step fraction found free (0 = the chart centre).
        alpha_hit: smallest step fraction found blocked (> ``alpha_free``).
        q_free: the projected free configuration at ``alpha_free`` (n,) [rad / m],
            or None when only the centre was found free.
        q_hit: the colliding configuration nearest the boundary (n,) [rad / m].
        projections: projections spent by the search.
        pair: names of the closest pair at ``q_hit`` (filled by
            :meth:`CollisionGuard.with_pair` when the direction is cut; None before).
        distance: the signed distance of that pair at ``q_hit`` [m] (≤ clearance),
            or None before :meth:`CollisionGuard.with_pair`.
    """

    alpha_free: float
    alpha_hit: float
    q_free: NDArray[np.float64] | None
    q_hit: NDArray[np.float64]
    projections: int
    pair: tuple[str, str] | None = None
    distance: float | None = None


class CollisionGuard:
    """The robot's collision model as the builders use it.

    Args:
        robot: the robot; ``robot.collisions`` None turns every check off.
        resolution: boundary resolution [rad] (:data:`COLLISION_RESOLUTION`).

    Attributes:
        model: the collision model, or None.
        active: True when there is a model to check.
        checks: configurations checked so far.
    """

    def __init__(self, robot, resolution: float = COLLISION_RESOLUTION) -> None:
        self.model = getattr(robot, "collisions", None)
        self.active = self.model is not None
        self.resolution = check_resolution(resolution)
        self.checks = 0

    def info(self) -> dict:
        """``collision_checks`` and, with a model, ``collision_resolution`` [rad]."""
        out: dict = {"collision_checks": self.checks}
        if self.active:
            out["collision_resolution"] = self.resolution
        return out

    def free(self, q: NDArray[np.float64]) -> bool:
        """True when q (n,) is collision-free (always True without a model)."""
        if not self.active:
            return True
        self.checks += 1
        return bool(self.model.is_free(q))

    def free_mask(self, q: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Per row of q (M, n): collision-free (all True without a model)."""
        q = np.asarray(q, dtype=float).reshape(-1, q.shape[-1])
        if not self.active or q.shape[0] == 0:
            return np.ones(q.shape[0], dtype=bool)
        self.checks += q.shape[0]
        return np.asarray(self.model.is_free(q), dtype=bool).reshape(-1)

    def closest(self, q: NDArray[np.float64]) -> tuple[tuple[str, str], float]:
        """The closest pair at q (n,) and its signed distance [m]."""
        d, k = self.model.distance(np.asarray(q, dtype=float)[None, :])
        pair = self.model.pair_names[int(np.asarray(k).reshape(-1)[0])]
        return (str(pair[0]), str(pair[1])), float(np.asarray(d).reshape(-1)[0])

    def describe(self, q: NDArray[np.float64]) -> str:
        """``in collision (pair a–b, distance d m)`` for a colliding q (n,)."""
        pair, dist = self.closest(q)
        return f"in collision (closest pair {pair[0]}–{pair[1]}, distance {dist:.3g} m)"

    def boundary(
        self,
        point: Callable[[float], NDArray[np.float64] | None],
        alpha_hit: float,
        q_hit: NDArray[np.float64],
        sigma: float,
    ) -> CollisionBoundary:
        """Locate the first collision along a step between the free centre (α = 0) and α_hit.

        A search in rounds: each round takes :data:`SECTIONS` evenly spaced points
        strictly inside the bracket [lo, hi], projects and checks them in order from
        lo, stopping at the first blocked one; the bracket becomes the gap before it
        (colliding, or Newton failed), until it is at most the resolution long:
        ⌈log_{S+1}(α σ / resolution)⌉ rounds for S = :data:`SECTIONS` (9 for σ = 0.3
        at 1e-3 with S = 1, a bisection).

        Args:
            point: α ↦ the projected configuration φ_c(α σ u), or None when Newton
                fails or it leaves the joint limits (counted as blocked).
            alpha_hit: the colliding step fraction.
            q_hit: the colliding configuration at ``alpha_hit`` (n,).
            sigma: the chart radius σ [rad] (α σ is the tangent length).

        Returns:
            The :class:`CollisionBoundary`: ``alpha_hit − alpha_free`` ≤ resolution / σ.
        """
        lo, hi = 0.0, float(alpha_hit)
        q_lo = None
        spent = 0
        while (hi - lo) * sigma > self.resolution:
            fractions = lo + (hi - lo) * np.arange(1, SECTIONS + 1) / (SECTIONS + 1)
            for a in fractions:  # from the free side; points past a blocked one cannot matter
                q = point(float(a))
                spent += 1
                if q is None or not self.free(q):
                    hi = float(a)
                    q_hit = q_hit if q is None else q
                    break
                lo, q_lo = float(a), q
        return CollisionBoundary(lo, hi, q_lo, q_hit, spent)

    def with_pair(self, boundary: CollisionBoundary) -> CollisionBoundary:
        """The boundary with its closest pair and distance at ``q_hit`` (one distance query).

        Asked only for a direction that is cut (a step that finds a chart inside the
        boundary needs no pair), since a distance query costs several collision checks.
        """
        pair, dist = self.closest(boundary.q_hit)
        return replace(boundary, pair=pair, distance=dist)


def step_boundary(
    builder,
    centre: NDArray[np.float64],
    basis: NDArray[np.float64],
    u: NDArray[np.float64],
    alpha: float,
    q_hit: NDArray[np.float64],
) -> CollisionBoundary:
    """Locate a collision along a builder's chart step q_c + Φ_c (α σ u), projected by φ_c.

    A point counts as free when Newton converges within ε of the tangent step
    (C1: on the same sheet), inside the joint limits, and collision-free. The
    projections are counted and timed in the builder's ``counts`` and ``times``.

    Args:
        builder: an :class:`~smm_pin.atlas.atlas.AtlasBuilder` or
            :class:`~smm_pin.atlas.curve.CurveBuilder` (its task, σ, ε, tolerance
            and :class:`CollisionGuard`).
        centre: q_c (n,) [rad / m], free.
        basis: Φ_c (n, r).
        u: unit step direction in tangent coordinates (r,).
        alpha: the colliding step fraction.
        q_hit: the colliding configuration there (n,).

    Returns:
        The :class:`CollisionBoundary`.
    """
    from .chart import chart_point

    task, robot, sigma = builder._memo, builder.robot, builder.sigma
    epsilon, tol = builder.epsilon, builder.tol

    def point(a: float) -> NDArray[np.float64] | None:
        p = chart_point(task, centre, basis, (a * sigma) * u, tol=tol)
        ok = p.converged and p.distance <= epsilon
        return p.q if ok and robot.within_limits(p.q, tol=0.0) else None

    t0 = time.perf_counter()
    hit = builder.guard.boundary(point, alpha, q_hit, sigma)
    builder.times["projection"] += time.perf_counter() - t0
    builder.counts["projections"] += hit.projections
    return hit
