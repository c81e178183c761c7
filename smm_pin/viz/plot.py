"""Matplotlib projections of manifold sets, as in the paper's Fig. 6.

Each result is drawn as a 3-D scatter of three joint coordinates, coloured by
component (noise grey). Periodic coordinates are drawn on [−π, π] (ticks −π, 0, π);
a path result (``method="path"``) is drawn as a line that is broken wherever it
crosses ±π, so the wrap never shows as a false line across the box. Large sets
(10⁵–10⁶ points) are subsampled for display — uniformly, seeded, keeping every
component visible — and each panel's title says how many points are shown.
Several results make a side-by-side figure (e.g. sweep vs atlas); several
results may also share one panel (a manifold with a path on it).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter, SmmError
from ..files import atomic_savefig, check_output_path
from ..manifold import ManifoldSet

__all__ = [
    "COLOR_CHOICES",
    "DEFAULT_MAX_POINTS",
    "MAX_PIXELS",
    "MIN_PIXELS",
    "axis_indices",
    "default_axes",
    "display_subsample",
    "plot_manifolds",
    "point_clearance",
    "wrap_breaks",
]

#: Points drawn per panel at most; larger sets are subsampled for display.
DEFAULT_MAX_POINTS = 30_000
#: Image sides allowed [px]: Agg draws at most 2^16 px a side; 16,384 keeps an image
#: under 1 GiB of RGBA (16,384² × 4 bytes); below 16 px nothing is legible.
MIN_PIXELS, MAX_PIXELS = 16, 16_384
_COLORS = plt.get_cmap("tab10").colors
_NOISE = (0.6, 0.6, 0.6)


def axis_indices(result: ManifoldSet, axes: Sequence[str]) -> list[int]:
    """Joint indices of axis names: ``q1`` … ``qn`` (1-based, as the paper) or joint names.

    Raises:
        InvalidParameter: not three names, or an unknown name.
    """
    names = list(result.joint_names)
    if len(axes) != 3:
        raise InvalidParameter("axes", list(axes), "three joints, e.g. q4 q5 q1")
    out = []
    for a in axes:
        if a in names:
            out.append(names.index(a))
        elif a[:1] in "qQ" and a[1:].isdigit() and 1 <= int(a[1:]) <= len(names):
            out.append(int(a[1:]) - 1)
        else:
            valid = f"q1 … q{len(names)} or a joint name ({', '.join(names)})"
            raise InvalidParameter("axis", a, valid)
    return out


def default_axes(result: ManifoldSet) -> list[str]:
    """The paper's (q4, q5, q1) for the 5-joint dh5 arm; else the three most spread joints."""
    n = len(result.joint_names)
    if result.robot == "dh5" and n == 5:
        return ["q4", "q5", "q1"]
    if n <= 3:
        return [f"q{i + 1}" for i in range(n)] + ["q1"] * (3 - n)
    q = result.q
    # circular spread for angles: 1 − |mean of e^{iq}|, comparable across joints
    spread = 1.0 - np.abs(np.mean(np.exp(1j * q), axis=0)) if len(q) else np.zeros(n)
    top = sorted(np.argsort(-spread, kind="stable")[:3])
    return [f"q{i + 1}" for i in top]


def display_subsample(
    component: NDArray[np.int64], max_points: int, seed: int = 0
) -> NDArray[np.intp]:
    """Indices of at most ``max_points`` points, proportional per component, each kept visible.

    Args:
        component: labels (P,).
        max_points: budget ≥ 1.
        seed: random seed.

    Returns:
        Sorted indices into the points.
    """
    p = len(component)
    if p <= max_points:
        return np.arange(p)
    rng = np.random.default_rng(seed)
    keep = []
    labels, counts = np.unique(component, return_counts=True)
    for lab, cnt in zip(labels, counts, strict=True):
        idx = np.flatnonzero(component == lab)
        take = min(cnt, max(round(max_points * cnt / p), min(cnt, 50)))
        keep.append(rng.choice(idx, size=take, replace=False))
    return np.sort(np.concatenate(keep))


def wrap_breaks(xyz: NDArray[np.float64], periodic: NDArray[np.bool_]) -> NDArray[np.float64]:
    """A polyline with NaN rows inserted where a periodic coordinate jumps across ±π.

    Args:
        xyz: polyline vertices (F, 3), periodic coordinates in [−π, π).
        periodic: mask (3,), True for angles.

    Returns:
        The vertices with a NaN row between consecutive ones that differ by more
        than π in a periodic coordinate (matplotlib breaks the line there).
    """
    if len(xyz) < 2:
        return xyz
    jump = np.any(np.abs(np.diff(xyz[:, periodic], axis=0)) > np.pi, axis=1)
    if not jump.any():
        return xyz
    out = np.insert(xyz, np.flatnonzero(jump) + 1, np.nan, axis=0)
    return out


