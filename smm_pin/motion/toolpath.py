"""Tool paths: the waypoints a task follows, read from a CSV file, and their step bounds.

File format (docs/plan-cli.md, "The tool-path file"): a header line naming the columns, then one
waypoint a row, comma-separated. The columns name the task kind:

- ``x,y,z`` — a position task [m];
- ``x,y,z,roll,pitch,yaw`` — a pose task [m, rad] (roll-pitch-yaw as
  :class:`~smm_pin.kinematics.tasks.PoseTask` reads them);
- ``x,y,z,dx,dy,dz`` — an axis task: position [m] and tool-axis direction (any
  non-zero length; it is normalised on reading);

plus an optional ``t`` column: the time of each waypoint [s], strictly increasing.
Column order is free, names are case-insensitive, spaces around names and numbers
are ignored, blank lines and lines starting with ``#`` are skipped, and a UTF-8 byte
order mark is accepted. Everything else is refused with a
:class:`~smm_pin.exceptions.ToolPathError` naming the file, the row (lines of the
file count from 1) and column, and what is valid. Whether a waypoint is *reachable* is not the
reader's business: the planner answers that (``feasible: false``).

The step bounds a path's times imply are in :mod:`smm_pin.motion.steps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter, ToolPathError

__all__ = [
    "COLUMNS",
    "MAX_FILE_BYTES",
    "MIN_DIRECTION",
    "TIME_COLUMN",
    "ToolPath",
    "parse_tool_path",
    "read_tool_path",
]

#: The columns of each task kind, in waypoint order.
COLUMNS: dict[str, tuple[str, ...]] = {
    "position": ("x", "y", "z"),
    "pose": ("x", "y", "z", "roll", "pitch", "yaw"),
    "axis": ("x", "y", "z", "dx", "dy", "dz"),
}
#: The optional time column [s].
TIME_COLUMN = "t"
#: Largest tool-path file read [bytes] (10⁶ waypoints of pose rows fit easily).
MAX_FILE_BYTES = 200_000_000
#: Axis directions shorter than this are refused (as
#: :class:`~smm_pin.kinematics.tasks.AxisTask` does).
MIN_DIRECTION = 1e-9

_KNOWN = sorted({c for cols in COLUMNS.values() for c in cols} | {TIME_COLUMN})


def _headers_help() -> str:
    parts = [f"{kind}: {','.join(cols)}" for kind, cols in COLUMNS.items()]
    return "a header naming the columns (" + "; ".join(parts) + "), optionally with t [s]"


@dataclass(frozen=True)
class ToolPath:
    """Waypoints of one task kind, in path order.

    Attributes:
        kind: ``position``, ``pose`` or ``axis``.
        waypoints: targets, shape (K, m) with m = 3 or 6, columns in the order of
            :data:`COLUMNS` [m, rad]; axis directions normalised.
        times: waypoint times, shape (K,) strictly increasing [s], or None.
        source: where the waypoints came from (the file name, or ``<text>``).
    """

    kind: str
    waypoints: NDArray[np.float64]
    times: NDArray[np.float64] | None = None
    source: str = "<text>"

    @property
    def n_waypoints(self) -> int:
        """Number of waypoints K."""
        return int(self.waypoints.shape[0])

    @property
    def positions(self) -> NDArray[np.float64]:
        """Tool positions, shape (K, 3) [m]."""
        return self.waypoints[:, :3]

    def to_dict(self) -> dict:
        """JSON-ready description: kind, source, the waypoints and times."""
        return {
            "kind": self.kind,
            "source": self.source,
            "columns": list(COLUMNS[self.kind]),
            "waypoints": self.waypoints.tolist(),
            "times": None if self.times is None else self.times.tolist(),
        }


def read_tool_path(path: str | Path, task: str | None = None) -> ToolPath:
    """Read a tool-path CSV file.

    Args:
        path: the file.
        task: the task kind the file must be for (``--task``); None accepts any kind
            the header names.

    Returns:
        The :class:`ToolPath`.

    Raises:
        ToolPathError: a missing file, a folder, an empty, binary or oversized file,
            or contents :func:`parse_tool_path` refuses.
    """
    name = str(path)
    p = Path(path)
    if not p.exists():
        raise ToolPathError(name, "no such file", valid="a CSV file of waypoints")
    if p.is_dir():
        raise ToolPathError(name, "it is a folder", valid="a CSV file of waypoints")
    if not p.is_file():
        raise ToolPathError(name, "not a regular file", valid="a CSV file of waypoints")
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise ToolPathError(name, f"{size:,} bytes is too large", valid=f"≤ {MAX_FILE_BYTES:,}")
    try:
        data = p.read_bytes()
    except OSError as err:
        raise ToolPathError(name, f"cannot be read ({err.strerror or err})") from err
    if b"\x00" in data:
        raise ToolPathError(name, "it is a binary file (NUL bytes)", valid="a text CSV file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise ToolPathError(
            name, f"not UTF-8 text (byte {err.start})", valid="a text CSV file"
        ) from err
    return parse_tool_path(text, source=name, task=task)


def _header(
    fields: list[str], source: str, task: str | None, line: int = 1
) -> tuple[str, list[str]]:
    """The task kind the header names, and the lower-case column names."""
    names = [f.strip().lower() for f in fields]
    where = f"row {line}, the header"
    for i, n in enumerate(names):
        if not n:
            raise ToolPathError(source, f"column {i + 1} has no name", where, _headers_help())
        try:
            float(n)
        except ValueError:
            pass
        else:
            raise ToolPathError(
                source, f"the first line is numbers ({n!r}), not a header", where, _headers_help()
            )
        if n not in _KNOWN:
            raise ToolPathError(
                source, f"unknown column {n!r}", where, f"columns among {', '.join(_KNOWN)}"
            )
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ToolPathError(source, f"column {dup[0]!r} appears twice", where, "each column once")
    have = set(names) - {TIME_COLUMN}
    fits = [k for k, cols in COLUMNS.items() if set(cols) == have]
    if task is not None:
        if task not in COLUMNS:
            raise InvalidParameter("task", task, f"one of {', '.join(sorted(COLUMNS))}")
        if task not in fits:
            need = COLUMNS[task]
            missing = [c for c in need if c not in have]
            extra = sorted(have - set(need))
            what = []
            if missing:
                what.append(f"missing column(s) {','.join(missing)}")
            if extra:
                what.append(f"column(s) {','.join(extra)} not used by a {task} task")
            also = f" (the header fits a {fits[0]} task)" if fits else ""
            raise ToolPathError(
                source,
                "; ".join(what) + f" for --task {task}{also}",
                where,
                f"{','.join(need)} (optionally t)",
            )
        return task, names
    if not fits:
        near = sorted(
            (len(set(cols) - have), kind) for kind, cols in COLUMNS.items() if have < set(cols)
        )
        hint = ""
        if near:
            kind = near[0][1]
            missing = [c for c in COLUMNS[kind] if c not in have]
            hint = f" (missing column(s) {','.join(missing)} for a {kind} task)"
        raise ToolPathError(
            source, f"columns {','.join(names)} fit no task kind{hint}", where, _headers_help()
        )
    return fits[0], names


def parse_tool_path(text: str, *, source: str = "<text>", task: str | None = None) -> ToolPath:
    """Parse the text of a tool-path CSV file (see the module docstring).

    Args:
        text: the file's contents.
        source: the name used in messages.
        task: the task kind the text must be for, or None.

    Returns:
        The :class:`ToolPath`.

    Raises:
        ToolPathError: no header, an unknown, duplicate or missing column, a header
            that fits no task kind (or not ``task``), a row of the wrong length, a
            value that is not a finite number, fewer than two waypoints, a zero-length
            axis direction, or times that do not strictly increase.
    """
    rows: list[tuple[int, list[str]]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            rows.append((lineno, stripped.split(",")))
    if not rows:
        raise ToolPathError(source, "the file is empty", valid=_headers_help())
    header_line, header = rows[0]
    kind, names = _header(header, source, task, header_line)
    body = rows[1:]
    if len(body) < 2:
        raise ToolPathError(
            source, f"{len(body)} waypoint row(s)", valid="at least 2 waypoints, one a row"
        )
    values = np.empty((len(body), len(names)))
    for r, (lineno, fields) in enumerate(body):
        if len(fields) != len(names):
            raise ToolPathError(
                source,
                f"{len(fields)} values for {len(names)} columns",
                f"row {lineno}",
                f"one value per column ({','.join(names)})",
            )
        for c, field in enumerate(fields):
            try:
                v = float(field.strip())
            except ValueError:
                raise ToolPathError(
                    source,
                    f"{field.strip()!r} is not a number",
                    f"row {lineno}, column {names[c]}",
                    "a number",
                ) from None
            if not math.isfinite(v):
                raise ToolPathError(
                    source,
                    f"{field.strip()!r} is not finite",
                    f"row {lineno}, column {names[c]}",
                    "a finite number (no NaN or inf)",
                )
            values[r, c] = v
    lines = [lineno for lineno, _ in body]
    waypoints = values[:, [names.index(c) for c in COLUMNS[kind]]]
    if kind == "axis":
        norm = np.linalg.norm(waypoints[:, 3:], axis=1)
        if np.any(norm < MIN_DIRECTION):
            bad = int(np.argmax(norm < MIN_DIRECTION))
            raise ToolPathError(
                source,
                f"the axis direction dx,dy,dz has length {norm[bad]:.3g}",
                f"row {lines[bad]}",
                "a direction of non-zero length",
            )
        waypoints[:, 3:] /= norm[:, None]
    times = None
    if TIME_COLUMN in names:
        times = values[:, names.index(TIME_COLUMN)].copy()
        dt = np.diff(times)
        if np.any(dt <= 0):
            bad = int(np.argmax(dt <= 0)) + 1
            raise ToolPathError(
                source,
                f"t = {times[bad]:g} s does not come after {times[bad - 1]:g} s",
                f"row {lines[bad]}, column t",
                "strictly increasing times [s]",
            )
    return ToolPath(kind=kind, waypoints=waypoints, times=times, source=source)
