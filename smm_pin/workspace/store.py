"""The workspace map's store: a Parquet dataset directory that survives faults.

Layout of a map directory::

    MAP_DIR/
      _smm_map.json        metadata: robot, task, method, parameters, targets, version
      part-000000.parquet  one chunk: the rows of the targets of one batch
      part-000001.parquet  …

Every file is written to a hidden temporary name and renamed into place
(:func:`smm_pin.files.atomic_write`), so a chunk is either whole or absent:
an interrupted run (Ctrl-C, a killed worker or driver) leaves only whole
chunks, and the temporaries (names starting with ``.``) are ignored by
readers — pyarrow and pandas skip ``.`` and ``_`` files when they read the
directory as a dataset (``pandas.read_parquet(MAP_DIR)``). Each chunk also
carries the metadata in its Parquet schema (key ``smm_map``), so a chunk
copied elsewhere still says what it is. A rerun compares its metadata with
the stored one, refuses a different map, and computes only the targets no
chunk holds. One run at a time writes a map (a lock file ``_smm_map.lock``
holds the writer's process id; a stale lock of a dead process is taken over).

Resume trusts nothing it did not check (:func:`check_chunk`): every chunk must
read as Parquet, have exactly the map's columns and types, carry this map's
identity in its schema metadata, and hold rows whose ``target_id`` is one of
the map's targets (each once) at that target's position. A chunk that fails is
moved aside to ``.damaged-part-….parquet`` (hidden: readers skip it; kept for
inspection), said on the log, and its targets are computed again. Rows are keyed
by ``target_id``: when two chunks hold the same target (a copied chunk, a
recomputed target) the later chunk's row is the one read, so a duplicated chunk
never adds rows. Rows whose error came from the environment (memory budget,
a worker without the robot file; :data:`ENVIRONMENT_ERRORS`) are not results:
resume computes those targets again.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..exceptions import InvalidParameter, ResultFileError
from ..files import atomic_write, atomic_write_text

__all__ = [
    "COLUMNS",
    "ENVIRONMENT_ERRORS",
    "MapStore",
    "check_chunk",
    "environmental",
    "read_map",
    "read_map_meta",
]

META_FILE = "_smm_map.json"
LOCK_FILE = "_smm_map.lock"
FORMAT = "smm_pin.map/1"
#: Metadata entries a rerun must match.
_IDENTITY = ("spec", "targets", "symmetry")

#: Error types that say something about the machine, not the target: a row holding one is
#: not a result (resume computes the target again). Memory: the budget (``SMM_MEMORY_BUDGET``)
#: or the machine; files: a worker that cannot read the robot or a mesh; imports: a worker
#: without smm_pin's dependencies.
ENVIRONMENT_ERRORS = (
    "MemoryBudgetExceeded",
    "MemoryError",
    "OSError",
    "RobotFileNotFound",
    "FileNotFoundError",
    "PermissionError",
    "ImportError",
    "ModuleNotFoundError",
)
#: Where a damaged chunk is moved (``.damaged-`` + its name): hidden, so readers skip it.
DAMAGED_PREFIX = ".damaged-"


def environmental(error: object) -> bool:
    """True when a row's ``error`` text names one of :data:`ENVIRONMENT_ERRORS`."""
    if not isinstance(error, str):
        return False
    if error.startswith("InvalidParameter: invalid SMM_MEMORY_BUDGET"):  # a worker's setting
        return True
    return error.split(":", 1)[0].strip() in ENVIRONMENT_ERRORS


#: Columns of a map: name → Arrow type name (``list<…>``: one value per component).
COLUMNS: dict[str, str] = {
    "target_id": "int64",
    "x": "float64",
    "y": "float64",
    "z": "float64",
    "source_id": "int64",
    "reachable": "bool",
    "components": "int32",
    "points": "int64",
    "noise_points": "int64",
    "component_sizes": "list<int64>",
    "component_measure": "list<float64>",
    "component_closed": "list<bool>",
    "singular": "bool",
    "singular_source": "string",
    "complete": "bool",
    "unseen_mass": "float64",
    "component_hits": "list<int64>",
    "component_singular": "list<bool>",
    "empty_reason": "string",
    "max_residual": "float64",
    "seconds": "float64",
    "error": "string",
}


