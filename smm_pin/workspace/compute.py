"""One map row per target: run a method, reduce its result to figures.

This is the code a Dask worker runs. :func:`compute_batch` takes a plain
``spec`` dict (robot, task, method, parameters; see :func:`make_spec`) and a
list of targets, loads the robot once per process, and returns one row (a
dict of JSON-ready values) per target. A target whose computation raises
gives a row with its ``error`` and no figures; it is never retried.

Row fields (the map's columns, :data:`smm_pin.workspace.store.SCHEMA`):
``reachable`` (points found), ``components``, ``points``, ``noise_points``,
``component_sizes`` (points per component), ``component_measure`` (see
:data:`MEASURES`), ``component_closed`` (no point within one resolution step
of a bounded joint's limit: a manifold without boundary; always true when
every joint is periodic), ``singular`` and ``singular_source`` (the method's
``component_singular`` when it reports one, else a rank test of the task
Jacobian on up to :data:`SINGULAR_SAMPLE` points of the result), the method's
completeness keys passed through when present (:data:`PASSTHROUGH`),
``max_residual``, ``seconds`` (wall time of the target, method and figures) and
``error``.
"""

from __future__ import annotations

import functools
import json
import math
import time

import numpy as np

from ..exceptions import InvalidParameter
from ..manifold import ManifoldSet

__all__ = [
    "DEFAULT_PARAMS",
    "MEASURES",
    "METHODS",
    "PASSTHROUGH",
    "SINGULAR_RTOL",
    "SINGULAR_SAMPLE",
    "compute_batch",
    "compute_target",
    "make_spec",
    "result_row",
]

#: Methods a map runs (``auto``: the sweep when a plugin models the robot, else CA).
METHODS = ("auto", "ca", "hybrid", "sweep")
#: Default parameters per method (CA: the finder's cell, coarser than ``smm ca`` — a map has
#: many targets —, and the automaton's own seed budget and stopping rule, issue 19).
DEFAULT_PARAMS: dict[str, dict] = {
    "sweep": {"n": 300, "cluster": "grid"},
    "ca": {"cell": 0.1, "seeds": 4096, "seed": 0, "max_cells": 500_000},
    "hybrid": {"finder": "auto", "sweep_n": 300, "ca_cell": 0.1},
}
_ALLOWED = {
    "sweep": ("n", "cluster", "refine", "noise_fraction", "eps", "check"),
    "ca": ("cell", "seeds", "seed", "max_cells", "margin"),
    "hybrid": (
        "finder",
        *("sweep_n", "ca_cell", "sigma", "epsilon", "theta", "beta", "alpha_min", "max_charts"),
    ),
}
#: What ``component_measure`` is, per method (None: not measured).
MEASURES: dict[str, str | None] = {
    "sweep": "grid measure: points × the swept-joint grid cell [rad^r] (the area of the "
    "component's projection on the swept joints, summed over branches; the duplicated "
    "±π row of a full-turn axis is counted, as in the point count; not measured where the "
    "grid is not N uniform values of joints, as on ssik's exact t axis)",
    "hybrid": "atlas chart domains: the sum of the chart polygons' areas (r = 2) or "
    "interval lengths (r = 1) in tangent coordinates [rad^r]; not measured for r ≥ 3",
    "ca": None,
}
#: Keys of the result's ``info`` copied to the row when the method reports them.
PASSTHROUGH = ("complete", "unseen_mass", "component_hits", "component_singular", "empty_reason")
#: Points of a result tested for a singular task Jacobian when the method does not say.
SINGULAR_SAMPLE = 32
#: A configuration is singular when σ_min / σ_max of its task Jacobian is below this.
SINGULAR_RTOL = 1e-6
#: Below this many labels, component sizes are counted label by label.
_FEW_LABELS = 16


