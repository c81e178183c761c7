"""Compare self-motion paths of two results of one task: analytic against numeric.

:func:`compare_paths` takes two results of the same task (say a sweep and an
atlas), computes the path on each with :func:`smm_pin.motion.path.self_motion_path`
— between the same two configurations, or the loop through the same start —
and measures, per path (:func:`path_figures`): its length in joint space, the
largest joint step, the largest task error (Pinocchio FK, every frame) and the
time it took; and between the two paths:

- the **discrete Fréchet distance** (:func:`frechet_distance`, Eiter & Mannila
  1994): the smallest leash with which two walkers, each moving forward only
  along its own frames, stay connected — it respects the order of the frames,
  so two paths that visit the same places in a different order are far apart;
- the symmetric **Hausdorff distance** (:func:`hausdorff_distance`): the
  largest distance from a frame of either path to the nearest frame of the
  other (order ignored).

Both use the wrap-around joint-space distance (−π ≡ π on periodic joints) [rad].
The result (:class:`PathComparison`) is saved as one file (``smm path --compare
--out BOTH.npz``) that ``smm animate BOTH.npz --html`` plays side by side.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..components.neighbors import WrappedKDTree, coverage_distance
from ..exceptions import InvalidParameter, PathNotFound
from ..kinematics.angles import wrapped_delta
from ..kinematics.tasks import Task
from ..manifold import ManifoldSet
from .path import DEFAULT_STEP, self_motion_path

__all__ = [
    "COMPARE_METHOD",
    "MAX_FRECHET_FRAMES",
    "PathComparison",
    "compare_paths",
    "frechet_distance",
    "hausdorff_distance",
    "path_figures",
]

#: ``method`` of the file that holds two compared paths.
COMPARE_METHOD = "path-compare"
#: Paths with more frames are subsampled evenly to this many for the Fréchet distance.
MAX_FRECHET_FRAMES = 2000


def _frames(a: ArrayLike, name: str) -> NDArray[np.float64]:
    q = np.asarray(a, dtype=float)
    if q.ndim != 2 or q.shape[0] == 0 or not np.all(np.isfinite(q)):
        raise InvalidParameter(name, getattr(q, "shape", q), "a non-empty (F, n) array of finite")
    return q


def frechet_distance(a: ArrayLike, b: ArrayLike, periodic: ArrayLike) -> float:
    """Discrete Fréchet distance between two frame sequences, wrap-aware [rad].

    Args:
        a: frames (Fa, n) in order.
        b: frames (Fb, n) in order.
        periodic: mask (n,) of coordinates on the circle.

    Returns:
        The distance (Eiter & Mannila's dynamic programme; sequences longer than
        :data:`MAX_FRECHET_FRAMES` are first subsampled evenly, keeping both ends).
    """
    a, b = _frames(a, "path a"), _frames(b, "path b")
    if a.shape[1] != b.shape[1]:
        raise InvalidParameter("path widths", (a.shape[1], b.shape[1]), "equal joint counts")
    periodic = np.asarray(periodic, dtype=bool)
    for name, x in (("a", a), ("b", b)):
        if len(x) > MAX_FRECHET_FRAMES:
            pick = np.unique(np.linspace(0, len(x) - 1, MAX_FRECHET_FRAMES).round().astype(int))
            if name == "a":
                a = x[pick]
            else:
                b = x[pick]
    d = np.linalg.norm(wrapped_delta(a[:, None, :], b[None, :, :], periodic), axis=-1)
    # row by row: c[i, j] = max(d[i, j], min(c[i-1, j], c[i-1, j-1], c[i, j-1]))
    prev = np.maximum.accumulate(d[0])
    for i in range(1, d.shape[0]):
        best = np.minimum(prev, np.concatenate([[np.inf], prev[:-1]]))  # from above / diagonal
        row = d[i].tolist()
        up = best.tolist()
        out = [max(row[0], prev[0])]
        for j in range(1, len(row)):
            out.append(max(row[j], min(up[j], out[j - 1])))
        prev = np.array(out)
    return float(prev[-1])


def hausdorff_distance(a: ArrayLike, b: ArrayLike, periodic: ArrayLike) -> float:
    """Symmetric Hausdorff distance between two frame sets, wrap-aware [rad]."""
    a, b = _frames(a, "path a"), _frames(b, "path b")
    ab = coverage_distance(a, b, periodic).max()
    return float(max(ab, coverage_distance(b, a, periodic).max()))


def path_figures(path: ManifoldSet, task: Task) -> dict:
    """Length, largest step, largest task error and time of one path.

    Args:
        path: a path result (:func:`smm_pin.motion.path.self_motion_path`).
        task: its task (every frame's error is evaluated again with Pinocchio).

    Returns:
        ``frames``, ``length_rad`` (wrap-around joint-space length), ``max_step_rad``,
        ``max_task_error`` [m / rad], ``seconds``, ``source_method``.
    """
    q = path.q
    robot = task.robot
    steps = robot.distance(q[1:], q[:-1]) if len(q) > 1 else np.zeros(0)
    return {
        "source_method": path.params.get("source_method"),
        "frames": len(q),
        "length_rad": float(steps.sum()),
        "max_step_rad": float(steps.max()) if steps.size else 0.0,
        "max_task_error": float(task.errors(q).max()),
        "seconds": float(path.seconds),
    }


@dataclass
class PathComparison:
    """Two paths of one task, their figures and the distances between them.

    Attributes:
        names: the two results' names (their methods, or file names).
        paths: the two path results, in that order.
        figures: per path, :func:`path_figures`.
        frechet_rad: discrete Fréchet distance between the paths [rad].
        hausdorff_rad: symmetric Hausdorff distance between the paths [rad].
        kind: ``between`` or ``loop``.
        seconds: wall time of the whole comparison [s].
    """

    names: tuple[str, str]
    paths: tuple[ManifoldSet, ManifoldSet]
    figures: tuple[dict, dict]
    frechet_rad: float
    hausdorff_rad: float
    kind: str
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "method": COMPARE_METHOD,
            "kind": self.kind,
            "paths": [{"name": n, **f} for n, f in zip(self.names, self.figures, strict=True)],
            "frechet_rad": self.frechet_rad,
            "hausdorff_rad": self.hausdorff_rad,
            "distance": "discrete Fréchet and symmetric Hausdorff, wrap-around joint space",
            "seconds": self.seconds,
            **self.extra,
        }

    def table(self) -> str:
        """The two paths as a Markdown table, then the distances."""
        lines = [
            "| path | method | frames | length [rad] | max step [rad] | max task error | s |",
            "|---|---|---|---|---|---|---|",
        ]
        for n, f in zip(self.names, self.figures, strict=True):
            lines.append(
                f"| {n} | {f['source_method']} | {f['frames']} | {f['length_rad']:.4g} "
                f"| {f['max_step_rad']:.3g} | {f['max_task_error']:.1e} | {f['seconds']:.3g} |"
            )
        lines.append(
            f"\ndistance between the paths (wrap-around joint space): discrete Fréchet "
            f"{self.frechet_rad:.4g} rad, Hausdorff {self.hausdorff_rad:.4g} rad"
        )
        return "\n".join(lines)

    def to_manifold_set(self) -> ManifoldSet:
        """Both paths in one result (method :data:`COMPARE_METHOD`), for ``smm animate``.

        ``q`` holds path A's frames then path B's, ``component`` is 0 for A and
        1 for B; ``arrays["frames_a"]`` and ``arrays["frames_b"]`` hold each
        path; ``info`` holds :meth:`to_dict`.
        """
        a, b = self.paths
        return ManifoldSet(
            q=np.vstack([a.q, b.q]),
            component=np.concatenate(
                [np.zeros(a.points, dtype=np.int64), np.ones(b.points, dtype=np.int64)]
            ),
            method=COMPARE_METHOD,
            robot=a.robot,
            task=a.task,
            joint_names=list(a.joint_names),
            params={"names": list(self.names), "a": dict(a.params), "b": dict(b.params)},
            seconds=self.seconds,
            max_residual=max(f["max_task_error"] for f in self.figures),
            locked_joints=list(a.locked_joints),
            info={**self.to_dict(), "closed": self.kind == "loop"},
            arrays={"frames_a": a.q, "frames_b": b.q},
        )


def _same_task(a: ManifoldSet, b: ManifoldSet) -> None:
    ta, tb = a.task, b.task
    same = (
        a.robot == b.robot
        and ta.get("kind") == tb.get("kind")
        and ta.get("frame") == tb.get("frame")
        and np.allclose(ta.get("target", []), tb.get("target", []), atol=1e-9)
        and list(a.joint_names) == list(b.joint_names)
    )
    if not same:
        raise InvalidParameter(
            "compared result",
            f"{b.method} on {b.robot} {tb.get('kind')} {tb.get('target')}",
            f"a result of the same robot and task as the first ({a.robot} {ta.get('kind')} "
            f"{ta.get('target')})",
        )


def _components_of(result: ManifoldSet, task: Task, qs: list[ArrayLike]) -> list[int]:
    """Component label of the result point nearest each configuration."""
    keep = result.component >= 0
    tree = WrappedKDTree(result.q[keep], task.robot.periodic)
    q = np.asarray(qs, dtype=float).reshape(len(qs), -1)
    if q.shape[1] != task.robot.nq or not np.all(np.isfinite(q)):
        raise InvalidParameter("start / goal", q.tolist(), f"{task.robot.nq} finite joint values")
    _, idx = tree.query(q)
    return [int(v) for v in result.component[keep][np.asarray(idx).reshape(-1)]]


def compare_paths(
    a: ManifoldSet,
    b: ManifoldSet,
    *,
    start: ArrayLike | None = None,
    goal: ArrayLike | None = None,
    component: int | None = None,
    step: float = DEFAULT_STEP,
    neighbors: int = 10,
    names: tuple[str, str] | None = None,
    task: Task | None = None,
) -> PathComparison:
    """The same path on two results of one task, and how far apart the two are.

    Args:
        a: first result (e.g. a sweep).
        b: second result of the same robot and task (e.g. an atlas).
        start: start configuration (n,) [rad]; with ``goal`` the path between
            them on each result, alone (or None) a loop.
        goal: goal configuration (n,) [rad]; needs ``start``.
        component: component label in ``a`` (default: the one nearest ``start``,
            else the largest); on ``b`` the loop starts from path A's first frame,
            so both loops go through the same configuration.
        step: largest joint-space distance between frames [rad].
        neighbors: k of the k-NN graph for results without a stored graph.
        names: names of the two results (their methods when None).
        task: the task (rebuilt from ``a`` when None).

    Returns:
        The :class:`PathComparison`.

    Raises:
        InvalidParameter: results of different tasks, or bad options.
        PathNotFound: no path on one of the results (e.g. start and goal on
            different components).
    """
    t0 = time.perf_counter()
    if not isinstance(a, ManifoldSet) or not isinstance(b, ManifoldSet):
        raise InvalidParameter("results", (type(a).__name__, type(b).__name__), "two ManifoldSet")
    if not (isinstance(step, int | float) and math.isfinite(step) and step > 0):
        raise InvalidParameter("step", step, "a finite number > 0 [rad]")
    _same_task(a, b)
    task = task if task is not None else a.load_task()
    names = tuple(names) if names is not None else (a.method, b.method)
    if len(names) != 2:
        raise InvalidParameter("names", names, "two names")
    if start is not None and goal is not None:
        for r, name in ((a, names[0]), (b, names[1])):
            ends = _components_of(r, task, [start, goal])
            if ends[0] != ends[1]:
                raise PathNotFound(
                    f"start and goal lie on different components of the {name} result "
                    f"({ends[0]} and {ends[1]}): no self-motion joins them"
                )
    pa = self_motion_path(
        a, component=component, start=start, goal=goal, step=step, neighbors=neighbors, task=task
    )
    b_start = start if goal is not None or start is not None else pa.q[0]
    pb = self_motion_path(b, start=b_start, goal=goal, step=step, neighbors=neighbors, task=task)
    periodic = task.robot.periodic
    return PathComparison(
        names=(str(names[0]), str(names[1])),
        paths=(pa, pb),
        figures=(path_figures(pa, task), path_figures(pb, task)),
        frechet_rad=frechet_distance(pa.q, pb.q, periodic),
        hausdorff_rad=hausdorff_distance(pa.q, pb.q, periodic),
        kind="between" if goal is not None else "loop",
        seconds=time.perf_counter() - t0,
    )
