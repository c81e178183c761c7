"""Workspace maps: self-motion manifolds at every target of a grid, on one machine or Dask.

- :func:`compute_map` — run a method at every target (on a local or remote Dask
  cluster), store the rows in a fault-tolerant Parquet directory, resume on
  rerun; returns a pandas DataFrame.
- :func:`grid_targets`, :func:`load_targets`, :class:`Targets` — the targets.
- :func:`symmetry_reason`, :func:`half_plane` — the rotational shortcut of
  position maps on arms whose first joint turns about the base z axis.
- :func:`read_map`, :func:`read_map_meta`, :class:`MapStore` — the store.
- :func:`plot_map`, :func:`map_html` — heat-map slices, a Meshcat point cloud.

pandas, pyarrow and dask load only when a map is computed or read.
"""

from .compute import DEFAULT_PARAMS, MEASURES, METHODS
from .engine import SYMMETRY_MODES, TargetsNotComputed, WorkerSetupError, compute_map
from .store import COLUMNS, MapStore, read_map, read_map_meta
from .symmetry import half_plane, symmetry_reason
from .targets import Targets, grid_targets, load_targets

__all__ = [
    "COLUMNS",
    "DEFAULT_PARAMS",
    "MEASURES",
    "METHODS",
    "MapStore",
    "SYMMETRY_MODES",
    "Targets",
    "TargetsNotComputed",
    "WorkerSetupError",
    "compute_map",
    "grid_targets",
    "half_plane",
    "load_targets",
    "read_map",
    "read_map_meta",
    "symmetry_reason",
]
