"""Heat-map slices of a workspace map: component count and size, like a reachability map.

:func:`plot_map` draws up to ``slices`` planes of constant x, y or z (evenly
spaced among the map's values on that axis). The top row colours each target
by its number of self-motion manifolds (legend: unreachable, 1, 2, …, error);
the bottom row by their size: the summed ``component_measure`` when the
method measures it (the sweep's grid measure, the atlas's chart areas
[rad^r]), otherwise the number of points. Targets on a grid are drawn as
cells; scattered targets (``--targets FILE``) as squares near the slice
(within half the slice spacing).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..exceptions import InvalidParameter
from ..files import atomic_savefig

__all__ = ["AXES", "map_sizes", "plot_map"]

#: Slice axes and the two axes each slice shows.
AXES = {"x": ("y", "z"), "y": ("x", "z"), "z": ("x", "y")}
_DECIMALS = 9  # coordinates are compared after rounding to 1 nm


def map_sizes(df) -> tuple[np.ndarray, str]:
    """Per-target manifold size and its label: summed measure when measured, else points."""
    measure = df["component_measure"]
    if measure.notna().any():
        vals = np.array([float(np.sum(v)) if v is not None else np.nan for v in measure])
        meta = df.attrs.get("smm_map", {})
        dim = "rad^r"
        return vals, f"total manifold measure [{dim}] ({meta.get('spec', {}).get('method', '')})"
    return df["points"].to_numpy(dtype=float, na_value=np.nan), "points on the manifolds"


def _levels(values: np.ndarray, count: int) -> np.ndarray:
    u = np.unique(np.round(values, _DECIMALS))
    if u.size <= count:
        return u
    return u[np.unique(np.linspace(0, u.size - 1, count).round().astype(int))]


def plot_map(df, out: str | Path, *, axis: str = "z", slices: int = 4, dpi: int = 100) -> dict:
    """Draw heat-map slices of a map (``read_map(MAP_DIR)``) to an image file.

    Args:
        df: the map DataFrame.
        out: image file (``.png``, or any format matplotlib writes).
        axis: slice normal, ``x``, ``y`` or ``z``.
        slices: number of slices (≥ 1), evenly spaced among the map's values.
        dpi: dots per inch.

    Returns:
        A summary: ``out``, ``axis``, ``slices`` (the coordinates [m]),
        ``targets_drawn``, ``max_components``, ``size`` (what the bottom row shows).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    if axis not in AXES:
        raise InvalidParameter("axis", axis, "x, y or z")
    if isinstance(slices, bool) or not isinstance(slices, int) or slices < 1:
        raise InvalidParameter("slices", slices, "an integer >= 1")
    if len(df) == 0:
        raise InvalidParameter("map", "no rows", "a map with at least one target")
    u_ax, v_ax = AXES[axis]
    coord = df[axis].to_numpy(dtype=float)
    levels = _levels(coord, slices)
    gap = np.min(np.diff(np.unique(np.round(coord, _DECIMALS))), initial=np.inf)
    half = 0.5 * gap if np.isfinite(gap) else np.inf
    err = df["error"].notna().to_numpy()
    comps = df["components"].to_numpy(dtype=float, na_value=np.nan)
    count = np.where(err, -1.0, np.nan_to_num(comps, nan=0.0))
    kmax = int(max(1, np.nanmax(count)))
    sizes, size_label = map_sizes(df)
    sizes = np.where(err | (np.nan_to_num(comps) == 0), np.nan, sizes)
    colours = ["#444444", "#dddddd", *[plt.cm.tab10(i % 10) for i in range(kmax)]]
    cmap = ListedColormap(colours)
    norm = BoundaryNorm(np.arange(-1.5, kmax + 1.0), cmap.N)
    fig, axs = plt.subplots(
        2, len(levels), figsize=(3.4 * len(levels) + 2.4, 6.8), squeeze=False, layout="constrained"
    )
    drawn = 0
    vmax = np.nanmax(sizes) if np.isfinite(sizes).any() else 1.0
    for j, level in enumerate(levels):
        sel = np.abs(coord - level) <= min(half, 1e-6) if np.isfinite(half) else np.ones_like(err)
        u = df[u_ax].to_numpy(dtype=float)[sel]
        v = df[v_ax].to_numpy(dtype=float)[sel]
        drawn += int(sel.sum())
        uu, vv = np.unique(np.round(u, _DECIMALS)), np.unique(np.round(v, _DECIMALS))
        grid = uu.size * vv.size == sel.sum()
        for row, (vals, kw) in enumerate(
            ((count[sel], {"cmap": cmap, "norm": norm}), (sizes[sel], {"cmap": "viridis"}))
        ):
            ax = axs[row, j]
            if row == 1:
                kw = {**kw, "vmin": 0.0, "vmax": vmax}
            if grid and uu.size > 1 and vv.size > 1:
                img = np.full((vv.size, uu.size), np.nan)
                img[np.searchsorted(vv, np.round(v, _DECIMALS)),
                    np.searchsorted(uu, np.round(u, _DECIMALS))] = vals  # fmt: skip
                du, dv = np.diff(uu).min(), np.diff(vv).min()
                extent = (uu[0] - du / 2, uu[-1] + du / 2, vv[0] - dv / 2, vv[-1] + dv / 2)
                im = ax.imshow(img, origin="lower", extent=extent, interpolation="nearest", **kw)
            else:
                im = ax.scatter(u, v, c=vals, marker="s", s=40, **kw)
            if row == 1 and j == len(levels) - 1:
                fig.colorbar(im, ax=axs[1, :].tolist(), shrink=0.9, label=size_label)
            ax.set_aspect("equal")
            ax.set_xlabel(f"{u_ax} [m]")
            ax.set_ylabel(f"{v_ax} [m]")
            ax.set_title(f"{'components' if row == 0 else 'size'}, {axis} = {level:.3g} m")
    labels = ["error", "unreachable", *[str(k) for k in range(1, kmax + 1)]]
    fig.legend(
        [Patch(color=c) for c in colours],
        labels,
        loc="outside right upper",
        title="self-motion manifolds",
        fontsize="small",
    )
    meta = df.attrs.get("smm_map", {}).get("spec", {})
    fig.suptitle(
        f"{meta.get('robot', '')} {meta.get('task', '')} map, method {meta.get('method', '')}: "
        f"{len(df)} targets"
    )

    try:
        atomic_savefig(fig, out, dpi=dpi)
    finally:
        plt.close(fig)
    return {
        "out": str(out),
        "axis": axis,
        "slices": [float(v) for v in levels],
        "targets_drawn": drawn,
        "max_components": kmax,
        "size": size_label,
    }
