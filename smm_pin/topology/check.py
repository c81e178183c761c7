"""The second computation behind a component's confidence, and the CA fallback.

- :func:`second_resolution`: the sweep's check grid, N' = ⌈N/2⌉ (2N − 1 below
  :data:`MIN_CHECK_N`); when it disagrees — a coarse grid can join nearly-touching
  components — :func:`~smm_pin.topology.report.component_topology` checks again at
  2N − 1 for N ≤ :data:`FINE_CHECK_MAX_N`;
- :func:`entries`: one :class:`~smm_pin.topology.component.ComponentTopology` per
  component, compared field by field with the matching component of the second complex
  (:func:`match_label`: majority of nearest vertices);
- :func:`ca_fallback`: sweep components left low by a junction (the swept joints stop
  parametrising the manifold there) are computed from the CA's cubes at
  :data:`FALLBACK_CELL` instead, stated in their notes.
"""

from __future__ import annotations

import math

import numpy as np

from ..components.neighbors import WrappedKDTree
from ..manifold import ManifoldSet
from .build import ca_complex
from .complex import CellComplex
from .component import COMPARED, ComponentTopology, describe, empty_entry

__all__ = [
    "FALLBACK_CELL",
    "FINE_CHECK_MAX_N",
    "MIN_CHECK_N",
    "ca_fallback",
    "entries",
    "junction_low",
    "match_label",
    "second_resolution",
]

#: The sweep's check resolution is never coarser than this.
MIN_CHECK_N = 120
#: When the coarse check disagrees, sweeps up to this N are checked again at 2N − 1.
FINE_CHECK_MAX_N = 600
#: CA cell side [rad] of the fallback for sweep components through a junction.
FALLBACK_CELL = 0.15


def second_resolution(n: int) -> int:
    """The sweep's check resolution: ⌈N/2⌉, or 2N − 1 when that would be under :data:`MIN_CHECK_N`.

    Coarser is cheaper (a quarter of the cells) and still a different grid: the
    check then costs about a quarter of the computation it checks.
    """
    return max(MIN_CHECK_N, (n + 1) // 2) if n >= 2 * MIN_CHECK_N else 2 * n - 1


def junction_low(c: ComponentTopology) -> bool:
    """A low-confidence entry whose notes name a junction."""
    return c.confidence == "low" and any("junction" in n for n in c.notes)


def ca_fallback(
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
    found = entries(cx_ca, other, dict(other.resolution), ca, singular)
    by_label = {e.component: e for e in found}
    out = []
    for c in comps:
        k = match_label(cx, c.component, cx_ca) if junction_low(c) else None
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


def entries(
    cx: CellComplex,
    other: CellComplex | None,
    check_res: dict | None,
    result: ManifoldSet,
    singular: list,
) -> list[ComponentTopology]:
    """One entry per component of ``result``, checked against ``other`` when given.

    Args:
        cx: the result's complex.
        other: the complex of the second computation, or None.
        check_res: its resolution (recorded in each entry's ``check``).
        result: the result (labels, sizes, joint names).
        singular: per component, whether the method flagged it singular.
    """
    comps: list[ComponentTopology] = []
    sizes = dict(zip(result.labels, result.component_sizes, strict=True))
    for k in result.labels:
        sing = bool(singular[k]) if k < len(singular) else False
        if k not in cx.counts and not np.any(cx.label == k):
            comps.append(empty_entry(k, sizes[k], cx, sing))
            continue
        d = describe(cx, k, result, sing)
        sound = d.pop("sound")
        manifold = d.pop("manifold")
        entry = ComponentTopology(component=int(k), points=int(sizes[k]), **d)
        if other is not None:
            k2 = match_label(cx, k, other)
            if k2 is None:
                entry.check = {"resolution": check_res, "agrees": False, "why": "no match"}
            else:
                d2 = describe(other, k2, result, sing)
                agrees = all(d2[f] == d[f] for f in COMPARED)
                d2.pop("manifold")
                entry.check = {
                    "resolution": check_res,
                    "agrees": bool(agrees),
                    **{f: d2[f] for f in COMPARED},
                }
                sound = sound and agrees and d2["sound"]
            entry.confidence = "checked" if sound else "low"
        else:
            entry.confidence = "unchecked" if sound and manifold else "low"
        comps.append(entry)
    return comps


def match_label(cx: CellComplex, k: int, other: CellComplex) -> int | None:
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