#: ``color`` choices of :func:`plot_manifolds`.
COLOR_CHOICES = ("component", "clearance", "free")


def point_clearance(result: ManifoldSet, collisions: dict | None = None) -> NDArray[np.float64]:
    """Clearance [m] per point: the result's own, else computed (``collisions`` settings first).

    Args:
        result: the result.
        collisions: :meth:`CollisionModel.to_dict` settings to use instead of the result's.

    Raises:
        InvalidParameter: no clearance recorded and no collision settings to compute it.
    """
    from .collision import clearance_of, collision_model_of

    if collisions is None:
        if "clearance" in result.arrays:
            return np.asarray(result.arrays["clearance"], dtype=float)
        model = collision_model_of(result, result.load_robot())
    else:
        from ..collision import CollisionModel

        model = CollisionModel.from_dict(result.load_robot(), collisions)
    if model is None:
        raise InvalidParameter(
            "color", "clearance", "a result computed with collisions, or a scene (--scene)"
        )
    return clearance_of(result, model)


def _draw_clearance(ax, q: NDArray, clearance: NDArray, mode: str, margin: float) -> None:
    size = 4.0 if len(q) < 5000 else 1.0
    if mode == "free":
        free = clearance > margin
        for m, color, name in ((free, "tab:green", "free"), (~free, "tab:red", "colliding")):
            if m.any():
                ax.scatter(*q[m].T, s=size, color=color, depthshade=False, lw=0, label=name)
        return
    shown = np.clip(clearance, 0.0, 0.1)
    ax.scatter(*q.T, s=size, c=shown, cmap="RdYlGn", vmin=0.0, vmax=0.1, depthshade=False, lw=0)


def _draw(
    ax,
    result: ManifoldSet,
    idx: list[int],
    periodic,
    max_points: int,
    seed: int,
    color: str = "component",
    collisions: dict | None = None,
    names: dict[int, str] | None = None,
) -> tuple[str, int]:
    q = result.q[:, idx]
    if result.method == "path":
        line = wrap_breaks(q, periodic)
        ax.plot(line[:, 0], line[:, 1], line[:, 2], color="black", lw=1.6, label="path")
        ax.scatter(*q[0], color="black", s=25, marker="o")
        return f"path: {result.points:,} frames", result.points
    keep = display_subsample(result.component, max_points, seed)
    q, comp = q[keep], result.component[keep]
    if color != "component":
        clearance = point_clearance(result, collisions)[keep]
        margin = float((collisions or result.info.get("collisions") or {}).get("clearance", 0.0))
        _draw_clearance(ax, q, clearance, color, margin)
        free = int(np.count_nonzero(clearance > margin))
        return f"{result.method}: {len(keep):,} points drawn, {free:,} free", len(keep)
    size = 4.0 if len(q) < 5000 else 1.0
    for k, lab in enumerate(np.unique(comp)):
        m = comp == lab
        color = _NOISE if lab < 0 else _COLORS[int(lab) % len(_COLORS)]
        name = "noise" if lab < 0 else (names or {}).get(int(lab), f"component {lab}")
        ax.scatter(*q[m].T, s=size, color=color, depthshade=False, lw=0, label=name, zorder=k)
    shown = "" if len(keep) == result.points else f" ({len(keep):,} shown, subsampled)"
    return f"{result.method}: {result.points:,} points{shown}", len(keep)