def _schema(meta: dict | None = None):
    import pyarrow as pa

    types = {
        "int64": pa.int64(),
        "int32": pa.int32(),
        "float64": pa.float64(),
        "bool": pa.bool_(),
        "string": pa.string(),
    }

    def arrow(name: str):
        if name.startswith("list<"):
            return pa.list_(types[name[5:-1]])
        return types[name]

    md = {b"smm_map": json.dumps(meta, sort_keys=True).encode()} if meta else None
    return pa.schema([(k, arrow(v)) for k, v in COLUMNS.items()], metadata=md)


def read_map_meta(path: str | Path) -> dict:
    """The metadata of the map directory ``path``.

    Raises:
        ResultFileError: not a map directory, or unreadable metadata.
    """
    p = Path(path) / META_FILE
    if not p.is_file():
        raise ResultFileError(str(path), f"not a workspace map directory (no {META_FILE})")
    try:
        meta = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        raise ResultFileError(str(p), f"unreadable metadata ({err})") from err
    if not isinstance(meta, dict):
        raise ResultFileError(
            str(p), f"not a map's metadata (a JSON {type(meta).__name__}, expected an object)"
        )
    if meta.get("format") != FORMAT:
        raise ResultFileError(str(p), f"format {meta.get('format')!r}, expected {FORMAT!r}")
    spec, targets = meta.get("spec"), meta.get("targets")
    if not (
        isinstance(spec, dict)
        and all(isinstance(spec.get(k), str) for k in ("robot", "task", "method"))
        and isinstance(targets, dict)
        and isinstance(targets.get("count"), int)
        and not isinstance(targets.get("count"), bool)
        and targets["count"] >= 0
    ):
        raise ResultFileError(
            str(p), "not a map's metadata (needs spec.robot/task/method and targets.count)"
        )
    return meta


def _chunks(path: Path) -> list[Path]:
    """The chunk files in write order (by their number, then name)."""
    return sorted(path.glob("part-*.parquet"), key=lambda f: (_number(f), f.name))


