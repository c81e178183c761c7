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
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..exceptions import InvalidParameter, ResultFileError
from ..files import atomic_write

__all__ = ["COLUMNS", "MapStore", "read_map", "read_map_meta"]

META_FILE = "_smm_map.json"
LOCK_FILE = "_smm_map.lock"
FORMAT = "smm_pin.map/1"
#: Metadata entries a rerun must match.
_IDENTITY = ("spec", "targets", "symmetry")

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
    except (OSError, json.JSONDecodeError) as err:
        raise ResultFileError(str(p), f"unreadable metadata ({err})") from err
    if meta.get("format") != FORMAT:
        raise ResultFileError(str(p), f"format {meta.get('format')!r}, expected {FORMAT!r}")
    return meta


def _chunks(path: Path) -> list[Path]:
    return sorted(path.glob("part-*.parquet"))


def read_map(path: str | Path):  # -> pandas.DataFrame
    """The rows of a map directory as a pandas DataFrame, sorted by ``target_id``.

    Nullable columns use pandas' nullable dtypes (``Int64``, ``boolean``,
    ``string``); per-component columns hold one array per row. The metadata is
    in ``df.attrs["smm_map"]``.
    """
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    meta = read_map_meta(path)
    tables = []
    for f in _chunks(Path(path)):
        try:
            tables.append(pq.read_table(f, schema=_schema()))
        except (OSError, pa.ArrowException) as err:
            raise ResultFileError(str(f), f"unreadable chunk ({err})") from err
    table = pa.concat_tables(tables) if tables else _schema().empty_table()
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
            equal the stored ones when the directory holds a map.

    Raises:
        InvalidParameter: ``path`` is a file, a non-empty folder that is not a map,
            a map of other parameters, or locked by a running process.
    """

    def __init__(self, path: str | Path, meta: dict) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise InvalidParameter("--out", str(self.path), "a directory (MAP_DIR)")
        self.path.mkdir(parents=True, exist_ok=True)
        self.meta = {"format": FORMAT, **meta}
        meta_path = self.path / META_FILE
        if meta_path.exists():
            self._check(read_map_meta(self.path))
        elif any(not p.name.startswith(".") for p in self.path.iterdir()):
            raise InvalidParameter(
                "--out", str(self.path), "an empty or new folder, or an existing map directory"
            )
        self._lock()
        if not meta_path.exists():
            text = json.dumps(self.meta, indent=1, sort_keys=True)
            atomic_write(meta_path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
        for tmp in self.path.glob(".part-*.tmp"):  # left by a killed run (we hold the lock)
            tmp.unlink(missing_ok=True)
        self._schema = _schema(self.meta)
        self._next = 1 + max((int(f.stem.split("-")[1]) for f in _chunks(self.path)), default=-1)

    def _check(self, old: dict) -> None:
        new = json.loads(json.dumps(self.meta))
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
        """Target ids held by the chunks written so far (sorted, int64)."""
        import pyarrow.parquet as pq

        ids = [
            pq.read_table(f, columns=["target_id"]).column(0).to_numpy() for f in _chunks(self.path)
        ]
        return np.unique(np.concatenate(ids)) if ids else np.zeros(0, dtype=np.int64)

    def write_chunk(self, rows: list[dict]) -> Path:
        """Write ``rows`` (dicts with the :data:`COLUMNS`) as the next chunk, atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(rows, schema=self._schema)
        out = self.path / f"part-{self._next:06d}.parquet"
        self._next += 1
        return atomic_write(out, lambda tmp: pq.write_table(table, tmp))


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
