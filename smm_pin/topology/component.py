"""One component's topology: the :class:`ComponentTopology` record and how it is read.

:func:`describe` turns a component's cells (:mod:`~smm_pin.topology.invariants`,
:mod:`~smm_pin.topology.turns`) into the fields of the topology JSON (docs/topology.md), and
decides whether the complex is *sound* (one piece, windings unambiguous, every
boundary explained, orientable where the faces can say). Orientability without faces
(occupied-cell thickenings): a regular level set of the task map in the (orientable)
joint space is orientable, its normal bundle being trivialised by the task's
gradients; used only for components the method found non-singular.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from ..manifold import ManifoldSet
from .complex import CellComplex
from .invariants import component_invariants
from .turns import MAX_STEP, winding_lattice

__all__ = ["COMPARED", "ComponentTopology", "THEOREM", "describe", "empty_entry"]

THEOREM = "theorem: a regular level set of the task map in joint space is orientable"


@dataclass
class ComponentTopology:
    """The shape of one component (fields of the topology JSON, docs/topology.md, and how).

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


def describe(cx: CellComplex, k: int, result: ManifoldSet, singular: bool) -> dict:
    """The fields of component ``k`` read off complex ``cx``, plus ``sound`` and ``manifold``.

    Args:
        cx: the complex.
        k: the component label.
        result: the result (joint names, whether it had a collision model).
        singular: the method flagged the component singular.
    """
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


#: Fields that must agree between the two resolutions of a check.
COMPARED = ("euler_characteristic", "boundary_curves", "end_points", "full_turns", "orientable")


def empty_entry(k: int, points: int, cx: CellComplex, singular: bool) -> ComponentTopology:
    """A component with no cells (a singular component the atlas gave no chart)."""
    why = "no cells: a singular component" if singular else "no cells for this component"
    return ComponentTopology(
        component=int(k), points=int(points), dimension=cx.dimension, closed=None,
        boundary_curves=None, end_points=None, boundary=None, euler_characteristic=None,
        orientable=None, orientable_from=None, genus=None, full_turns=[], turning_joints=[],
        complex=cx.kind, resolution=cx.resolution, pieces=0, singular_cells=0,
        confidence="low", notes=[why],
    )  # fmt: skip
