"""Continuation on any URDF robot: atlases of charts (r ≥ 2) and traced curves (r = 1).

Henderson's multiple-parameter continuation as interpreted by Jaillet & Porta
(paper §4, with its typos corrected: docs/methods/atlas.md), built on Pinocchio through
:mod:`smm_pin.kinematics.tasks` and :func:`smm_pin.kinematics.newton.project`.

Entry points:

- :func:`build_atlas(task, seed=None, *, sigma=0.3, epsilon=0.1, theta=π/6, beta=0.8, …)
  <smm_pin.atlas.build.build_atlas>`: the manifold through one seed;
- :func:`all_components(task, *, seeding="finder", …) <smm_pin.atlas.build.all_components>`:
  every disjoint manifold, seeded by a complete finder (the sweep where a plugin
  applies, else the cellular automaton) whose every point is checked to be
  covered (:mod:`~smm_pin.atlas.cover`), or ``seeding="random"``: random starts
  until the Good–Turing unseen mass meets a bound (never ``complete``).

Both return a :class:`~smm_pin.manifold.ManifoldSet` with ``method == "atlas"``,
``q`` = the chart centres (K × n; :func:`all_components` appends the finder's
points of singular components, which carry no chart) and ``component`` their
labels. The chart
data are in ``result.arrays`` (and in the ``.npz`` file under the same names);
K charts, n joints, r = manifold dimension:

``chart_centres`` (K, n) float64
    q_c, the same rows as ``q`` [rad / m].
``chart_bases`` (K, n, r) float64
    Φ_c, orthonormal tangent bases; tangent coordinates of q near chart c are
    ``chart_bases[c].T @ wrapped_delta(q, chart_centres[c], robot.periodic)``.
``chart_vertices`` (V, r) float64 and ``chart_vertex_offsets`` (K + 1,) int64
    chart domains in tangent coordinates: the vertices of chart c are
    ``chart_vertices[off[c]:off[c + 1]]`` (counter-clockwise polygon for r = 2,
    ``[lo], [hi]`` for r = 1, an unordered vertex set for r ≥ 3); map them to
    joint space with φ_c (:func:`~smm_pin.atlas.chart.chart_point`).
``chart_edges`` (E, 2) int64
    the chart adjacency graph, pairs (i, j), i < j: neighbouring charts whose
    domains cut each other (centres within 2σ on the same sheet; for r = 1
    consecutive points of a curve, plus the closing edge of a closed loop).
    Walking these edges moves along the manifold in steps of at most 2σ.
``chart_component`` (K,) int64
    component label of each chart (= ``component``), largest first.
``chart_boundary`` (K,) bool
    charts cut by a boundary (joint limit, singularity, no valid extension);
    for r = 1 the two ends of an open arc.
``chart_residual`` (K,) float64
    task error at each centre [m / rad].
``curve_closed`` (C,) bool (r = 1 only)
    per component: True for a closed loop, False for an arc ended by a boundary.

Modules: :mod:`~smm_pin.atlas.chart` (charts, φ and φ⁻¹),
:mod:`~smm_pin.atlas.polytope` (interval, exact polygon, general polytope),
:mod:`~smm_pin.atlas.index` (incremental wrap-around neighbour search),
:mod:`~smm_pin.atlas.atlas` (the loop), :mod:`~smm_pin.atlas.curve` (r = 1),
:mod:`~smm_pin.atlas.cuts` (why charts were cut: limit, singularity, step floor),
:mod:`~smm_pin.atlas.seeds` (seeding), :mod:`~smm_pin.atlas.cover` (covering a
finder's components, checked), :mod:`~smm_pin.atlas.partition` (one atlas per component
of a complete finder: the finder decides the count), :mod:`~smm_pin.atlas.build` (entry points),
:mod:`~smm_pin.bench.atlas` (``smm bench`` cases).
"""

from .atlas import AtlasBuilder
from .build import all_components, build_atlas
from .chart import Chart, chart_coordinates, chart_point, principal_cosine, tangent_space
from .curve import CurveBuilder
from .polytope import ChartDomain, Interval, Polygon, Polytope, make_domain

__all__ = [
    "AtlasBuilder",
    "Chart",
    "ChartDomain",
    "CurveBuilder",
    "Interval",
    "Polygon",
    "Polytope",
    "all_components",
    "build_atlas",
    "chart_coordinates",
    "chart_point",
    "make_domain",
    "principal_cosine",
    "tangent_space",
]
