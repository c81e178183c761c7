"""What the continuation builders take and report: parameter checks, counters, timers.

Both builders — :class:`~smm_pin.atlas.atlas.AtlasBuilder` (r ≥ 2) and
:class:`~smm_pin.atlas.curve.CurveBuilder` (r = 1, curve tracing) — validate
σ, ε, θ, β, α_min and the chart budget with :func:`check_parameters`, and count
the same events (:data:`COUNTERS`) and time the same stages (:data:`TIMERS`).
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import InvalidParameter

__all__ = ["COUNTERS", "LIMIT_ALPHA_MIN", "TIMERS", "check_parameters"]

#: Step floor of a direction that has met a joint limit (the floor before issue 10):
#: the chart is cut at the limit's linear estimate instead of stepping ever closer to
#: it (the part of the ball between the centre and the limit is < 0.1 σ deep).
LIMIT_ALPHA_MIN = 0.1
#: Events counted by the builders (reported in ``info``).
COUNTERS = (
    "projections",
    "newton_failures",
    "c1_failures",
    "c2_failures",
    "limit_failures",
    "collision_failures",
    "seed_collisions",
    "singular",
    "other_component_failures",
    "boundary_cuts",
)
#: Stages timed by the builders [s] (reported in ``info`` as ``seconds_<stage>``).
TIMERS = ("projection", "tangent", "search", "clipping")


def check_parameters(
    *, sigma: float, epsilon: float, theta: float, beta: float, alpha_min: float, max_charts: int
) -> None:
    """Validate the continuation parameters; raises :class:`InvalidParameter`."""
    for name, v in (("sigma", sigma), ("epsilon", epsilon)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InvalidParameter(name, v, "a finite number > 0 [rad]")
    if not (isinstance(theta, (int, float)) and 0 < theta < math.pi / 2):
        raise InvalidParameter("theta", theta, "an angle in (0, π/2) [rad]")
    if not (isinstance(beta, (int, float)) and 0 < beta < 1):
        raise InvalidParameter("beta", beta, "a factor in (0, 1)")
    if not (isinstance(alpha_min, (int, float)) and 0 < alpha_min < 1):
        raise InvalidParameter("alpha_min", alpha_min, "a factor in (0, 1)")
    if isinstance(max_charts, bool) or not isinstance(max_charts, (int, np.integer)):
        raise InvalidParameter("max_charts", max_charts, "an integer ≥ 1")
    if max_charts < 1:
        raise InvalidParameter("max_charts", max_charts, "an integer ≥ 1")
    # Ranges that keep the method meaningful (docs/limits.md, "Budgets"):
    # σ ≤ π/2: neighbours are searched within 2σ; at 2σ ≥ π (half a turn) every chart
    # neighbours every other across the wrap and the domains stop describing the manifold.
    if sigma > math.pi / 2:
        raise InvalidParameter("sigma", sigma, "a chart radius in (0, π/2] [rad]")
    # ε ≤ σ: C1 accepts a projected point within ε of the tangent step of length σ; with
    # ε > σ it accepts points behind the chart centre, and the step no longer advances.
    if epsilon > sigma:
        raise InvalidParameter("epsilon", epsilon, f"a C1 tolerance in (0, σ = {sigma:g}] [rad]")
    # θ above the tangent turn C1 allows over the smallest step: C1 accepts curvature up
    # to κ = 2ε/σ², which turns the tangent by κ·α_min·σ = 2·α_min·ε/σ over a step of
    # α_min·σ; a smaller θ rejects steps C1 accepts at every length and the atlas stalls.
    theta_min = 2.0 * alpha_min * epsilon / sigma
    if theta <= theta_min:
        raise InvalidParameter(
            "theta", theta, f"an angle in ({theta_min:.3g}, π/2) [rad] (> 2·α_min·ε/σ)"
        )