def make_spec(
    robot: str,
    task: str,
    method: str,
    params: dict | None = None,
    *,
    frame: str | None = None,
    locked_joints: list[str] | None = None,
    orientation: list[float] | None = None,
    tool_axis: str = "z",
    collisions: dict | None = None,
) -> dict:
    """The plain description of a map's computation that workers receive.

    Args:
        robot: robot source (``dh5``, a name, a URDF path).
        task: ``position``, ``pose`` or ``axis``.
        method: ``sweep``, ``ca`` or ``hybrid`` (resolve ``auto`` first).
        params: method parameters; missing ones take :data:`DEFAULT_PARAMS`.
        frame: task frame (None: the robot's tool frame).
        locked_joints: joints to lock (None: the robot's default).
        orientation: the fixed part of every target: roll pitch yaw [rad] for a
            pose task, a direction dx dy dz for an axis task; None for position.
        tool_axis: axis task's tool axis (``x``, ``y`` or ``z``).
        collisions: the collision model's settings
            (:meth:`~smm_pin.collision.CollisionModel.to_dict`, obstacles inline), or
            None for none; every worker rebuilds the same model.

    Raises:
        InvalidParameter: an unknown method or parameter, or a missing/extra orientation.
    """
    if method not in _ALLOWED:
        raise InvalidParameter("method", method, f"one of {', '.join(sorted(_ALLOWED))}")
    params = {**DEFAULT_PARAMS[method], **(params or {})}
    unknown = sorted(set(params) - set(_ALLOWED[method]))
    if unknown:
        raise InvalidParameter(
            f"{method} parameter", unknown[0], f"one of {', '.join(_ALLOWED[method])}"
        )
    if task not in ("position", "pose", "axis"):
        raise InvalidParameter("task", task, "position, pose or axis")
    if task == "position" and orientation is not None:
        raise InvalidParameter("orientation", orientation, "none for a position task")
    if task != "position":
        what = "roll pitch yaw [rad]" if task == "pose" else "a direction dx dy dz"
        try:
            o = [float(v) for v in np.ravel(orientation)] if orientation is not None else []
        except (TypeError, ValueError) as err:
            raise InvalidParameter("orientation", orientation, what) from err
        if len(o) != 3 or not all(math.isfinite(v) for v in o):
            raise InvalidParameter("orientation", orientation, f"three finite numbers: {what}")
        orientation = o
    return {
        "robot": str(robot),
        "frame": frame,
        "locked_joints": None if locked_joints is None else list(locked_joints),
        "task": task,
        "orientation": orientation,
        "tool_axis": tool_axis,
        "method": method,
        "params": params,
        # only when on, so maps computed before collisions existed still resume
        **({"collisions": collisions} if collisions is not None else {}),
    }


@functools.lru_cache(maxsize=8)
def _robot(key: str):
    from ..kinematics.catalog import load_robot

    d = json.loads(key)
    robot = load_robot(d["robot"], frame=d["frame"], locked_joints=d["locked_joints"])
    if d.get("collisions") is not None:
        from ..collision import CollisionModel

        robot.collisions = CollisionModel.from_dict(robot, d["collisions"])
    return robot


def _load_robot(spec: dict):
    key = {k: spec.get(k) for k in ("robot", "frame", "locked_joints", "collisions")}
    return _robot(json.dumps(key, sort_keys=True))


def _task(robot, spec: dict, point):
    from ..kinematics.tasks import make_task

    numbers = [float(v) for v in point] + list(spec["orientation"] or [])
    options = {"tool_axis": spec["tool_axis"]} if spec["task"] == "axis" else {}
    return make_task(robot, spec["task"], numbers, spec["frame"], **options)


def _run(task, method: str, params: dict) -> ManifoldSet:
    if method == "sweep":
        from ..sweep import sweep

        return sweep(task, **params)
    if method == "ca":
        from ..ca import cellular_automata

        return cellular_automata(task, **params)
    from ..hybrid import hybrid

    return hybrid(task, **params)


def _components(result: ManifoldSet) -> tuple[np.ndarray, np.ndarray]:
    """Labels present (noise excluded) and their sizes.

    A few labels (the usual case): one ``count_nonzero`` per label, about 2×
    faster than ``np.bincount`` on 10⁵ points here; many labels: one bincount.
    """
    comp = result.component
    top = int(comp.max()) if comp.size else -1
    if top < _FEW_LABELS:
        counts = np.array([np.count_nonzero(comp == k) for k in range(top + 1)], dtype=np.int64)
    else:
        counts = np.bincount(comp + 1)[1:]  # noise (−1) counted in bin 0, dropped
    labels = np.flatnonzero(counts)
    return labels, counts[labels]


def _measure(result: ManifoldSet, robot, labels, sizes) -> list[float] | None:
    """Per-component measure of :data:`MEASURES`, or None."""
    if result.method == "sweep":
        names = result.info.get("swept_joints", [])
        n = int(result.params["n"])
        # only a uniform grid over joint ranges has one cell size: not ssik's exact t axis
        # (more values than N) nor its spin coordinates
        if result.info.get("grid") != [n] * len(names) or not set(names) <= set(robot.joint_names):
            return None
        swept = [robot.joint_names.index(j) for j in names]
        cell = math.prod((robot.upper[j] - robot.lower[j]) / (n - 1) for j in swept)
        return [float(s * cell) for s in sizes]
    verts = result.arrays.get("chart_vertices")
    offsets = result.arrays.get("chart_vertex_offsets")
    if verts is None or offsets is None or verts.ndim != 2 or verts.shape[1] > 2:
        return None
    area = np.zeros(len(offsets) - 1)
    for c in range(len(offsets) - 1):
        v = verts[offsets[c] : offsets[c + 1]]
        if verts.shape[1] == 1:
            area[c] = float(np.ptp(v[:, 0])) if len(v) else 0.0
        elif len(v) >= 3:
            x, y = v[:, 0], v[:, 1]
            area[c] = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    comp = result.arrays.get("chart_component", result.component)
    return [float(area[comp == k].sum()) for k in labels]


