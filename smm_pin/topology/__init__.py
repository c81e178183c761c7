"""The shape of every component of a result: topology, full turns, cyclic self-motions.

:func:`component_topology` (``smm topology F.npz``) builds a cell complex from
a result (:mod:`~smm_pin.topology.complex`: the sweep's grid with its seams and
folds; :mod:`~smm_pin.topology.cubes`: the CA's occupied cells;
:mod:`~smm_pin.topology.charts`: the atlas's chart polygons), reads each
component's invariants off its own cells (:mod:`~smm_pin.topology.invariants`)
and its full turns off its loops (:mod:`~smm_pin.topology.turns`), and reports
them with how, at what resolution and how sure: :mod:`~smm_pin.topology.build`
(which complex for which result), :mod:`~smm_pin.topology.component` (one
component's record), :mod:`~smm_pin.topology.check` (the second resolution, the CA
fallback at junctions), :mod:`~smm_pin.topology.report` (the entry point).
"""

from .build import complex_edges
from .complex import CellComplex, grid_complex
from .cubes import cube_complex
from .report import ComponentTopology, TopologyReport, component_topology
from .turns import winding_lattice

__all__ = [
    "CellComplex",
    "ComponentTopology",
    "TopologyReport",
    "complex_edges",
    "component_topology",
    "cube_complex",
    "grid_complex",
    "winding_lattice",
]
