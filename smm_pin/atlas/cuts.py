"""Why continuation stopped in a direction: the record of chart cuts.

Both builders (:class:`~smm_pin.atlas.atlas.AtlasBuilder`, r ≥ 2, and
:class:`~smm_pin.atlas.curve.CurveBuilder`, r = 1) shrink a failed step by β,
down to the floor α_min (default :data:`DEFAULT_ALPHA_MIN`), before they cut
a chart. A cut has one of five causes:

- ``limit``: a step left the joint box (condition C3): the step shrinks at
  once to the fraction that stays inside, and on down to the limit floor
  (:data:`smm_pin.atlas.parameters.LIMIT_ALPHA_MIN` = 0.1, the old α_min; the
  :class:`~smm_pin.atlas.atlas.AtlasBuilder` only), then the chart is cut at
  the limit's linear estimate;
- ``singular``: a step landed where the task Jacobian lost rank;
- ``collision``: a step landed in collision (the robot's collision model,
  :mod:`smm_pin.atlas.collide`): the boundary is located by bisection along the
  step to the collision resolution, the step shrinks to just inside it and on
  down to the limit floor, then the chart is cut at the boundary's free side;
  each cut is logged with the closest pair (``info["collision_cuts"]``, the
  first :data:`MAX_REPORTED_CUTS` with their free and colliding
  configurations; ``info["collision_cut_pairs"]`` counts all by pair);
- ``component``: a step landed where the complete finder's points belong to another
  component (:mod:`smm_pin.atlas.partition`: one atlas per finder component, and a
  chart never reaches across to a neighbouring one); the chart is cut at the last
  step tried;
- ``floor``: every step down to α_min σ failed Newton, C1 or C2 without
  meeting a limit, a collision or a singularity. The manifold may go on there (a bend too
  sharp for the floor), so each such cut is a *warning*, reported with the
  chart centre and the direction in ``info["warnings"]`` and
  ``info["floor_cuts"]``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import NDArray

if TYPE_CHECKING:
    from .collide import CollisionBoundary

__all__ = ["CUT_CAUSES", "CutLog", "DEFAULT_ALPHA_MIN", "MAX_REPORTED_CUTS", "cut_cause"]

#: Default floor of the step fraction α (a step is never shorter than α_min σ).
DEFAULT_ALPHA_MIN = 0.01
#: Causes of a chart cut, in the order they are reported.
CUT_CAUSES = ("limit", "collision", "singular", "component", "floor")
#: Floor cuts reported with their configuration (all are counted).
MAX_REPORTED_CUTS = 20


def cut_cause(bound: str | None, foreign: bool, singular: bool) -> str:
    """The cause of a cut, by precedence.

    What bounded the step (``limit`` or ``collision``), then another finder component
    (``component``), then a singularity (``singular``), else the ``floor``.
    """
    if bound is not None:
        return bound
    return "component" if foreign else "singular" if singular else "floor"


class CutLog:
    """Counts chart cuts by cause and keeps the configurations of floor cuts.

    Args:
        alpha_min: the step floor α_min the builder uses (quoted in warnings).
        sigma: the step (chart radius) σ [rad].
    """

    def __init__(self, alpha_min: float, sigma: float) -> None:
        self.alpha_min = float(alpha_min)
        self.sigma = float(sigma)
        self.counts = dict.fromkeys(CUT_CAUSES, 0)
        self.floor: list[dict] = []
        self.collision: list[dict] = []
        self.pairs: dict[str, int] = {}

    def add(
        self,
        cause: str,
        q: NDArray,
        direction: NDArray,
        *,
        boundary: CollisionBoundary | None = None,
    ) -> None:
        """Record one cut.

        Args:
            cause: one of :data:`CUT_CAUSES`.
            q: the centre of the chart that was cut (n,) [rad / m].
            direction: the unit step direction that failed, in joint space (n,).
            boundary: for ``collision``: where the step met the collision.
        """
        self.counts[cause] += 1
        if cause == "collision" and boundary is not None and boundary.pair is not None:
            name = "–".join(boundary.pair)
            self.pairs[name] = self.pairs.get(name, 0) + 1
            if len(self.collision) < MAX_REPORTED_CUTS:
                free = q if boundary.q_free is None else boundary.q_free
                self.collision.append(
                    {
                        "configuration": [round(float(v), 9) for v in q],
                        "direction": [round(float(v), 6) for v in direction],
                        "pair": list(boundary.pair),
                        "distance": round(boundary.distance, 9),
                        "free": [float(v) for v in free],
                        "colliding": [float(v) for v in boundary.q_hit],
                    }
                )
        if cause == "floor" and len(self.floor) < MAX_REPORTED_CUTS:
            self.floor.append(
                {
                    "configuration": [round(float(v), 9) for v in q],
                    "direction": [round(float(v), 6) for v in direction],
                }
            )

    def info(self) -> dict:
        """The JSON-ready fields of the cuts.

        Returns:
            ``cuts_at_limit``, ``cuts_at_collision``, ``collision_cuts`` (≤
            :data:`MAX_REPORTED_CUTS`: chart centre, direction, closest pair and its
            distance [m], the free and the colliding configuration either side of
            the boundary), ``collision_cut_pairs`` (cuts per pair ``a–b``),
            ``cuts_at_singularity``, ``cuts_at_other_component``, ``cuts_at_floor``,
            ``floor_cuts`` (≤ :data:`MAX_REPORTED_CUTS`, configuration and
            direction) and ``warnings`` (one line per floor cut reported).
        """
        n = self.counts["floor"]
        warnings = [
            f"chart cut at the step floor α_min σ = {self.alpha_min * self.sigma:.3g} rad "
            f"(Newton, C1 or C2 failed at every step) at q = {c['configuration']}"
            for c in self.floor
        ]
        if n > len(self.floor):
            warnings.append(f"… and {n - len(self.floor)} more cuts at the step floor")
        return {
            "cuts_at_limit": self.counts["limit"],
            "cuts_at_collision": self.counts["collision"],
            "collision_cuts": list(self.collision),
            "collision_cut_pairs": dict(sorted(self.pairs.items())),
            "cuts_at_singularity": self.counts["singular"],
            "cuts_at_other_component": self.counts["component"],
            "cuts_at_floor": n,
            "floor_cuts": list(self.floor),
            "warnings": warnings,
        }
