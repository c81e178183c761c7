"""The targets of a workspace map: a box grid or a file of points.

A map's targets are tool positions [m], one row each, numbered by their row
(``target_id``). A box grid lists its points in C order (x slowest, z
fastest); a file gives them in its own order.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidParameter

__all__ = ["MAX_TARGETS", "Targets", "grid_targets", "load_targets"]

#: Refuse maps with more targets than this (a typo in --step, not a map).
MAX_TARGETS = 10_000_000


@dataclass(frozen=True)
class Targets:
    """Target positions of a map.

    Attributes:
        points: positions, shape (T, 3) [m].
        spec: how they were made (``{"box": [...], "step": h}`` or ``{"file": ...}``),
            JSON-ready, stored in the map's metadata.
    """

    points: NDArray[np.float64]
    spec: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "points", _check_points(self.points, "targets"))

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def digest(self) -> str:
        """SHA-256 of the positions (float64 bytes): two maps with it agree on their targets."""
        return hashlib.sha256(np.ascontiguousarray(self.points, dtype="<f8").tobytes()).hexdigest()


def _check_points(points: ArrayLike, what: str) -> NDArray[np.float64]:
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidParameter(what, points, "numbers, three per target (x y z [m])") from err
    if p.ndim == 1 and p.size == 3:
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] == 0:
        raise InvalidParameter(what, f"shape {p.shape}", "one row of x y z [m] per target (T, 3)")
    if not np.all(np.isfinite(p)):
        raise InvalidParameter(what, "NaN or inf", "finite numbers")
    if p.shape[0] > MAX_TARGETS:
        raise InvalidParameter(what, f"{p.shape[0]:,} targets", f"at most {MAX_TARGETS:,}")
    return np.ascontiguousarray(p)


def grid_targets(box: ArrayLike, step: float) -> Targets:
    """The points of a box on a grid of spacing ``step``.

    Args:
        box: ``[x0, x1, y0, y1, z0, z1]`` [m], each lower bound ≤ its upper bound.
        step: grid spacing h > 0 [m]; each axis gets ``x0 + k h`` for
            ``k = 0 … floor((x1 − x0)/h)`` (the upper bound is included when the
            extent is a multiple of h, to 1e-9 relative).

    Returns:
        The targets, C order (x slowest, z fastest).

    Raises:
        InvalidParameter: a bad box or step, or more than :data:`MAX_TARGETS` points.
    """
    try:
        b = np.asarray(box, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidParameter("box", box, "six numbers X0 X1 Y0 Y1 Z0 Z1 [m]") from err
    if b.size != 6 or not np.all(np.isfinite(b)):
        raise InvalidParameter("box", list(np.ravel(box)), "six finite numbers X0 X1 Y0 Y1 Z0 Z1")
    if np.any(b[1::2] < b[0::2]):
        raise InvalidParameter("box", b.tolist(), "lower bounds ≤ upper bounds (X0 ≤ X1, …)")
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not step > 0:
        raise InvalidParameter("step", step, "a finite number > 0 [m]")
    if not math.isfinite(step):
        raise InvalidParameter("step", step, "a finite number > 0 [m]")
    axes = []
    for lo, hi in zip(b[0::2], b[1::2], strict=True):
        k = math.floor((hi - lo) / step * (1 + 1e-9) + 1e-9) + 1
        if k > MAX_TARGETS:
            raise InvalidParameter("step", step, f"a grid of at most {MAX_TARGETS:,} targets")
        axes.append(lo + step * np.arange(k))
    count = math.prod(a.size for a in axes)
    if count > MAX_TARGETS:
        raise InvalidParameter("step", step, f"a grid of at most {MAX_TARGETS:,} targets")
    mesh = np.meshgrid(*axes, indexing="ij")
    points = np.stack([m.reshape(-1) for m in mesh], axis=1)
    return Targets(points, {"box": [float(v) for v in b], "step": float(step)})


def load_targets(path: str | Path) -> Targets:
    """Targets from a file: ``.npy`` (T, 3) float array, or text (``.csv``/``.txt``).

    Text files have one target per line, ``x y z`` [m] separated by commas or
    white space; ``#`` starts a comment; a first line that is not numbers is a header.

    Raises:
        InvalidParameter: a missing file, or contents that are not (T, 3) finite numbers.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidParameter("--targets", str(p), "an existing .npy, .csv or .txt file")
    if p.suffix == ".npy":
        try:
            data = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as err:
            raise InvalidParameter("--targets", str(p), f"a readable .npy file ({err})") from err
    else:
        lines = p.read_text(encoding="utf-8", errors="replace").splitlines()
        rows: list[list[float]] = []
        header = False
        for i, line in enumerate(lines):
            text = line.split("#", 1)[0].replace(",", " ").split()
            if not text:
                continue
            try:
                rows.append([float(v) for v in text])
            except ValueError as err:
                if rows or header:
                    raise InvalidParameter(
                        "--targets", f"{p}:{i + 1}: {line.strip()!r}", "numbers x y z [m]"
                    ) from err
                header = True
        if any(len(r) != 3 for r in rows):
            bad = next(r for r in rows if len(r) != 3)
            raise InvalidParameter("--targets", f"{p}: row {bad}", "three numbers per row (x y z)")
        data = np.array(rows, dtype=float).reshape(-1, 3)
    try:
        return Targets(data, {"file": str(p.resolve())})
    except InvalidParameter as err:
        raise InvalidParameter("--targets", f"{p}: {err.value}", err.valid) from err
