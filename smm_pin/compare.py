"""Run the methods on one task and compare them: the paper's Table 2, measured here.

:func:`compare_methods` runs each method ``repeat`` times (median wall time),
matches every result's components against a reference
(:func:`smm_pin.components.matching.match_components`: the sweep when it applies, else
the cellular automaton), and collects points, components, coverage of each
method by the reference and of the reference by it, and the largest residual.
Disagreements — a component one method has and another lacks, and, with a
collision model on the robot, points of any method that collide — are listed.

The default line-up (:func:`default_methods`) for a robot a sweep plugin
models: sweep N = 300 (with ``full``: N = 6000 and N = 300 refined), the atlas
with the paper's parameters on all components seeded by random starts only
(the pure continuation method), the cellular automaton, and the hybrid. For
other robots: CA, atlas and hybrid (CA finder).

Memory: each method's previous result is dropped before it runs again, so
``repeat`` does not raise the peak. With ``full`` the N = 6000 sweep sets it:
:func:`full_compare_bytes` is that sweep's own estimate plus
:data:`FULL_REST_BYTES` for everything else alive meanwhile, checked against
the memory budget before anything runs. Measured on the paper's case
(``/usr/bin/time -v smm compare --full``, 2-core VM): 4.0 GB peak resident with
``--repeat 1``; 5.8 GB with ``--repeat 2`` before the previous result was
dropped between runs.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from .components.matching import ComponentMatch, match_components
from .exceptions import InvalidParameter
from .kinematics.tasks import Task
from .manifold import ManifoldSet
from .validation import check_memory

__all__ = [
    "COMPARE_FACE_BUDGET",
    "COMPLETENESS_FIELDS",
    "Comparison",
    "FULL_N",
    "FULL_REST_BYTES",
    "PAPER_TABLE2",
    "PAPER_TARGET",
    "colliding_points",
    "compare_methods",
    "compare_results",
    "default_methods",
    "full_compare_bytes",
    "is_paper_case",
    "result_topology",
]

#: The paper's Table 2 (i7-9700F, Python): method → (runtime [s], points).
PAPER_TABLE2: dict[str, tuple[float, float | None]] = {
    "sweep": (0.46, 144_648),
    "sweep-6000": (165.46, 5.7e7),
    "atlas": (11.9, 2_227),
    "ca": (11_347.0, None),
}

#: The paper's target (Table 2) [m].
PAPER_TARGET = (0.2, 0.0, 0.3)
#: The completeness fields (docs/formats.md) copied from each result's ``info`` into its row.
COMPLETENESS_FIELDS = (
    "complete",
    "component_hits",
    "unseen_mass",
    "unseen_bound",
    "samples",
    "component_singular",
    "empty_reason",
)

Runner = Callable[[Task], ManifoldSet]

#: The sweep's N of ``full`` comparisons (the paper's largest).
FULL_N = 6000
#: What a ``full`` comparison holds beside the N = 6000 sweep's own peak [bytes]: the
#: interpreter and libraries, the smaller results, the CA's working set (512 MiB; measured
#: on the paper's case: 4.0 GB peak resident in all, the sweep alone 3.1 GB).
FULL_REST_BYTES = 512 * 2**20


def full_compare_bytes(task: Task) -> float:
    """Estimated peak memory [bytes] of ``compare_methods(task, full=True)``.

    The N = :data:`FULL_N` sweep's estimate (:func:`smm_pin.sweep.grid.sweep_bytes`,
    from a coarse N = 33 sweep) plus :data:`FULL_REST_BYTES`; 0 when no sweep
    plugin models the task (``full`` then adds nothing).
    """
    from .finder import sweep_applies

    if not sweep_applies(task, complete=False):
        return 0.0
    from .sweep.grid import sweep_bytes
    from .sweep.plugin import find_plugin

    plug = find_plugin(task.robot, task.frame).bind(task)
    target = np.asarray(task.target_numbers(), dtype=float)
    return sweep_bytes(plug, task.robot, target, FULL_N) + FULL_REST_BYTES


def default_methods(
    task: Task, *, full: bool = False, ca_cell: float = 0.05, rng: int = 0
) -> dict[str, Runner]:
    """The methods compared by ``smm compare``, by name.

    Args:
        task: the task.
        full: add the sweep at N = 6000 and the refined N = 300 sweep.
        ca_cell: cellular-automaton cell side [rad].
        rng: seed of the atlas's random starts.

    Returns:
        Name → function of the task returning a result; the reference first.
    """
    from .atlas import all_components
    from .ca import cellular_automata
    from .finder import sweep_applies
    from .hybrid import hybrid

    methods: dict[str, Runner] = {}
    # the sweep is the reference only where it is a complete finder; else CA is
    if not sweep_applies(task, complete=True):
        methods["ca"] = lambda t: cellular_automata(t, cell=ca_cell)
    if sweep_applies(task, complete=False):
        from .sweep import sweep

        methods["sweep"] = lambda t: sweep(t, n=300)
        if full:
            check_memory(
                f"smm compare --full (the sweep at N = {FULL_N} and the other methods)",
                full_compare_bytes(task),
                "run without --full",
            )
            methods["sweep-6000"] = lambda t: sweep(t, n=FULL_N, progress=False)
            methods["sweep-refined"] = lambda t: sweep(t, n=300, refine=True)
    methods.setdefault("ca", lambda t: cellular_automata(t, cell=ca_cell))
    methods["atlas"] = lambda t: all_components(t, finder="ca", rng=rng)
    methods["hybrid"] = lambda t: hybrid(t, ca_cell=max(ca_cell, 0.1))
    return methods


@dataclass
class Comparison:
    """Results of several methods on one task, matched against a reference.

    Attributes:
        results: the (last) result of each method, by name.
        reference: the name of the result the others are matched against.
        matches: per other method, its component matches with the reference.
        disagreements: everything that did not pair up, as sentences.
        seconds: per method, the wall time of each run [s].
        paper: the paper's figures by method name (:data:`PAPER_TABLE2` for the
            paper's own case, else empty).
        topology: per method, each component's shape in a phrase
            (:meth:`smm_pin.topology.ComponentTopology.short`, ``"closed, genus 5, turns
            joint1+…"``), from :func:`result_topology`.
    """

    results: dict[str, ManifoldSet]
    reference: str
    matches: dict[str, list[ComponentMatch]]
    disagreements: list[str]
    seconds: dict[str, list[float]] = field(default_factory=dict)
    paper: dict[str, tuple[float, float | None]] = field(default_factory=dict)
    topology: dict[str, list[str]] = field(default_factory=dict)

    @property
    def agree(self) -> bool:
        """True when every method has the reference's components, all matched."""
        n_ref = self.results[self.reference].n_components
        return not self.disagreements and all(
            r.n_components == n_ref and len(self.matches.get(name, [])) == n_ref
            for name, r in self.results.items()
            if name != self.reference
        )

    def rows(self) -> list[dict]:
        """One row per method: median time, points, components, coverage, residual."""
        out = []
        for name, r in self.results.items():
            times = self.seconds.get(name) or [r.seconds]
            paper = self.paper.get(name)
            row = {
                "method": name,
                "median_s": statistics.median(times),
                "runs": len(times),
                "paper_s": paper[0] if paper else None,
                "paper_points": paper[1] if paper else None,
                "points": r.points,
                "components": r.n_components,
                "component_sizes": r.component_sizes,
                "max_residual": r.max_residual,
                "min_clearance": r.info.get("min_clearance"),
                "coverage_of_ref": None,
                "coverage_by_ref": None,
                "topology": self.topology.get(name),
                **{k: r.info.get(k) for k in COMPLETENESS_FIELDS},
            }
            if name != self.reference:
                ms = self.matches.get(name, [])
                row["matched"] = len(ms)
                row["coverage_of_ref"] = max((m.coverage_ab for m in ms), default=None)
                row["coverage_by_ref"] = max((m.coverage_ba for m in ms), default=None)
            out.append(row)
        return out

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "reference": self.reference,
            "agree": self.agree,
            "rows": self.rows(),
            "matches": {name: [m.__dict__ for m in ms] for name, ms in self.matches.items()},
            "disagreements": list(self.disagreements),
        }

    def table(self) -> str:
        """The comparison as a Markdown table (the paper's Table 2 beside this machine's)."""
        head = (
            "| method | median s (runs) | paper s | points | paper points | components "
            f"| covers {self.reference} [rad] | covered by {self.reference} [rad] "
            "| max residual | complete (unseen mass ≤ bound; hits per component) | topology |"
        )
        lines = [head, "|" + "---|" * 11]
        for row in self.rows():
            lines.append(
                f"| {row['method']} | {row['median_s']:.4g} ({row['runs']}) "
                f"| {_num(row['paper_s'])} | {row['points']:,} | {_num(row['paper_points'])} "
                f"| {row['components']} {row['component_sizes']} "
                f"| {_num(row['coverage_of_ref'])} | {_num(row['coverage_by_ref'])} "
                f"| {row['max_residual']:.1e} | {_completeness(row)} "
                f"| {'; '.join(row['topology']) if row['topology'] else '–'} |"
            )
        return "\n".join(lines)