def _resolution(result: ManifoldSet, robot) -> float:
    """Spacing of the result's points [rad]: how near a limit counts as reaching it."""
    p = result.params
    if result.method == "sweep":
        return float(2 * math.pi / (int(p["n"]) - 1))
    if result.method == "ca":
        return float(np.max(result.info.get("cell_side", [p.get("cell", 0.1)])))
    return float(p.get("sigma", 0.3))


def _closed(result: ManifoldSet, robot, labels) -> list[bool]:
    bounded = np.flatnonzero(~robot.periodic)
    if bounded.size == 0:
        return [True] * len(labels)
    margin = _resolution(result, robot)
    sub = result.q[:, bounded]
    near = np.any(
        (sub <= robot.lower[bounded] + margin) | (sub >= robot.upper[bounded] - margin), axis=1
    )
    hit = np.bincount(result.component[near & (result.component >= 0)], minlength=1)
    return [not (k < hit.size and hit[k] > 0) for k in labels]


def _singular_sample(result: ManifoldSet, task) -> bool:
    """True when the task Jacobian loses rank at one of up to :data:`SINGULAR_SAMPLE` points."""
    if result.points == 0:
        return False
    rows = np.unique(np.linspace(0, result.points - 1, SINGULAR_SAMPLE).astype(int))
    rows = rows[result.component[rows] >= 0]
    if rows.size == 0:
        return False
    jac = np.array([task.jacobian(q) for q in result.q[rows]])
    # σ² are the eigenvalues of J Jᵀ (m × m): σ_min/σ_max ≤ rtol ⇔ λ_min ≤ rtol² λ_max
    # (eigvalsh's error ≈ 1e-16 λ_max, far below rtol² = 1e-12); cheaper than an SVD.
    lam = np.linalg.eigvalsh(jac @ jac.transpose(0, 2, 1))
    return bool(np.any(lam[:, 0] <= SINGULAR_RTOL**2 * np.maximum(lam[:, -1], 1e-300)))


def _passthrough(key: str, value: object) -> object:
    """A completeness figure in its column's type (None when absent or of another shape)."""
    if value is None:
        return None
    try:
        if key == "complete":
            return bool(value)
        if key == "unseen_mass":
            return float(value)  # type: ignore[arg-type]
        if key == "empty_reason":
            return str(value)
        if key == "component_hits":
            return [int(v) for v in value]  # type: ignore[union-attr]
        return [bool(v) for v in value]  # type: ignore[union-attr]
    except (TypeError, ValueError):
        return None


def result_row(result: ManifoldSet, task) -> dict:
    """The figures of one target's result (the row without target, time and error)."""
    robot = task.robot
    info = result.info
    labels, sizes = _components(result)
    row: dict = {
        "reachable": result.points > 0,
        "components": len(labels),
        "points": result.points,
        "noise_points": int(result.points - sizes.sum()),
        "component_sizes": [int(s) for s in sizes],
        "component_measure": _measure(result, robot, labels, sizes) if len(labels) else [],
        "component_closed": _closed(result, robot, labels),
        "max_residual": float(result.max_residual),
    }
    for key in PASSTHROUGH:
        row[key] = _passthrough(key, info.get(key))
    if row["component_singular"] is not None:
        row["singular"] = bool(any(row["component_singular"]))
        row["singular_source"] = "method"
    else:
        row["singular"] = _singular_sample(result, task)
        row["singular_source"] = "sample"
    return row


def compute_target(spec: dict, point) -> dict:
    """The row of one target position ``point`` (3,) [m]; an exception becomes its ``error``."""
    t0 = time.perf_counter()
    try:
        robot = _load_robot(spec)
        task = _task(robot, spec, point)
        row = result_row(_run(task, spec["method"], spec["params"]), task)
        row["error"] = None
    except Exception as err:  # recorded per target, never retried
        row = {"error": f"{type(err).__name__}: {err}".splitlines()[0][:500]}
    row["seconds"] = time.perf_counter() - t0
    return row


def compute_batch(spec: dict, items: list[tuple[int, list[float]]]) -> list[tuple[int, dict]]:
    """Rows of a batch of ``(key, point)`` items, in order (what a Dask task runs)."""
    return [(int(key), compute_target(spec, point)) for key, point in items]
