"""The result type every method returns, and its file format.

A :class:`ManifoldSet` holds points on the self-motion manifolds of one task,
their component labels, and everything needed to reproduce or re-use them:
the robot, the task, the method and its parameters, timings and diagnostics.

File format (``.npz``, loads with ``numpy.load(allow_pickle=False)``):

- ``q``: (P, n) float64, joint coordinates [rad / m];
- ``component``: (P,) int64, component label, −1 for noise;
- ``meta``: a JSON string: method, params, robot, locked joints, task, target,
  joint names, package version, seconds, max residual, diagnostics;
- any method-specific arrays (the atlas's chart data, the sweep's grid indices),
  under their own names.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .components.union_find import unique_values
from .exceptions import InvalidParameter, ResultFileError, SmmError
from .files import atomic_write, check_output_path  # re-exported (their former home)

__all__ = ["ManifoldSet", "atomic_write", "check_output_path"]

_RESERVED = ("q", "component", "meta")


@dataclass
class ManifoldSet:
    """Points on the self-motion manifolds of one task.

    Attributes:
        q: configurations, shape (P, n) [rad / m].
        component: component label per point, shape (P,), −1 for noise.
        method: ``sweep``, ``atlas``, ``ca``, …
        robot: how to load the robot again (``dh5``, a name, or a URDF path).
        task: the task description (:meth:`Task.to_dict`).
        joint_names: names of the n joints.
        params: the method's parameters, as given.
        seconds: wall time of the computation [s].
        max_residual: largest task error over the points [m / rad].
        locked_joints: joints locked when the robot was loaded.
        info: method diagnostics (chart counts, cells visited, …), JSON-ready.
        arrays: method-specific arrays saved alongside ``q``.
    """

    q: NDArray[np.float64]
    component: NDArray[np.int64]
    method: str
    robot: str
    task: dict
    joint_names: list[str]
    params: dict = field(default_factory=dict)
    seconds: float = 0.0
    max_residual: float = 0.0
    locked_joints: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)
    arrays: dict[str, NDArray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.q = np.asarray(self.q, dtype=np.float64).reshape(-1, len(self.joint_names))
        self.component = np.asarray(self.component, dtype=np.int64).reshape(-1)
        if self.component.shape[0] != self.q.shape[0]:
            raise InvalidParameter(
                "component labels", self.component.shape, f"one per point ({self.q.shape[0]})"
            )
        for key in self.arrays:
            if key in _RESERVED:
                raise InvalidParameter("array name", key, f"not one of {_RESERVED}")

    # -- summaries --------------------------------------------------------------------
    @property
    def points(self) -> int:
        """Number of points P."""
        return int(self.q.shape[0])

    @property
    def labels(self) -> list[int]:
        """Component labels present (noise excluded), sorted."""
        return [int(v) for v in unique_values(self.component[self.component >= 0])]

    @property
    def n_components(self) -> int:
        """Number of components (noise excluded)."""
        return len(self.labels)

    @property
    def component_sizes(self) -> list[int]:
        """Points per component, in the order of :attr:`labels`."""
        return [int(np.sum(self.component == k)) for k in self.labels]

    def component_points(self, k: int) -> NDArray[np.float64]:
        """Points of component ``k``, shape (P_k, n)."""
        if k not in self.labels:
            raise InvalidParameter("component", k, f"one of {self.labels}")
        return self.q[self.component == k]

    @property
    def target(self) -> list[float]:
        """The task target numbers."""
        return list(self.task.get("target", []))

    def summary(self) -> dict:
        """The JSON summary (docs/formats.md): method, robot, target, counts, timing, residual."""
        return {
            "method": self.method,
            "robot": self.robot,
            "task": self.task.get("kind"),
            "frame": self.task.get("frame"),
            "target": self.target,
            "points": self.points,
            "components": self.n_components,
            "component_sizes": self.component_sizes,
            "noise_points": int(np.sum(self.component < 0)),
            "seconds": float(self.seconds),
            "max_residual": float(self.max_residual),
            **{k: v for k, v in self.params.items() if k not in ("robot", "target")},
            **self.info,
        }

    # -- rebuilding -----------------------------------------------------------------
    def load_robot(self):  # -> Robot (import kept local: robot loading pulls in Pinocchio)
        """Load the robot this result was computed for, with its collision model if it had one.

        ``info["collisions"]`` (written by :func:`smm_pin.collision.record.record_collisions`:
        the scene's obstacles and path, the SRDF, ``self_collision``, ``clearance`` [m])
        rebuilds the same :class:`~smm_pin.collision.CollisionModel`
        (:meth:`~smm_pin.collision.CollisionModel.from_dict`); without it the robot has none.

        Raises:
            InvalidParameter: ``info["collisions"]`` is not such a dictionary, or the
                robot now has another joint count than the result's configurations (its
                description changed since the result was computed).
        """
        from .kinematics.catalog import load_robot

        robot = load_robot(
            self.robot, frame=self.task.get("frame"), locked_joints=self.locked_joints
        )
        if robot.nq != self.q.shape[1]:
            raise InvalidParameter(
                "result's robot",
                self.robot,
                f"a robot with the result's {self.q.shape[1]} joints (it now has {robot.nq}: "
                "its description changed since the result was computed; compute it again)",
            )
        saved = self.info.get("collisions")
        if saved is not None:
            from .collision import CollisionModel

            robot.collisions = CollisionModel.from_dict(robot, saved)
        return robot

    def load_task(self, robot=None):  # -> Task
        """Rebuild the task (on ``robot``, or on :meth:`load_robot`)."""
        from .kinematics.tasks import task_from_dict

        return task_from_dict(robot if robot is not None else self.load_robot(), self.task)

    # -- files ------------------------------------------------------------------------
    def meta(self) -> dict:
        """Everything but the arrays, as saved in the file's ``meta`` entry."""
        from . import __version__

        return {
            "format": "smm_pin.ManifoldSet/1",
            "version": __version__,
            "method": self.method,
            "robot": self.robot,
            "locked_joints": list(self.locked_joints),
            "task": self.task,
            "target": self.target,
            "joint_names": list(self.joint_names),
            "params": self.params,
            "seconds": float(self.seconds),
            "max_residual": float(self.max_residual),
            "info": self.info,
        }

    def save(self, path: str | Path) -> Path:
        """Write the result to ``path`` (``.npz``) atomically.

        Args:
            path: destination file; ``.npz`` is not appended.

        Returns:
            The path written.

        Raises:
            InvalidParameter: an array of Python objects (it would need pickle).
        """
        meta = json.dumps(self.meta(), sort_keys=True)
        arrays = {k: np.asarray(v) for k, v in self.arrays.items()}
        for key, arr in arrays.items():
            if arr.dtype.hasobject:
                raise InvalidParameter(f"array {key!r}", arr.dtype, "a numeric or string array")

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                np.savez(
                    fh,
                    q=self.q,
                    component=self.component,
                    meta=np.array(meta),
                    **arrays,
                )

        return atomic_write(path, write)

    @classmethod
    def load(cls, path: str | Path) -> ManifoldSet:
        """Read a result file written by :meth:`save` (no pickle involved).

        Raises:
            ResultFileError: missing file, not an npz, or not an smm_pin result.
        """
        p = str(path)
        if not Path(p).is_file():
            raise ResultFileError(p, "no such file")
        if not zipfile.is_zipfile(p):
            raise ResultFileError(p, "not a readable .npz file (not a zip archive)")
        try:
            with np.load(p, allow_pickle=False) as npz:
                contents = {k: npz[k] for k in npz.files}
        except ValueError as err:
            if "pickle" in str(err):
                raise ResultFileError(
                    p, "it holds Python objects (pickled), which smm_pin never writes"
                ) from err
            raise ResultFileError(p, f"not a readable .npz file ({err})") from err
        except (OSError, zipfile.BadZipFile, EOFError) as err:
            raise ResultFileError(p, f"not a readable .npz file ({err})") from err
        missing = [k for k in _RESERVED if k not in contents]
        if missing:
            raise ResultFileError(
                p, f"missing entries {missing}; an smm_pin result has q, component, meta"
            )
        try:
            meta = json.loads(str(contents.pop("meta")))
        except json.JSONDecodeError as err:
            raise ResultFileError(p, f"meta is not JSON ({err})") from err
        meta = _check_meta(p, meta)
        q = contents.pop("q")
        component = contents.pop("component")
        _check_arrays(p, q, component, len(meta["joint_names"]))
        try:
            return cls(
                q=q,
                component=component,
                method=meta["method"],
                robot=meta["robot"],
                task=meta["task"],
                joint_names=meta["joint_names"],
                params=meta.get("params", {}),
                seconds=meta.get("seconds", 0.0),
                max_residual=meta.get("max_residual", 0.0),
                locked_joints=meta.get("locked_joints", []),
                info=meta.get("info", {}),
                arrays=contents,
            )
        except SmmError as err:
            raise ResultFileError(p, str(err)) from err