def check_chunk(path: str | Path, meta: dict, points=None):  # -> (pyarrow.Table | None, str)
    """Read one chunk and check it belongs to the map of ``meta``.

    Args:
        path: the chunk file.
        meta: the map's metadata (its ``spec``, ``targets`` and ``symmetry`` are the identity).
        points: the map's target positions (T, 3) [m], or None (positions not checked).

    Returns:
        ``(table, "")`` for a good chunk, ``(None, reason)`` for a damaged or foreign one.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as err:
        return None, f"not a readable Parquet file ({str(err).splitlines()[0][:120]})"
    if not table.schema.remove_metadata().equals(_schema()):
        return None, "not a map chunk (other columns or types)"
    try:
        own = json.loads((table.schema.metadata or {}).get(b"smm_map", b"null"))
    except (ValueError, UnicodeDecodeError):
        own = None
    if not isinstance(own, dict) or any(own.get(k) != meta.get(k) for k in _IDENTITY):
        return None, "a chunk of another map (its metadata differs)"
    ids = table.column("target_id").to_numpy(zero_copy_only=False)
    count = int((meta.get("targets") or {}).get("count", 0))
    if table.column("target_id").null_count or np.any((ids < 0) | (ids >= count)):
        return None, f"target ids outside 0 … {count - 1}"
    if np.unique(ids).size != ids.size:
        return None, "a target twice in one chunk"
    if points is not None and ids.size:
        xyz = np.stack(
            [table.column(c).to_numpy(zero_copy_only=False) for c in "xyz"], axis=1
        ).astype(float)
        if not np.allclose(xyz, np.asarray(points, dtype=float)[ids], rtol=0, atol=1e-12):
            return None, "rows at positions that are not their targets'"
    return table, ""


def _latest(table):  # -> pyarrow.Table
    """Rows keyed by ``target_id``: the last row of each target (later chunks win)."""
    ids = table.column("target_id").to_numpy(zero_copy_only=False)
    if np.unique(ids).size == ids.size:
        return table
    last = ids.size - 1 - np.unique(ids[::-1], return_index=True)[1]
    return table.take(np.sort(last))


def read_map(path: str | Path):  # -> pandas.DataFrame
    """The rows of a map directory as a pandas DataFrame, sorted by ``target_id``.

    Nullable columns use pandas' nullable dtypes (``Int64``, ``boolean``,
    ``string``); per-component columns hold one array per row. One row per
    target: a target held by several chunks reads from the last one. The
    metadata is in ``df.attrs["smm_map"]``.

    Raises:
        ResultFileError: not a map directory, or a chunk that is damaged or of
            another map (rerunning ``smm map`` on the folder sets it aside and
            recomputes its targets).
    """
    import pandas as pd
    import pyarrow as pa

    meta = read_map_meta(path)
    tables = []
    for f in _chunks(Path(path)):
        table, why = check_chunk(f, meta)
        if table is None:
            raise ResultFileError(
                str(f), f"{why}; rerun the same smm map on the folder to recompute it"
            )
        tables.append(table.replace_schema_metadata(None))
    table = _latest(pa.concat_tables(tables)) if tables else _schema().empty_table()
    mapping = {
        pa.int64(): pd.Int64Dtype(),
        pa.int32(): pd.Int32Dtype(),
        pa.bool_(): pd.BooleanDtype(),
        pa.string(): pd.StringDtype(),
    }
    df = table.to_pandas(types_mapper=mapping.get)
    df = df.sort_values("target_id", kind="stable").reset_index(drop=True)
    df.attrs["smm_map"] = meta
    return df


class MapStore:
    """Writer of one map directory: metadata check, resume set, atomic chunks.

    Args:
        path: the map directory (created when missing).
        meta: the run's metadata; ``spec``, ``targets`` and ``symmetry`` must
            equal the stored ones when the directory holds a map, and so must
            ``robot.sha256`` (the robot description) when both record it.
        points: the map's target positions (T, 3) [m]: chunks are checked against them.
        log: where a damaged chunk is reported (default: nowhere).

    Raises:
        InvalidParameter: ``path`` is a file, a non-empty folder that is not a map,
            a map of other parameters or of another robot description, or locked by
            a running process.
    """

    def __init__(
        self,
        path: str | Path,
        meta: dict,
        *,
        points=None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise InvalidParameter("--out", str(self.path), "a directory (MAP_DIR)")
        self.created = not self.path.exists()
        if self.created:  # remember what we made: discard() removes only that
            missing = [self.path, *(p for p in self.path.parents if not p.exists())]
            self._made = missing[::-1]
        else:
            self._made = []
        self.path.mkdir(parents=True, exist_ok=True)
        self.meta = {"format": FORMAT, **meta}
        self._points = points
        self._log = log or (lambda line: None)
        meta_path = self.path / META_FILE
        if meta_path.exists():
            self._check(read_map_meta(self.path))
        elif any(not p.name.startswith(".") for p in self.path.iterdir()):
            raise InvalidParameter(
                "--out", str(self.path), "an empty or new folder, or an existing map directory"
            )
        self._lock()
        self._wrote_meta = not meta_path.exists()
        if self._wrote_meta:
            text = json.dumps(self.meta, indent=1, sort_keys=True)
            atomic_write_text(meta_path, text)
        for tmp in self.path.glob(".part-*.tmp"):  # left by a killed run (we hold the lock)
            tmp.unlink(missing_ok=True)
        self._schema = _schema(self.meta)
        self._done = self._scan()
        self._next = 1 + max((_number(f) for f in _chunks(self.path)), default=-1)

    def _scan(self) -> np.ndarray:
        """Check every chunk; set damaged ones aside; the ids of targets with a result."""
        ids_all, env_all = [], []
        stored = read_map_meta(self.path)
        for f in _chunks(self.path):
            table, why = check_chunk(f, stored, self._points)
            if table is None:
                aside = f.with_name(DAMAGED_PREFIX + f.name)
                os.replace(f, aside)
                self._log(
                    f"chunk {f.name} is damaged ({why}): moved aside to {aside.name}; "
                    "its targets are computed again"
                )
                continue
            ids_all.append(table.column("target_id").to_numpy(zero_copy_only=False))
            env_all.append([environmental(e) for e in table.column("error").to_pylist()])
        if not ids_all:
            return np.zeros(0, dtype=np.int64)
        ids, env = np.concatenate(ids_all), np.concatenate(env_all).astype(bool)
        last = ids.size - 1 - np.unique(ids[::-1], return_index=True)[1]  # later chunks win
        return np.sort(ids[last][~env[last]]).astype(np.int64)

    def discard(self) -> None:
        """Remove what this store created when no chunk was written (a run that never started).

        A folder that existed before is left as it was found, apart from the metadata
        file when this store wrote it; the lock is released in any case.
        """
        self.close()
        if _chunks(self.path):
            return
        if self._wrote_meta:
            (self.path / META_FILE).unlink(missing_ok=True)
        for folder in reversed(self._made):
            try:
                folder.rmdir()  # only when empty
            except OSError:
                return

    def _check(self, old: dict) -> None:
        new = json.loads(json.dumps(self.meta))
        was = (old.get("robot") or {}).get("sha256") if isinstance(old.get("robot"), dict) else None
        now = (new.get("robot") or {}).get("sha256")
        if was is not None and now is not None and was != now:
            raise InvalidParameter(
                "--out",
                str(self.path),
                "a new folder: the robot description changed since this map was started "
                f"(URDF text, locked joints or frame: sha256 {was[:12]}… stored, {now[:12]}… now)",
            )
        diff = [k for k in _IDENTITY if old.get(k) != new.get(k)]
        if diff:
            what = []
            for k in diff:
                a, b = old.get(k) or {}, new.get(k) or {}
                if isinstance(a, dict) and isinstance(b, dict):
                    keys = sorted(x for x in set(a) | set(b) if a.get(x) != b.get(x))
                    what += [f"{k}.{x}: stored {a.get(x)!r}, given {b.get(x)!r}" for x in keys]
                else:
                    what.append(f"{k}: stored {a!r}, given {b!r}")
            raise InvalidParameter(
                "--out",
                str(self.path),
                "a new folder, or the same map to resume (this one differs in "
                + "; ".join(what)[:400]
                + ")",
            )

    def _lock(self) -> None:
        lock = self.path / LOCK_FILE
        for _ in range(2):
            try:
                fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    pid = int(lock.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and pid != os.getpid() and _alive(pid):
                    raise InvalidParameter(
                        "--out", str(self.path), f"a map no other run is writing (pid {pid} is)"
                    ) from None
                lock.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            return

    def close(self) -> None:
        """Release the lock."""
        (self.path / LOCK_FILE).unlink(missing_ok=True)

    def __enter__(self) -> MapStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def done_ids(self) -> np.ndarray:
        """Ids of the targets with a result (sorted, int64): in a good chunk, no environment error.

        The chunks were checked when the store opened; chunks written since add their ids.
        """
        return self._done

    def write_chunk(self, rows: list[dict]) -> Path:
        """Write ``rows`` (dicts with the :data:`COLUMNS`) as the next chunk, atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(rows, schema=self._schema)
        ids = np.asarray([int(r["target_id"]) for r in rows], dtype=np.int64)
        env = np.array([environmental(r.get("error")) for r in rows], dtype=bool)
        self._done = np.union1d(np.setdiff1d(self._done, ids[env]), ids[~env])
        out = self.path / f"part-{self._next:06d}.parquet"
        self._next += 1
        return atomic_write(out, lambda tmp: pq.write_table(table, tmp))


def _number(chunk: Path) -> int:
    try:
        return int(chunk.stem.split("-")[1])
    except (IndexError, ValueError):
        return -1


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
