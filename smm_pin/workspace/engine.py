"""The map engine: targets in batches on Dask, rows into the store, resume on rerun.

:func:`compute_map` runs one method at every target of a grid or a file and
returns the map as a pandas DataFrame (one row per target, the columns of
:data:`smm_pin.workspace.store.COLUMNS`). The work runs on ``dask.distributed``:

- ``scheduler=None``: a local cluster over this machine's cores (one
  single-threaded worker process per core, everything bound to 127.0.0.1; the
  dashboard needs ``bokeh`` and is disabled without it — the log says which);
- ``scheduler="tcp://HOST:8786"``: an existing cluster (its workers need
  ``pip install smm_pin``, the same version);
- a ``distributed.Client``: that client's cluster;
- ``scheduler="serial"``: no Dask, the batches run one after the other in this
  process (tests, debugging, profiles).

Targets are grouped into batches (one Dask task each) so the per-task
overhead stays small; each finished batch is written as one chunk by this
process, atomically. Ctrl-C or a killed run loses only the batches in flight;
rerunning the same call resumes. A batch whose worker dies repeatedly
(``KilledWorker``) is split into single targets, and a target that kills its
worker again is recorded with that error, so no target is retried forever.

Before any work: ``SMM_MEMORY_BUDGET`` is read (a bad value is refused, not
stored as every target's error), the scheduler address is checked and a ``tcp``
peer probed (:mod:`smm_pin.workspace.cluster`), local workers are bounded (at
most two per CPU), and the work is estimated (one line on the log) and refused
over ``max_work_s`` (:mod:`smm_pin.workspace.budget`). Errors that come from the
environment rather than the target (:data:`~smm_pin.workspace.store.ENVIRONMENT_ERRORS`)
are not stored: those targets stay to compute, and the returned map says how many
(``df.attrs["not_computed"]``). A run that fails before its first chunk removes the
folder (or metadata) it created.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, SmmError
from .budget import MAX_WORK_S, check_work
from .cluster import check_scheduler, check_workers, open_client
from .compute import MEASURES, METHODS, compute_batch, make_spec
from .store import COLUMNS, MapStore, environmental, read_map
from .symmetry import half_plane, symmetry_reason
from .targets import Targets

__all__ = [
    "BATCH_SIZES",
    "SYMMETRY_MODES",
    "TargetsNotComputed",
    "WorkerSetupError",
    "compute_map",
    "open_client",
    "robot_digest",
]

#: Default targets per Dask task, per method (fewer when there are few targets per worker):
#: about a second of work per task and per chunk (sweep ≈ 5–10 ms, CA 0.2–2 s per target).
BATCH_SIZES = {"sweep": 128, "ca": 1, "hybrid": 2}
#: How long a map waits for the first worker of a cluster [s].
WORKER_WAIT_S = 60.0
#: ``symmetry`` choices: use the half-plane when it applies, always (error if not), never.
SYMMETRY_MODES = ("auto", "off", "on")


class TargetsNotComputed(SmmError, RuntimeError):
    """Targets the environment failed (memory budget, files, imports): not stored, rerun them."""

    def __init__(self, count: int, total: int, first: str) -> None:
        cause = first.split("; raise the budget")[0][:240]
        super().__init__(
            f"{count} of {total} targets not computed, for a reason of the environment, not "
            f"of the target ({cause}); nothing is stored for them: fix the cause (a larger "
            "SMM_MEMORY_BUDGET, smaller method parameters, the robot files on every worker) "
            "and rerun to compute them"
        )
        self.count = count
        self.total = total
        self.first = first


class WorkerSetupError(SmmError, RuntimeError):
    """The cluster's workers cannot run the map (smm_pin missing or of another version)."""

    def __init__(self, reason: str) -> None:
        super().__init__(
            f"the Dask workers cannot run the map ({reason}); install the same smm_pin on "
            "every worker (pip install smm_pin) and restart them"
        )
        self.reason = reason


def _resolve_method(method: str, robot, task: str, frame: str | None, probe) -> str:
    if method not in METHODS:
        raise InvalidParameter("method", method, f"one of {', '.join(METHODS)}")
    from ..finder import sweep_applies
    from ..kinematics.tasks import make_task

    probe_task = make_task(robot, task, probe, frame)
    if method in ("ca", "hybrid"):  # every target would be refused: refuse once
        from ..validation import check_covered_dimension

        check_covered_dimension(probe_task, f"the {method}")
        return method
    if method not in ("auto", "sweep"):
        return method
    applies = sweep_applies(probe_task)
    if method == "auto" and not applies:
        from ..validation import check_covered_dimension

        check_covered_dimension(probe_task, "the cellular automaton")
    if method == "sweep" and not applies:
        from ..exceptions import NoPluginForRobot
        from ..sweep import plugins

        raise NoPluginForRobot(robot.source, plugins())
    return "sweep" if applies else "ca"