#: Entries of ``meta`` a result file must have, with their JSON types.
_META_TYPES: dict[str, tuple[type, str]] = {
    "method": (str, "a string"),
    "robot": (str, "a string"),
    "task": (dict, "an object"),
    "joint_names": (list, "a list of joint names"),
}
#: Optional entries and their types.
_META_OPTIONAL: dict[str, tuple[type | tuple[type, ...], str]] = {
    "params": (dict, "an object"),
    "info": (dict, "an object"),
    "locked_joints": (list, "a list"),
    "seconds": ((int, float), "a number"),
    "max_residual": ((int, float), "a number"),
}


def _check_meta(path: str, meta: object) -> dict:
    """``meta`` of a result file as a dict with the required entries, or ResultFileError."""
    if not isinstance(meta, dict):
        raise ResultFileError(path, f"meta is a JSON {type(meta).__name__}, not an object")
    for key, (kind, what) in _META_TYPES.items():
        if key not in meta:
            raise ResultFileError(path, f"meta has no {key!r} entry")
        if not isinstance(meta[key], kind):
            raise ResultFileError(path, f"meta[{key!r}] is not {what}")
    for key, (kind, what) in _META_OPTIONAL.items():
        if key in meta and (not isinstance(meta[key], kind) or isinstance(meta[key], bool)):
            raise ResultFileError(path, f"meta[{key!r}] is not {what}")
    names = meta["joint_names"]
    if not names or not all(isinstance(n, str) for n in names):
        raise ResultFileError(path, "meta['joint_names'] is not a non-empty list of strings")
    return meta


def _check_arrays(path: str, q: np.ndarray, component: np.ndarray, n: int) -> None:
    """``q`` (P, n) finite reals and ``component`` (P,) integers, or ResultFileError."""
    if q.dtype.kind not in "fiu" or q.ndim != 2 or q.shape[1] != n:
        raise ResultFileError(
            path, f"q has shape {q.shape} and dtype {q.dtype}; expected (P, {n}) floats"
        )
    if not np.all(np.isfinite(q)):
        raise ResultFileError(path, "q holds NaN or infinite values")
    if component.dtype.kind not in "iu" or component.shape != (q.shape[0],):
        raise ResultFileError(
            path,
            f"component has shape {component.shape} and dtype {component.dtype}; "
            f"expected ({q.shape[0]},) integers",
        )