def _completeness(row: dict) -> str:
    """``yes``/``no`` with the unseen mass, its bound and the hits, or ``–`` when not reported."""
    if row.get("complete") is None:
        return "–"
    text = "yes" if row["complete"] else "no"
    if row.get("unseen_mass") is not None:
        text += f" (U = {row['unseen_mass']:.3g}, bound {row['unseen_bound']:g};"
        text += f" hits {row['component_hits']})"
    singular = row.get("component_singular") or []
    if any(singular):
        text += f"; singular {[k for k, v in enumerate(singular) if v]}"
    return text


#: Cube faces the topology column counts for a CA result before merging its cells (a
#: quarter of the default: the column costs ``smm demo`` well under a second).
COMPARE_FACE_BUDGET = 3_000_000


def result_topology(result: ManifoldSet) -> list[str]:
    """Each component's shape in a phrase (with the check at a second resolution).

    A result whose method has no complex, or whose complex cannot be built, gives
    one entry saying why (the comparison never fails on it).
    """
    from .exceptions import SmmError
    from .topology import component_topology

    try:
        report = component_topology(result, face_budget=COMPARE_FACE_BUDGET)
    except SmmError as err:
        return [f"not computed: {err}"]
    return [f"{c.component}: {c.short()}" for c in report.components]


