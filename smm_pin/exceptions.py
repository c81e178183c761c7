"""Exceptions raised by smm_pin.

Every error the toolkit raises on bad input derives from :class:`SmmError`.
Each subclass builds its message from the offending value and the valid
choices, and also inherits the builtin exception it refines, so callers may
catch either ``SmmError`` or, for instance, ``ValueError``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = [
    "FrameNotFound",
    "InvalidParameter",
    "InvalidTarget",
    "MalformedUrdf",
    "ManifoldTooLarge",
    "MemoryBudgetExceeded",
    "NoPluginForRobot",
    "NotRedundant",
    "OutputFileError",
    "PathNotFound",
    "ResultFileError",
    "RobotFileNotFound",
    "SceneError",
    "SingularConfiguration",
    "SmmError",
    "ToolPathError",
    "UnknownRobot",
    "UnsupportedJoint",
    "format_bytes",
    "plain",
]


def plain(value: object) -> str:
    """A value as it reads in a message: NumPy scalars and arrays as plain Python numbers.

    ``np.float64(1.0)`` reads ``1.0``, an array ``[1.0, 2.0]``, a huge float ``1e+308``,
    strings keep their quotes (``'abc'``) so an empty or blank value stays visible.
    """
    if hasattr(value, "tolist") and type(value).__module__ == "numpy":
        value = value.tolist()  # type: ignore[union-attr]
    if isinstance(value, tuple):
        return "(" + ", ".join(plain(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    if isinstance(value, list):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    return repr(value)


def _close_matches(name: str, choices: Iterable[str], n: int = 3) -> list[str]:
    import difflib  # only for messages: kept off the start-up path

    return difflib.get_close_matches(name, list(choices), n=n, cutoff=0.5)


def _listing(choices: Sequence[str], limit: int = 12) -> str:
    shown = ", ".join(choices[:limit])
    if len(choices) > limit:
        shown += f", … ({len(choices) - limit} more)"
    return shown


class SmmError(Exception):
    """Base class of every error smm_pin raises on bad input or impossible work."""


class RobotFileNotFound(SmmError, FileNotFoundError):
    """A URDF path that does not exist."""

    def __init__(self, path: str) -> None:
        super().__init__(f"URDF file not found: {path!r}")
        self.path = path


class MalformedUrdf(SmmError, ValueError):
    """A URDF that cannot be parsed or has no usable kinematic chain."""

    def __init__(self, source: str, reason: str) -> None:
        super().__init__(f"malformed URDF {source}: {reason}")
        self.source = source
        self.reason = reason


class UnknownRobot(SmmError, ValueError):
    """A robot name that is neither built in nor in example-robot-data."""

    def __init__(self, name: str, known: Sequence[str]) -> None:
        close = _close_matches(name, known)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        super().__init__(
            f"unknown robot {name!r}{hint}; known robots: {_listing(list(known))}; "
            "or give a path to a .urdf file"
        )
        self.name = name
        self.known = list(known)


class UnsupportedJoint(SmmError, ValueError):
    """A joint type smm_pin cannot treat as one angle or one length."""

    def __init__(self, joint: str, kind: str) -> None:
        super().__init__(
            f"joint {joint!r} of type {kind} is not supported; valid: revolute, continuous, "
            "prismatic (lock it with locked_joints / --lock)"
        )
        self.joint = joint
        self.kind = kind


class FrameNotFound(SmmError, KeyError):
    """A frame name the robot does not have."""

    def __init__(self, name: str, frames: Sequence[str]) -> None:
        close = _close_matches(name, frames)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        msg = f"frame {name!r} not found{hint}; frames: {_listing(list(frames))}"
        super().__init__(msg)
        self.name = name
        self.frames = list(frames)

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class InvalidTarget(SmmError, ValueError):
    """A task target of the wrong length or with non-finite entries."""

    def __init__(self, target: object, expected: str) -> None:
        super().__init__(f"invalid target {plain(target)}: expected {expected}")
        self.target = target
        self.expected = expected


class InvalidParameter(SmmError, ValueError):
    """A parameter outside its valid range or set of choices."""

    def __init__(self, name: str, value: object, valid: str) -> None:
        super().__init__(f"invalid {name} {plain(value)}: valid is {valid}")
        self.name = name
        self.value = value
        self.valid = valid


def format_bytes(n: float) -> str:
    """``n`` bytes in the largest binary unit that keeps it ≥ 1 (``3.2 GiB``)."""
    n = float(n)
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if abs(n) >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


class MemoryBudgetExceeded(SmmError, MemoryError):
    """Work whose estimated memory exceeds the budget (see :mod:`smm_pin.validation`)."""

    def __init__(
        self, what: str, needed: float, budget: float, hint: str = "", param: str | None = None
    ) -> None:
        self.what = what
        self.needed = needed
        self.budget = budget
        self.hint = hint
        self.param = param
        super().__init__(self.message(f"parameter {param}" if param else None))

    def message(self, flag: str | None = None) -> str:
        """The message with the hint naming ``flag`` (the command's own option for ``param``).

        The command line names its own flag (``--n``, ``--sweep-n``) or none when it has
        no option for the parameter; Python callers read the parameter's name.
        """
        hint = f"{self.hint} ({flag})" if self.hint and flag else self.hint
        advice = f"{hint}; " if hint else ""
        return (
            f"{self.what} needs about {format_bytes(self.needed)}, over the memory budget of "
            f"{format_bytes(self.budget)}; {advice}raise the budget with SMM_MEMORY_BUDGET "
            "(e.g. SMM_MEMORY_BUDGET=32G) if the machine has the memory"
        )


class OutputFileError(SmmError, OSError):
    """An output path that cannot be written (a folder, missing parent, read-only, full)."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"cannot write {path!r}: {reason}")
        self.path = path
        self.reason = reason

    def __str__(self) -> str:  # OSError would format its own (errno, strerror) pair
        return str(self.args[0])


class NotRedundant(SmmError, ValueError):
    """A task whose dimension leaves the robot no redundancy (m >= n)."""

    def __init__(self, robot: str, n: int, task: str, m: int) -> None:
        super().__init__(
            f"robot {robot!r} has {n} joints and task {task!r} has dimension {m}: "
            f"a self-motion manifold needs more joints than task dimensions (n > m); "
            "choose a task of lower dimension (position m=3, axis m=5, pose m=6) "
            "or a robot with more joints"
        )
        self.robot = robot
        self.n = n
        self.task = task
        self.m = m


class ManifoldTooLarge(SmmError, ValueError):
    """A manifold of higher dimension than the numeric methods cover in their budget.

    The atlas and the cellular automaton cover an r-dimensional manifold with about
    (extent / step)^r charts or cells, so their work grows by an order of magnitude
    per dimension; past ``max_dimension`` they are refused before any work starts.
    """

    def __init__(self, method: str, r: int, n: int, task: str, m: int, max_dimension: int) -> None:
        super().__init__(
            f"r = {r}: the {task} task (m = {m}) leaves a {r}-dimensional manifold on "
            f"{n} joints, and {method} covers at most r = {max_dimension} (its work grows "
            "like (extent/step)^r, ten times or more per dimension); "
            f"use --task pose or --task axis (r = {max(n - 6, 0)} or {max(n - 5, 0)}), "
            f"or lock {r - max_dimension} joint(s) with --lock"
        )
        self.method = method
        self.r = r
        self.n = n
        self.task = task
        self.m = m
        self.max_dimension = max_dimension


class SingularConfiguration(SmmError, ArithmeticError):
    """The task Jacobian lost rank where a full-rank one is needed."""

    def __init__(self, rank: int, m: int, where: str = "", rtol: float | None = None) -> None:
        loc = f" at {where}" if where else ""
        thr = f" (singular values below {rtol:g} × the largest count as zero)" if rtol else ""
        super().__init__(f"singular configuration{loc}: task Jacobian rank {rank} < {m}{thr}")
        self.rank = rank
        self.m = m
        self.rtol = rtol


class NoPluginForRobot(SmmError, LookupError):
    """The sweep was asked for a robot that no closed-form plugin models."""

    def __init__(self, robot: str, plugins: Sequence[str], hint: str | None = None) -> None:
        super().__init__(
            f"no sweep plugin models robot {robot!r}; plugins: {_listing(list(plugins))}; "
            + (f"{hint}; " if hint else "")
            + "use the atlas or ca method, or register a plugin"
        )
        self.robot = robot
        self.plugins = list(plugins)


class PathNotFound(SmmError, RuntimeError):
    """No continuous self-motion path on the manifold between the requested configurations."""

    def __init__(self, reason: str) -> None:
        super().__init__(f"no self-motion path: {reason}")
        self.reason = reason


class ResultFileError(SmmError, ValueError):
    """A result file that is missing, unreadable, or not an smm_pin result."""

    def __init__(self, path: str, reason: str) -> None:
        super().__init__(f"cannot read result file {path!r}: {reason}")
        self.path = path
        self.reason = reason


class SceneError(SmmError, ValueError):
    """A scene file (obstacles, YAML) that is missing, not YAML, or not a valid scene."""

    def __init__(self, what: str, value: object, valid: str) -> None:
        super().__init__(f"bad scene: {what} {plain(value)}: valid is {valid}")
        self.what = what
        self.value = value
        self.valid = valid


class ToolPathError(SmmError, ValueError):
    """A tool-path file (CSV) that is missing, unreadable, or not a valid tool path.

    The message names the file, where in it the problem is (row and column, when
    there is one; rows count from 1 at the header line) and what is valid.
    """

    def __init__(self, path: str, reason: str, where: str = "", valid: str = "") -> None:
        at = f" ({where})" if where else ""
        fix = f"; valid is {valid}" if valid else ""
        super().__init__(f"bad tool path {path!r}{at}: {reason}{fix}")
        self.path = path
        self.reason = reason
        self.where = where
        self.valid = valid
