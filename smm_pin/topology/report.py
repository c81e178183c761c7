"""The topology of every component of a result: :func:`component_topology`.

Per component (:class:`ComponentTopology`): dimension, closed or its boundary
curves (r = 2) / end points (r = 1) with what cuts them, Euler characteristic,
orientability, genus (closed orientable surfaces), full turns, how it was
computed, at what resolution, and a confidence:

- ``"checked"``: a second computation at another resolution (the sweep at
  N' = ⌈N/2⌉, :func:`second_resolution`, and when that disagrees — a coarse grid
  can join nearly-touching components — at 2N − 1 for N ≤ :data:`FINE_CHECK_MAX_N`;
  the CA's cubes merged 2^n into one)
  gives the same χ, boundary count
  and full turns, and the complex is sound (one piece, no singular cell, every
  boundary explained);
- ``"unchecked"``: sound, but no second computation was made (atlas, hybrid
  results, or ``check=False``);
- ``"low"``: the check disagreed, or the complex is not sound (it falls apart
  into pieces, has singular cells — a singular point inside the component, or
  charts meeting four at a vertex —, an unexplained boundary, a junction);
  the numbers are then what the complex gives, not a claim.

Orientability: read from the faces where there are faces (sweep, atlas, r = 2);
for occupied cells it is the theorem that a regular level set of the task map
in the joint space (an orientable manifold) is orientable — used only for
components the method found non-singular, stated in ``orientable_from``.

r ≥ 3: ``euler_characteristic`` (sweep grids and occupied cells) and
``full_turns`` only; ``closed``, boundary, ``orientable`` and ``genus`` are None.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from ..manifold import ManifoldSet
from .build import CA_FACE_BUDGET, ca_complex, result_complex, sweep_complex
from .check import FINE_CHECK_MAX_N, ca_fallback, entries, junction_low, second_resolution
from .component import ComponentTopology

__all__ = ["ComponentTopology", "TopologyReport", "component_topology", "second_resolution"]


@dataclass
class TopologyReport:
    """The topology of every component of one result.

    Attributes:
        method: the result's method.
        robot: its robot.
        target: its task target.
        components: one entry per component, in label order.
        seconds: wall time [s] (the check included).
        check_resolution: the second resolution used, or None.
    """

    method: str
    robot: str
    target: list[float]
    components: list[ComponentTopology]
    seconds: float
    check_resolution: dict | None = None

    def to_dict(self) -> dict:
        """The topology JSON (docs/topology.md): ``components``, their fields, the source."""
        return {
            "method": self.method,
            "robot": self.robot,
            "target": self.target,
            "components": [c.to_dict() for c in self.components],
            "seconds": self.seconds,
            "check_resolution": self.check_resolution,
        }

    def table(self) -> list[str]:
        """Text lines: one row per component."""
        lines = [f"{'comp':>4} {'points':>8} {'r':>2} {'χ':>3} {'bnd':>4} {'genus':>5}  "
                 f"{'full turns':<22} {'confidence':<10} shape"]  # fmt: skip
        for c in self.components:
            bnd = c.boundary_curves if c.dimension == 2 else c.end_points
            lines.append(
                f"{c.component:>4} {c.points:>8} {c.dimension:>2} "
                f"{_s(c.euler_characteristic):>3} {_s(bnd):>4} {_s(c.genus):>5}  "
                f"{c.full_turns!s:<22} {c.confidence:<10} {c.short()}"
            )
        return lines


def _s(v: object) -> str:
    return "-" if v is None else str(v)


def component_topology(
    result: ManifoldSet,
    *,
    check: bool = True,
    fallback: bool = True,
    face_budget: int = CA_FACE_BUDGET,
    robot=None,
    task=None,
) -> TopologyReport:
    """The topology of every component of a result (see the module docstring).

    Args:
        result: a sweep, atlas, CA or hybrid result.
        check: compute a second time at another resolution where the method
            allows it cheaply (the sweep: N' = :func:`second_resolution` (N); the CA:
            its cells merged 2^n into one).
        fallback: for sweep components left low confidence by a junction (where the
            swept joints stop parametrising the manifold), compute them from the
            cellular automaton's cubes at :data:`FALLBACK_CELL` instead (stated in
            ``notes`` and ``complex``).
        face_budget: cube faces a CA result's χ may count before its cells are merged
            (:data:`~smm_pin.topology.build.CA_FACE_BUDGET`).
        robot: the robot (reloaded from the result when None).
        task: the task (rebuilt when None).

    Returns:
        The report, components in label order.

    Raises:
        InvalidParameter: a result of a method without a complex, or without the
            data its complex needs.
    """
    t0 = time.perf_counter()
    robot = robot if robot is not None else result.load_robot()
    task = task if task is not None else result.load_task(robot)
    cx = result_complex(result, robot, task, budget=face_budget)
    singular = list(result.info.get("component_singular", []))
    other = None
    check_res = None
    if check and result.method == "sweep" and result.params.get("n"):
        n2 = second_resolution(int(result.params["n"]))
        other = sweep_complex(result, robot, task, n=n2)
        check_res = dict(other.resolution)
    elif check and result.method == "ca" and cx.point is not None:
        other = ca_complex(result, robot, task, factor=cx.resolution.get("merged", 1) + 1)
        check_res = dict(other.resolution)
    comps = entries(cx, other, check_res, result, singular)
    n = int(result.params.get("n") or 0)
    if (
        other is not None
        and result.method == "sweep"
        and any(c.confidence == "low" and c.check and not c.check["agrees"] for c in comps)
        and 2 * n - 1 != second_resolution(n)
        and n <= FINE_CHECK_MAX_N
    ):  # the coarse grid may join nearly-touching components: check on a finer one
        other = sweep_complex(result, robot, task, n=2 * n - 1)
        check_res = dict(other.resolution)
        comps = entries(cx, other, check_res, result, singular)
    if fallback and result.method == "sweep" and any(junction_low(c) for c in comps):
        comps = ca_fallback(cx, comps, task, robot)
    return TopologyReport(
        method=result.method,
        robot=result.robot,
        target=[float(v) for v in result.target],
        components=comps,
        seconds=time.perf_counter() - t0,
        check_resolution=check_res,
    )