def _num(v: float | None) -> str:
    if v is None:
        return "–"
    if isinstance(v, float) and v >= 1e6:
        return f"{v:.2g}"
    if isinstance(v, int) or float(v).is_integer():
        return f"{int(v):,}"
    return f"{v:.3g}"


def compare_results(
    results: Mapping[str, ManifoldSet],
    periodic: np.ndarray,
    *,
    reference: str | None = None,
    seconds: Mapping[str, list[float]] | None = None,
) -> Comparison:
    """Match every result against a reference and collect coverage and disagreements.

    Args:
        results: results of one task by method name (at least one).
        periodic: the robot's periodic-joint mask, shape (n,).
        reference: which result the others are matched against (the first when None).
        seconds: per method, wall times of repeated runs [s].

    Returns:
        The :class:`Comparison`.
    """
    if not results:
        raise InvalidParameter("results", {}, "at least one result")
    names = list(results)
    ref = reference or names[0]
    if ref not in results:
        raise InvalidParameter("reference", ref, f"one of {names}")
    matches: dict[str, list[ComponentMatch]] = {}
    issues: list[str] = []
    for name in names:
        if name == ref:
            continue
        ms, bad = match_components(results[ref], results[name], periodic)
        matches[name] = ms
        issues += [f"{ref} vs {name}: {s}" for s in bad]
        if results[name].n_components != results[ref].n_components:
            issues.append(
                f"{ref} has {results[ref].n_components} components, "
                f"{name} has {results[name].n_components}"
            )
    return Comparison(dict(results), ref, matches, issues, dict(seconds or {}))


def compare_methods(
    task: Task,
    methods: Mapping[str, Runner] | None = None,
    *,
    repeat: int = 1,
    progress: Callable[[str], None] | None = None,
    **options,
) -> Comparison:
    """Run methods on one task ``repeat`` times each and compare their results.

    Args:
        task: the task.
        methods: name → runner; :func:`default_methods` (with ``options``) when None.
            The first is the reference.
        repeat: runs per method; the table gives the median wall time.
        progress: called with a line of text before each method runs.
        **options: passed to :func:`default_methods` (``full``, ``ca_cell``, ``rng``).

    Returns:
        The :class:`Comparison` (the last run's result of each method).
    """
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        raise InvalidParameter("repeat", repeat, "an integer ≥ 1")
    methods = dict(methods) if methods is not None else default_methods(task, **options)
    results: dict[str, ManifoldSet] = {}
    seconds: dict[str, list[float]] = {}
    for name, run in methods.items():
        if progress is not None:
            progress(f"running {name} ({repeat}×)")
        times = []
        for _ in range(repeat):
            results.pop(name, None)  # not two N = 6000 sweeps alive at once (5.8 GB)
            t0 = time.perf_counter()
            results[name] = run(task)
            times.append(time.perf_counter() - t0)
        seconds[name] = times
    comparison = compare_results(results, task.robot.periodic, seconds=seconds)
    comparison.topology = {name: result_topology(r) for name, r in results.items()}
    comparison.disagreements += colliding_points(results, task.robot)
    if is_paper_case(task):
        comparison.paper = dict(PAPER_TABLE2)
    return comparison


def colliding_points(results: Mapping[str, ManifoldSet], robot) -> list[str]:
    """With a collision model on ``robot``: one sentence per result that has colliding points.

    Args:
        results: results of one task by method name.
        robot: the robot they were computed on (``robot.collisions`` None: no check).

    Returns:
        Sentences such as ``"atlas: 12 of 2,227 points collide"`` (empty when all are free).
    """
    model = getattr(robot, "collisions", None)
    if model is None:
        return []
    out = []
    for name, r in results.items():
        if r.points:
            bad = int(np.count_nonzero(~np.asarray(model.is_free(r.q), dtype=bool)))
            if bad:
                out.append(f"{name}: {bad:,} of {r.points:,} points collide")
    return out


def is_paper_case(task: Task) -> bool:
    """True for the paper's Table 2 case: dh5, position task at [0.2, 0, 0.3] m."""
    return (
        task.robot.source == "dh5"
        and task.kind == "position"
        and np.allclose(task.target_numbers(), PAPER_TARGET, atol=1e-12)
    )
