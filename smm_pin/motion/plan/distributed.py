"""Every waypoint's samples, in this process or on a Dask cluster (the map engine's).

The waypoints' self-motion sets are independent, so a long path can sample them in
parallel. :func:`sample_waypoints` runs :func:`~smm_pin.motion.plan.samples.sample_waypoint`
for every task, either one after the other in this process (``scheduler=None``, the
default) or as one Dask task per waypoint on the cluster the workspace map uses
(:func:`smm_pin.workspace.cluster.open_client`: ``"local"`` for a new local cluster
of ``workers`` processes, ``"tcp://HOST:PORT"`` for a running scheduler, or a
``distributed.Client``). Workers rebuild the robot from its description — its
``source`` (a name or a URDF path the workers can read), locked joints and collision
settings — and each task from :meth:`~smm_pin.kinematics.tasks.Task.to_dict`, so only
plain data crosses the wire; the samples come back as arrays. The result is the same
either way (the finders are deterministic: seeded). A robot built from a URDF string
has no source a worker can load, and is refused for a cluster.
"""

from __future__ import annotations

from collections.abc import Callable

from ...exceptions import InvalidParameter
from ...kinematics.tasks import Task
from .samples import WaypointSamples, sample_waypoint

__all__ = ["robot_spec", "sample_waypoints"]


def robot_spec(task: Task) -> dict:
    """What a worker needs to rebuild the task's robot: plain, picklable data.

    Args:
        task: a waypoint's task.

    Returns:
        ``{"source", "locked_joints", "collisions"}`` (collision settings or None).

    Raises:
        InvalidParameter: the robot has no source a worker can load.
    """
    from pathlib import Path

    from ...kinematics.catalog import known_robots

    robot = task.robot
    source = str(robot.source)
    if source not in known_robots() and not Path(source).is_file():
        raise InvalidParameter(
            "scheduler",
            "a cluster",
            f"a robot loaded by name or from a URDF file (this one came from {source!r}, "
            "which a worker cannot load); plan without a scheduler",
        )
    collisions = robot.collisions.to_dict() if robot.collisions is not None else None
    return {
        "source": source,
        "locked_joints": list(robot.locked_joints),
        "collisions": collisions,
    }


def _sample_remote(robot: dict, task: dict, resolution: float, options: dict) -> dict:
    """One waypoint on a worker: rebuild robot and task, sample, return plain arrays."""
    from ...kinematics.catalog import load_robot
    from ...kinematics.tasks import task_from_dict

    rob = load_robot(robot["source"], locked_joints=robot["locked_joints"])
    if robot["collisions"] is not None:
        from ...collision import CollisionModel

        rob.collisions = CollisionModel.from_dict(rob, robot["collisions"])
    s = sample_waypoint(task_from_dict(rob, task), resolution, **options)
    return {
        "q": s.q,
        "component": s.component,
        "n_components": s.n_components,
        "finder": s.finder,
        "complete": s.complete,
        "found": s.found,
        "seconds": s.seconds,
        "info": s.info,
    }


def sample_waypoints(
    tasks: list[Task],
    resolution: float,
    *,
    finder: str = "auto",
    sweep_n: int | None = None,
    ca_cell: float | None = None,
    scheduler: object = None,
    workers: int | None = None,
    log: Callable[[str], None] | None = None,
) -> list[WaypointSamples]:
    """The samples of every waypoint, in path order.

    Args:
        tasks: the waypoints' tasks (one robot).
        resolution: voxel side of the thinning [rad / m].
        finder: ``auto``, ``sweep`` or ``ca``.
        sweep_n: sweep points per swept joint (None: the plugin's, see ``sample_waypoint``).
        ca_cell: CA cell side [rad] (None: ``resolution``).
        scheduler: None (this process, one waypoint after the other), ``"local"`` (a
            new local Dask cluster), ``"tcp://HOST:PORT"`` or a ``distributed.Client``.
        workers: worker processes of a new local cluster (None: the CPU count).
        log: receives the line naming the cluster (None: it is dropped).

    Returns:
        One :class:`~smm_pin.motion.plan.samples.WaypointSamples` per task.
    """
    options = {"finder": finder, "sweep_n": sweep_n, "ca_cell": ca_cell}
    if scheduler is None:
        return [sample_waypoint(t, resolution, **options) for t in tasks]
    from ...workspace.cluster import check_workers, open_client  # the map engine's cluster

    check_workers(workers)
    spec = robot_spec(tasks[0])
    client, cluster, own = open_client(
        None if scheduler == "local" else scheduler, workers, log or (lambda line: None)
    )
    try:
        futures = client.map(
            _sample_remote,
            [spec] * len(tasks),
            [t.to_dict() for t in tasks],
            [resolution] * len(tasks),
            [options] * len(tasks),
            pure=False,
        )
        rows = client.gather(futures)
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    return [WaypointSamples(**row) for row in rows]