def plot_manifolds(
    results: Sequence[ManifoldSet] | Sequence[Sequence[ManifoldSet]],
    out: str | Path,
    *,
    axes: Sequence[str] | None = None,
    max_points: int = DEFAULT_MAX_POINTS,
    size: tuple[float, float] | None = None,
    dpi: int = 100,
    titles: Sequence[str] | None = None,
    seed: int = 0,
    color: str = "component",
    collisions: dict | None = None,
    topology: bool = False,
) -> dict:
    """Draw 3-D projections of manifold sets side by side and save a PNG.

    Args:
        results: one panel per entry; an entry may be a list of results drawn
            together (e.g. ``[manifold, path]``).
        out: image file (``.png``; any format matplotlib writes).
        axes: three joints per panel (``q4 q5 q1`` or joint names);
            :func:`default_axes` of the first result when None.
        max_points: points drawn per result at most (subsampled for display).
        size: figure size (width, height) [inch]; 5 × 4.5 per panel when None.
        dpi: resolution; the image is ``size × dpi`` pixels exactly.
        titles: panel titles (method and point counts when None).
        seed: subsampling seed.
        color: ``component``; ``clearance`` (red at contact → green at ≥ 0.1 m);
            ``free`` (green free, red colliding): from ``arrays["clearance"]``, else
            computed with the result's collision settings or ``collisions``.
        collisions: :meth:`CollisionModel.to_dict` settings (``scene``, …) used for
            ``clearance`` / ``free`` instead of the result's.
        topology: with ``color="component"``, name each component in the legend by
            its shape (:func:`smm_pin.topology.component_topology`:
            ``component 0: closed, genus 5, turns joint1+…``).

    Returns:
        A summary: ``out``, ``width``, ``height`` [px], ``axes``, and per panel
        the points in the results and the points drawn.
    """
    panels = [[r] if isinstance(r, ManifoldSet) else list(r) for r in results]
    if not panels or any(not p for p in panels):
        raise InvalidParameter("results", len(panels), "at least one result per panel")
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 1:
        raise InvalidParameter("max_points", max_points, "an integer ≥ 1")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 10 <= dpi <= 1000:
        raise InvalidParameter("dpi", dpi, "an integer in [10, 1000]")
    if color not in COLOR_CHOICES:
        raise InvalidParameter("color", color, f"one of {', '.join(COLOR_CHOICES)}")
    if titles is not None and len(titles) != len(panels):
        raise InvalidParameter("titles", list(titles), f"{len(panels)} titles, one per panel")
    first = panels[0][0]
    axes = list(axes) if axes is not None else default_axes(first)
    width, height = size if size is not None else (5.0 * len(panels), 4.5)
    if not (width > 0 and height > 0):
        raise InvalidParameter("size", size, "a positive width and height [inch]")
    lo, hi = MIN_PIXELS / dpi, MAX_PIXELS / dpi
    if not (lo <= width <= hi and lo <= height <= hi):
        raise InvalidParameter(
            "size",
            (width, height),
            f"a width and height in [{lo:.3g}, {hi:.3g}] inch at {dpi} dpi "
            f"({MIN_PIXELS} to {MAX_PIXELS:,} pixels a side)",
        )
    fmt = Path(out).suffix.lstrip(".").lower() or "png"
    formats = plt.figure().canvas.get_supported_filetypes()
    plt.close("all")
    if fmt not in formats:
        raise InvalidParameter("image format", fmt, f"one of {', '.join(sorted(formats))}")
    check_output_path(out)
    fig = plt.figure(figsize=(width, height), dpi=dpi)
    summary_panels = []
    try:
        for i, group in enumerate(panels):
            ax = fig.add_subplot(1, len(panels), i + 1, projection="3d")
            idx = axis_indices(group[0], axes)
            periodic = _periodic_mask(group[0], idx)
            lines = []
            drawn = 0
            for res in group:
                if list(res.joint_names) != list(group[0].joint_names):
                    raise InvalidParameter(
                        "results in one panel", res.robot, "results for the same joints"
                    )
                names = _topology_names(res) if topology and color == "component" else None
                line, count = _draw(
                    ax, res, idx, periodic, max_points, seed, color, collisions, names
                )
                lines.append(line)
                drawn += count
            for setter, per in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), periodic, strict=True):
                if per:
                    setter(-np.pi, np.pi)
            for tick, per in zip(
                (ax.set_xticks, ax.set_yticks, ax.set_zticks), periodic, strict=True
            ):
                if per:
                    tick([-np.pi, 0.0, np.pi], ["−π", "0", "π"])
            ax.set_xlabel(axes[0])
            ax.set_ylabel(axes[1])
            ax.set_zlabel(axes[2])
            title = titles[i] if titles is not None else "\n".join(lines)
            ax.set_title(title, fontsize=9)
            labelled = [c for c in ax.collections if not c.get_label().startswith("_")]
            if 0 < len(labelled) <= 8:  # an empty result has nothing to put in a legend
                ax.legend(loc="upper left", fontsize=7, markerscale=3, frameon=False)
            summary_panels.append(
                {"points": [r.points for r in group], "drawn": drawn, "title": title}
            )
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.04, top=0.9, wspace=0.08)

        atomic_savefig(fig, out, dpi=dpi, fmt=fmt)
    finally:
        plt.close(fig)
    return {
        "out": str(out),
        "width": round(width * dpi),
        "height": round(height * dpi),
        "axes": axes,
        "panels": summary_panels,
    }


def _topology_names(result: ManifoldSet) -> dict[int, str] | None:
    """Legend names ``component K: shape`` (None for results without a complex, e.g. paths)."""
    from ..topology import component_topology
    from ..topology.build import METHODS

    if result.method not in METHODS:
        return None
    report = component_topology(result)
    return {c.component: f"component {c.component}: {c.short()}" for c in report.components}


def _periodic_mask(result: ManifoldSet, idx: list[int]) -> NDArray[np.bool_]:
    """Which plotted coordinates are angles on the circle (from the robot when loadable)."""
    try:
        robot = result.load_robot()
        return np.asarray(robot.periodic)[idx]
    except SmmError:  # a result whose robot cannot be loaded here: infer from the data
        q = result.q[:, idx]
        return (q.min(axis=0) >= -np.pi - 1e-9) & (q.max(axis=0) <= np.pi + 1e-9)
