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

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..components.neighbors import WrappedKDTree
from ..manifold import ManifoldSet
from .build import CA_FACE_BUDGET, ca_complex, result_complex, sweep_complex
from .complex import CellComplex
from .invariants import component_invariants
from .turns import MAX_STEP, winding_lattice

__all__ = ["ComponentTopology", "TopologyReport", "component_topology", "second_resolution"]

#: The sweep's check resolution is never coarser than this.
MIN_CHECK_N = 120
#: When the coarse check disagrees, sweeps up to this N are checked again at 2N − 1.
FINE_CHECK_MAX_N = 600
#: CA cell side [rad] of the fallback for sweep components through a junction.
FALLBACK_CELL = 0.15

THEOREM = "theorem: a regular level set of the task map in joint space is orientable"


def second_resolution(n: int) -> int:
    """The sweep's check resolution: ⌈N/2⌉, or 2N − 1 when that would be under :data:`MIN_CHECK_N`.

    Coarser is cheaper (a quarter of the cells) and still a different grid: the
    check then costs about a quarter of the computation it checks.
    """
    return max(MIN_CHECK_N, (n + 1) // 2) if n >= 2 * MIN_CHECK_N else 2 * n - 1


@dataclass
class ComponentTopology:
    """The shape of one component (fields of DESIGN.md's topology JSON, and how).

    Attributes:
        component: the component label in the result.
        points: the result's points on it.
        dimension: manifold dimension r.
        closed: no boundary (None for r ≥ 3).
        boundary_curves: boundary curves (r = 2), else None.
        end_points: end points (r = 1), else None.
        boundary: per curve / end point, ``{"vertices": int, "cut_by": [...]}``
            (``"joint limit J"``, ``"collision"``, ``"unexplained"``).
        euler_characteristic: χ (None where not counted).
        orientable: True / False, None where not determined.
        orientable_from: ``"faces"`` or the theorem used.
        genus: (2 − χ)/2 for closed orientable surfaces, else None.
        full_turns: a lattice basis of the windings of its loops (each over all
            n joints, in turns).
        turning_joints: periodic joints some loop winds around.
        complex: the complex it was computed from.
        resolution: that complex's resolution.
        pieces: connected pieces of the complex (1 when sound).
        singular_cells: cells where the complex is not a manifold.
        confidence: ``"checked"``, ``"unchecked"`` or ``"low"``.
        check: the second computation's figures and whether they agree.
        notes: what lowered the confidence.
    """

    component: int
    points: int
    dimension: int
    closed: bool | None
    boundary_curves: int | None
    end_points: int | None
    boundary: list[dict] | None
    euler_characteristic: int | None
    orientable: bool | None
    orientable_from: str | None
    genus: int | None
    full_turns: list[list[int]]
    turning_joints: list[str]
    complex: str
    resolution: dict
    pieces: int
    singular_cells: int
    confidence: str = "unchecked"
    check: dict | None = None
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict:
        """JSON-ready fields."""
        return asdict(self)

    def short(self) -> str:
        """One phrase such as ``torus, turns joint1``, ``closed, genus 5``, ``disk`` or ``arc``."""
        r, chi = self.dimension, self.euler_characteristic
        if r == 2 and self.closed and self.orientable and self.genus is not None:
            name = {0: "sphere", 1: "torus"}.get(self.genus, f"closed, genus {self.genus}")
        elif r == 2 and self.boundary_curves is not None and chi is not None:
            b = self.boundary_curves
            other = f"χ {chi}, {b} boundary curves"
            name = {(1, 1): "disk", (0, 2): "annulus"}.get((chi, b), other)
        elif r == 1 and self.closed is not None:
            name = "loop" if self.closed else "arc"
        else:
            name = f"r={r}, χ {chi}"
        turns = f", turns {'+'.join(self.turning_joints)}" if self.turning_joints else ""
        low = " (low confidence)" if self.confidence == "low" else ""
        return name + turns + low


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
        """The topology JSON (DESIGN.md): ``components`` with their fields, and the source."""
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


def _describe(cx: CellComplex, k: int, result: ManifoldSet, robot, singular: bool) -> dict:
    """The fields of component k from complex cx."""
    inv = component_invariants(cx, k, collisions="collisions" in result.info)
    turns, pieces, off = winding_lattice(inv.q, inv.edges, cx.periodic)
    names = list(result.joint_names)
    r = cx.dimension
    notes = list(cx.notes)
    if off > MAX_STEP:
        notes.append(f"an edge steps {off:.2g} rad in a periodic joint: windings ambiguous")
    closed = None if (r >= 3 or inv.boundary is None) else len(inv.boundary) == 0
    for b in inv.boundary or []:  # joint numbers → names
        b["cut_by"] = [
            f"joint limit {names[int(c.split()[-1])]}" if c.startswith("joint limit") else c
            for c in b["cut_by"]
        ]
    orientable, how = inv.orientable, ("faces" if inv.orientable is not None else None)
    if orientable is None and r >= 1 and r <= 2 and not singular and cx.thickening:
        orientable, how = True, THEOREM
    if r == 1 and inv.boundary is not None:
        orientable, how = True, "every curve is orientable"
    chi = inv.euler_characteristic if cx.counts.get(k) else None
    genus = None
    if r == 2 and closed and orientable and chi is not None and chi % 2 == 0:
        genus = (2 - chi) // 2
    sound = (
        pieces == 1
        and off <= MAX_STEP
        and not any("unexplained" in b["cut_by"] for b in inv.boundary or [])
        and not (how == "faces" and orientable is False and not singular)
    )
    if pieces != 1:
        notes.append(f"the component's complex has {pieces} pieces")
    if inv.singular_cells:
        what = "edges in three or more faces" if r == 2 else "branch points"
        notes.append(
            f"{inv.singular_cells} singular cells ({what}: not a manifold there; sweep grids "
            "have them where fold curves cross and all branches meet)"
        )
    return {
        "dimension": r,
        "closed": closed,
        "boundary_curves": (len(inv.boundary) if r == 2 and inv.boundary is not None else None),
        "end_points": len(inv.boundary) if r == 1 and inv.boundary is not None else None,
        "boundary": inv.boundary,
        "euler_characteristic": chi,
        "orientable": orientable if r <= 2 else None,
        "orientable_from": how if r <= 2 else None,
        "genus": genus,
        "full_turns": turns,
        "turning_joints": [names[j] for j in range(len(names)) if any(t[j] for t in turns)],
        "complex": cx.kind,
        "resolution": cx.resolution,
        "pieces": pieces,
        "singular_cells": inv.singular_cells,
        "sound": sound,
        "manifold": inv.singular_cells == 0,
        "notes": notes,
    }


_COMPARED = ("euler_characteristic", "boundary_curves", "end_points", "full_turns", "orientable")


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
    comps = _entries(cx, other, check_res, result, robot, singular)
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
        comps = _entries(cx, other, check_res, result, robot, singular)
    if fallback and result.method == "sweep" and any(_junction_low(c) for c in comps):
        comps = _from_ca(cx, comps, task, robot)
    return TopologyReport(
        method=result.method,
        robot=result.robot,
        target=[float(v) for v in result.target],
        components=comps,
        seconds=time.perf_counter() - t0,
        check_resolution=check_res,
    )


def _junction_low(c: ComponentTopology) -> bool:
    return c.confidence == "low" and any("junction" in n for n in c.notes)


def _from_ca(
    cx: CellComplex, comps: list[ComponentTopology], task, robot
) -> list[ComponentTopology]:
    """Replace junction-low sweep entries by the CA's (matched by nearest vertices)."""
    from ..ca import cellular_automata

    ca = cellular_automata(task, cell=FALLBACK_CELL)
    if ca.n_components != len(comps):
        for c in comps:
            c.notes.append(
                f"the CA fallback (cell {FALLBACK_CELL}) found {ca.n_components} components, "
                f"the sweep {len(comps)}: not used"
            )
        return comps
    cx_ca = ca_complex(ca, robot, task)
    other = ca_complex(ca, robot, task, factor=cx_ca.resolution.get("merged", 1) + 1)
    singular = list(ca.info.get("component_singular", []))
    entries = _entries(cx_ca, other, dict(other.resolution), ca, robot, singular)
    by_label = {e.component: e for e in entries}
    out = []
    for c in comps:
        k = _match(cx, c.component, cx_ca) if _junction_low(c) else None
        if k is None or k not in by_label:
            out.append(c)
            continue
        e = by_label[k]
        e.component, e.points = c.component, c.points
        e.notes = [
            "the sweep's grid has junctions on this component (its swept joints stop "
            f"parametrising it there): computed from the CA's cubes at cell {FALLBACK_CELL} "
            f"instead (the sweep's complex gave χ {c.euler_characteristic})",
            *e.notes,
        ]
        out.append(e)
    return out


def _entries(
    cx: CellComplex,
    other: CellComplex | None,
    check_res: dict | None,
    result: ManifoldSet,
    robot,
    singular: list,
) -> list[ComponentTopology]:
    """One entry per component of ``result``, checked against ``other`` when given."""
    comps: list[ComponentTopology] = []
    sizes = dict(zip(result.labels, result.component_sizes, strict=True))
    for k in result.labels:
        sing = bool(singular[k]) if k < len(singular) else False
        if k not in cx.counts and not np.any(cx.label == k):
            comps.append(_empty(k, sizes[k], cx, sing))
            continue
        d = _describe(cx, k, result, robot, sing)
        sound = d.pop("sound")
        manifold = d.pop("manifold")
        entry = ComponentTopology(component=int(k), points=int(sizes[k]), **d)
        if other is not None:
            k2 = _match(cx, k, other)
            if k2 is None:
                entry.check = {"resolution": check_res, "agrees": False, "why": "no match"}
            else:
                d2 = _describe(other, k2, result, robot, sing)
                agrees = all(d2[f] == d[f] for f in _COMPARED)
                d2.pop("manifold")
                entry.check = {
                    "resolution": check_res,
                    "agrees": bool(agrees),
                    **{f: d2[f] for f in _COMPARED},
                }
                sound = sound and agrees and d2["sound"]
            entry.confidence = "checked" if sound else "low"
        else:
            entry.confidence = "unchecked" if sound and manifold else "low"
        comps.append(entry)
    return comps


def _empty(k: int, points: int, cx: CellComplex, singular: bool) -> ComponentTopology:
    """A component with no cells (a singular component the atlas gave no chart)."""
    why = "no cells: a singular component" if singular else "no cells for this component"
    return ComponentTopology(
        component=int(k), points=int(points), dimension=cx.dimension, closed=None,
        boundary_curves=None, end_points=None, boundary=None, euler_characteristic=None,
        orientable=None, orientable_from=None, genus=None, full_turns=[], turning_joints=[],
        complex=cx.kind, resolution=cx.resolution, pieces=0, singular_cells=0,
        confidence="low", notes=[why],
    )  # fmt: skip


def _match(cx: CellComplex, k: int, other: CellComplex) -> int | None:
    """The label of ``other`` whose vertices lie nearest component ``k``'s (majority vote)."""
    mine = np.flatnonzero(cx.label == k)
    keep = other.label >= 0
    if mine.size == 0 or not keep.any():
        return None
    pick = mine[:: max(1, math.ceil(mine.size / 200))]
    tree = WrappedKDTree(other.q[keep], other.periodic)
    _, idx = tree.query(cx.q[pick])
    votes = other.label[keep][np.asarray(idx).reshape(-1)]
    return int(np.bincount(votes).argmax())