def robot_digest(robot) -> str:
    """SHA-256 of what a map's rows depend on in the robot: URDF text, locked joints, frame."""
    blob = json.dumps(
        {
            "urdf": robot.urdf,
            "locked_joints": sorted(robot.locked_joints),
            "frame": robot.default_frame,
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def _batches(items: list, size: int) -> list[list]:
    return [items[i : i + size] for i in range(0, len(items), size)]


def compute_map(
    robot,
    targets: Targets | ArrayLike,
    out: str | Path,
    *,
    task: str = "position",
    method: str = "auto",
    params: dict | None = None,
    frame: str | None = None,
    locked_joints: list[str] | None = None,
    orientation: ArrayLike | None = None,
    tool_axis: str = "z",
    collisions: dict | None = None,
    symmetry: str = "auto",
    scheduler=None,
    workers: int | None = None,
    batch_size: int | None = None,
    progress: bool = False,
    log: Callable[[str], None] | None = None,
    max_work_s: float | None = MAX_WORK_S,
):  # -> pandas.DataFrame
    """Compute (or resume) the workspace map of ``targets`` into the directory ``out``.

    Args:
        robot: robot source (``dh5``, an example-robot-data name, a URDF path) or
            a :class:`~smm_pin.kinematics.robot.Robot` (its ``source`` and locked joints are used:
            workers load it again).
        targets: :class:`Targets` (:func:`grid_targets`, :func:`load_targets`) or
            positions (T, 3) [m].
        out: the map directory (created; an existing map of the same call is resumed).
        task: ``position``, ``pose`` or ``axis``.
        method: ``sweep``, ``ca``, ``hybrid`` or ``auto`` (sweep when a plugin
            models the robot, else ca).
        params: method parameters (defaults: :data:`~smm_pin.workspace.compute.DEFAULT_PARAMS`).
        frame: task frame (None: the robot's tool frame).
        locked_joints: joints to lock (None: the robot's default).
        orientation: the fixed orientation of a pose map (roll pitch yaw [rad]) or
            the fixed direction of an axis map (dx dy dz); None for position.
        tool_axis: the axis task's tool axis.
        collisions: collision settings (``scene``, ``srdf``, ``self_collision``,
            ``clearance``, as :meth:`~smm_pin.collision.CollisionModel.to_dict`), or None:
            the robot's own model when a :class:`~smm_pin.kinematics.robot.Robot` with one is given,
            else no collision checks. With collisions the half-plane shortcut is off (the
            base and the obstacles do not turn with joint 1).
        symmetry: ``auto`` (half-plane when :func:`symmetry_reason` allows),
            ``on`` (error when it does not apply) or ``off``.
        scheduler: None (local cluster), ``"tcp://HOST:PORT"``, a
            ``distributed.Client``, or ``"serial"`` (no Dask).
        workers: local cluster's worker processes (default: the CPU count).
        batch_size: targets per Dask task (default :data:`BATCH_SIZES`, fewer when
            each worker would get fewer than two tasks).
        progress: progress bar on stderr.
        log: where one-line messages go (default: stderr).
        max_work_s: refuse a run whose estimated CPU time (for the targets still to
            compute; :func:`~smm_pin.workspace.budget.estimate_work`) exceeds this [s];
            None: no limit.

    Returns:
        The map (``pandas.DataFrame``, sorted by ``target_id``, metadata in
        ``df.attrs["smm_map"]``; ``df.attrs["not_computed"]``: the count and first
        message of targets the environment failed, not stored, computed by a rerun).

    Raises:
        InvalidParameter: bad arguments (a bad ``SMM_MEMORY_BUDGET``, scheduler or
            worker count), work over ``max_work_s``, ``out`` holds a different map or
            a map of another robot description.
        WorkerSetupError: the cluster's workers cannot import smm_pin.
    """
    from .. import __version__
    from ..kinematics.catalog import load_robot
    from ..kinematics.robot import Robot
    from ..validation import memory_budget

    say = log or (lambda line: print(line, file=sys.stderr))
    memory_budget()  # a bad SMM_MEMORY_BUDGET is refused here, not stored per target
    if not isinstance(targets, Targets):
        targets = Targets(targets, {"points": "given"})
    points = targets.points
    if symmetry not in SYMMETRY_MODES:
        raise InvalidParameter("symmetry", symmetry, f"one of {', '.join(SYMMETRY_MODES)}")
    for name, value in (("workers", workers), ("batch_size", batch_size)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise InvalidParameter(name, value, "an integer >= 1 or None")
    if not isinstance(progress, bool):
        raise InvalidParameter("progress", progress, "True or False")
    check_workers(workers)
    if max_work_s is not None:
        from ..validation import check_number

        max_work_s = check_number("max_work_s", max_work_s, low=0, unit="s")
    check_scheduler(scheduler)
    if isinstance(robot, Robot):
        if robot.source == "<string>":
            raise InvalidParameter(
                "robot", robot.name, "a robot workers can load again: a name or a URDF path"
            )
        locked_joints = list(robot.locked_joints) if locked_joints is None else locked_joints
        frame = robot.default_frame if frame is None else frame
        robot_obj, source = robot, robot.source
        if collisions is None and robot.collisions is not None:
            collisions = robot.collisions.to_dict()
    else:
        source = str(robot)
        robot_obj = load_robot(source, frame=frame, locked_joints=locked_joints)
    if collisions is not None:
        from ..collision import CollisionModel

        if not isinstance(collisions, dict):
            raise InvalidParameter("collisions", collisions, "a dict of collision settings or None")
        plain = load_robot(source, frame=frame, locked_joints=locked_joints)
        plain.collisions = CollisionModel.from_dict(plain, collisions)
        robot_obj, collisions = plain, plain.collisions.to_dict()
    orient = None if orientation is None else [float(v) for v in np.ravel(orientation)]
    probe = [float(v) for v in points[0]] + (orient or [])
    if task != "position" and orient is None:
        what = "roll pitch yaw [rad]" if task == "pose" else "a direction dx dy dz"
        raise InvalidParameter(
            "orientation", None, f"{what}: a {task} map fixes it for all targets"
        )
    method = _resolve_method(method, robot_obj, task, frame, probe)
    spec = make_spec(
        source,
        task,
        method,
        params,
        frame=frame,
        locked_joints=locked_joints,
        orientation=orient,
        tool_axis=tool_axis,
        collisions=collisions,
    )

    reason = symmetry_reason(robot_obj, task, frame)
    if reason is None and collisions is not None:
        reason = "collisions are checked: the base and the obstacles do not turn with joint 1"
    if symmetry == "on" and reason is not None:
        raise InvalidParameter("symmetry", "on", f"off or auto here: {reason}")
    use = symmetry != "off" and reason is None
    if use:
        group, reps = half_plane(points)
        order = np.argsort(group, kind="stable")  # ids ascending within each circle
        members = _Members(order, np.bincount(group, minlength=len(reps)))
        note = (
            f"symmetry: joint 1 turns the arm about the base z axis; computing {len(reps)} "
            f"(radius, z) targets on the half-plane for {len(targets)} targets"
        )
    else:
        reps = points
        members = _Members(np.arange(len(targets)), np.ones(len(targets), dtype=np.int64))
        note = f"symmetry: not used ({reason if reason else 'symmetry=off'})"
    meta = {
        "version": __version__,
        "spec": spec,
        "robot": {
            "sha256": robot_digest(robot_obj),
            "hashed": "URDF text, locked joints, frame",
        },
        "targets": {"count": len(targets), "sha256": targets.digest()},
        "targets_source": targets.spec,
        "symmetry": {"used": use, "reason": reason},
        "measure": MEASURES[method],
        "columns": COLUMNS,
    }
    # refuses a different map before anything is said; damaged chunks are reported
    store = MapStore(out, meta, points=points, log=say)
    failed: list[str] = []
    try:
        say(note)
        has = np.zeros(len(targets), dtype=bool)
        has[store.done_ids()] = True
        # a circle is pending unless every target on it has a result
        whole = np.logical_and.reduceat(has[members.order], members.starts)
        keys = np.flatnonzero(~whole)
        n_done = len(targets) - int(members.sizes[keys].sum())
        if n_done:
            say(f"resuming: {n_done} of {len(targets)} targets already in {out}")
        if scheduler == "serial":
            lanes: int | None = 1
        elif scheduler is None:
            lanes = workers or os.cpu_count() or 1
        else:
            lanes = None  # a remote cluster: its size is known only once connected
        check_work(method, spec["params"], len(keys), lanes, max_work_s, say)
        pending = list(zip(keys.tolist(), np.asarray(reps)[keys].tolist(), strict=True))
        if pending:
            _run(
                store,
                spec,
                pending,
                members,
                points,
                scheduler,
                workers,
                batch_size,
                progress,
                n_done,
                len(targets),
                say,
                failed,
            )
    except BaseException:
        store.discard()  # nothing written: no folder (or metadata) left behind
        raise
    finally:
        store.close()
    df = read_map(out)
    # the caller decides what a partial map means (smm map: TargetsNotComputed, exit 2)
    df.attrs["not_computed"] = {"count": len(failed), "error": failed[0] if failed else None}
    return df


class _Members:
    """The targets each computed target stands for: circle ``k`` is ``order[starts[k]:…]``."""

    def __init__(self, order: np.ndarray, sizes: np.ndarray) -> None:
        self.order = order
        self.sizes = np.asarray(sizes, dtype=np.int64)
        self.starts = np.concatenate([[0], np.cumsum(self.sizes)[:-1]]).astype(np.int64)

    def __len__(self) -> int:
        return int(self.sizes.size)

    def __getitem__(self, k: int) -> np.ndarray:
        return self.order[self.starts[k] : self.starts[k] + self.sizes[k]]


def _rows(key: int, row: dict, members, points) -> list[dict]:
    ids = members[key]
    out = []
    for j, t in enumerate(ids):
        r = {**row, "target_id": int(t), "source_id": int(ids[0])}
        r["x"], r["y"], r["z"] = (float(v) for v in points[t])
        if j:
            r["seconds"] = 0.0  # a copy: nothing computed
        out.append(r)
    return out


def _run(
    store,
    spec,
    pending,
    members,
    points,
    scheduler,
    workers,
    batch_size,
    progress,
    n_done,
    total,
    say,
    failed,
) -> None:
    from tqdm import tqdm

    method = spec["method"]
    client = cluster = None
    own = False
    if scheduler != "serial":
        client, cluster, own = open_client(scheduler, workers, say)
    bar = tqdm(
        total=total,
        initial=n_done,
        unit="target",
        file=sys.stderr,
        disable=not progress,
        dynamic_ncols=True,
        desc=f"map {method}",
    )

    def write(results) -> None:
        rows = [r for key, row in results for r in _rows(key, row, members, points)]
        bad = [r for r in rows if environmental(r.get("error"))]
        failed.extend(r["error"] for r in bad)
        rows = [r for r in rows if not environmental(r.get("error"))]
        if rows:
            store.write_chunk(rows)
        bar.update(len(rows) + len(bad))

    try:
        if client is None:
            for batch in _batches(pending, batch_size or BATCH_SIZES[method]):
                write(compute_batch(spec, batch))
        else:
            _run_dask(client, spec, pending, batch_size, write)
    finally:
        bar.close()
        if own:
            client.close()
        if cluster is not None:
            cluster.close()


def _run_dask(client, spec, pending, batch_size, write) -> None:
    from concurrent.futures import CancelledError

    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures: list = []
    try:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError as err:
            raise InvalidParameter(
                "--scheduler",
                client.scheduler.address,
                f"a scheduler with workers (none joined within {WORKER_WAIT_S:g} s)",
            ) from err
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        size = batch_size or max(
            1, min(BATCH_SIZES[spec["method"]], math.ceil(len(pending) / (2 * n_workers)))
        )
        futures = [
            client.submit(compute_batch, spec, batch, pure=False)
            for batch in _batches(pending, size)
        ]
        batch_of = {f.key: b for f, b in zip(futures, _batches(pending, size), strict=True)}
        queue = as_completed(futures)
        for fut in queue:
            try:
                results = fut.result()
            except KilledWorker as err:
                batch = batch_of[fut.key]
                if len(batch) > 1:  # find the target that kills workers: one task each
                    for item in batch:
                        f = client.submit(compute_batch, spec, [item], pure=False)
                        batch_of[f.key] = [item]
                        futures.append(f)
                        queue.add(f)
                else:
                    key, _ = batch[0]
                    write([(key, {"error": f"KilledWorker: {err}"[:500], "seconds": 0.0})])
                continue
            except (ImportError, AttributeError, TypeError) as err:
                raise WorkerSetupError(f"{type(err).__name__}: {err}") from err
            except (OSError, CancelledError) as err:  # the cluster went away, not the target
                first = (str(err).splitlines() or [""])[0][:200]
                raise InvalidParameter(
                    "--scheduler",
                    client.scheduler.address,
                    f"a cluster that stays up for the run (lost: {type(err).__name__} {first}); "
                    "nothing is stored for the targets in flight: rerun to resume",
                ) from None
            write(results)  # outside the try: a write error is the store's, not the cluster's
    finally:
        if futures:
            client.cancel(futures)
