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
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, SmmError
from .compute import MEASURES, METHODS, compute_batch, make_spec
from .store import COLUMNS, MapStore, read_map
from .symmetry import half_plane, symmetry_reason
from .targets import Targets

__all__ = [
    "BATCH_SIZES",
    "LOCAL_CLUSTER_CONFIG",
    "SYMMETRY_MODES",
    "WorkerSetupError",
    "compute_map",
    "open_client",
    "worker_environ",
]

#: Default targets per Dask task, per method (fewer when there are few targets per worker):
#: about a second of work per task and per chunk (sweep ≈ 5–10 ms, CA 0.2–2 s per target).
BATCH_SIZES = {"sweep": 128, "ca": 1, "hybrid": 2}
#: Dask settings of the local cluster: no statistical profiler in the workers (it
#: samples the task thread every 10 ms) and slower housekeeping timers (event-loop
#: tick, system and memory monitors); together ≈ 10 % of a sweep map's CPU here.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}
#: How long a map waits for the first worker of a cluster [s].
WORKER_WAIT_S = 60.0
#: ``symmetry`` choices: use the half-plane when it applies, always (error if not), never.
SYMMETRY_MODES = ("auto", "off", "on")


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


def _batches(items: list, size: int) -> list[list]:
    return [items[i : i + size] for i in range(0, len(items), size)]


def worker_environ() -> dict:
    """Environment of local worker processes: Dask's, without ``MALLOC_TRIM_THRESHOLD_``.

    Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` to hand freed memory back
    to the system; setting it also freezes glibc's mmap threshold, so every
    large NumPy temporary is a fresh mmap and page-faults. Measured here: a dh5
    sweep target costs 15 ms of CPU with it, 10 ms without. BLAS stays single-threaded.
    """
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        environ.setdefault(key, 1)
    return environ


def open_client(scheduler, workers: int | None, log: Callable[[str], None]):
    """A Dask client for ``scheduler`` (see :func:`compute_map`), and one line in ``log``.

    Args:
        scheduler: None (a new local cluster), an address, or a ``distributed.Client``.
        workers: worker processes of a new local cluster (default: the CPU count).
        log: receives the line naming the scheduler, workers and dashboard.

    Returns:
        ``(client, cluster, own)``: ``cluster`` is the new local cluster or None;
        ``own`` is True when the caller must close the client (and the cluster).
    """
    import logging

    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        return scheduler, None, False
    if scheduler is not None:
        try:
            client = Client(str(scheduler), timeout="10s")
        except OSError as err:
            raise InvalidParameter(
                "--scheduler", scheduler, f"the address of a running Dask scheduler ({err})"
            ) from err
        n = len(client.scheduler_info().get("workers", {}))
        log(f"scheduler {scheduler}: {n} workers; dashboard {client.dashboard_link}")
        return client, None, True
    import importlib.util

    import dask

    has_bokeh = importlib.util.find_spec("bokeh") is not None
    n = workers or os.cpu_count() or 1
    config = {**LOCAL_CLUSTER_CONFIG, "distributed.nanny.pre-spawn-environ": worker_environ()}
    with dask.config.set(config):  # the nannies pass it on to their worker processes
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address="127.0.0.1:0",  # a free port (the dashboard itself needs bokeh)
            silence_logs=logging.ERROR,
        )
    client = Client(cluster)
    board = (
        f"dashboard {client.dashboard_link}"
        if has_bokeh
        else "dashboard disabled (it needs bokeh: pip install bokeh)"
    )
    log(f"local cluster {cluster.scheduler_address}: {n} workers; {board}")
    return client, cluster, True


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

    Returns:
        The map (``pandas.DataFrame``, sorted by ``target_id``, metadata in
        ``df.attrs["smm_map"]``).

    Raises:
        InvalidParameter: bad arguments, or ``out`` holds a different map.
        WorkerSetupError: the cluster's workers cannot import smm_pin.
    """
    from .. import __version__
    from ..kinematics.catalog import load_robot
    from ..kinematics.robot import Robot

    say = log or (lambda line: print(line, file=sys.stderr))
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
        members = np.split(order, np.cumsum(np.bincount(group, minlength=len(reps)))[:-1])
        note = (
            f"symmetry: joint 1 turns the arm about the base z axis; computing {len(reps)} "
            f"(radius, z) targets on the half-plane for {len(targets)} targets"
        )
    else:
        reps = points
        members = [np.array([i]) for i in range(len(targets))]
        note = f"symmetry: not used ({reason if reason else 'symmetry=off'})"
    meta = {
        "version": __version__,
        "spec": spec,
        "targets": {"count": len(targets), "sha256": targets.digest()},
        "targets_source": targets.spec,
        "symmetry": {"used": use, "reason": reason},
        "measure": MEASURES[method],
        "columns": COLUMNS,
    }
    store = MapStore(out, meta)  # refuses a different map before anything is said
    say(note)
    try:
        done = set(store.done_ids().tolist())
        pending = [
            (k, [float(v) for v in reps[k]])
            for k in range(len(members))
            if members[k][0] not in done
        ]
        n_done = len(targets) - sum(len(members[k]) for k, _ in pending)
        if n_done:
            say(f"resuming: {n_done} of {len(targets)} targets already in {out}")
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
            )
    finally:
        store.close()
    return read_map(out)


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
        store.write_chunk(rows)
        bar.update(len(rows))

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
                write(fut.result())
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
            except (ImportError, AttributeError, TypeError) as err:
                raise WorkerSetupError(f"{type(err).__name__}: {err}") from err
    finally:
        if futures:
            client.cancel(futures)
