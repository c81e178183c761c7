"""Joint trajectories of a plan (``smm plot PLAN.npz --out FIG.png``).

One line per joint against the waypoint index (or the waypoint time [s] when the
tool path has a ``t`` column): the plan solid, the local baseline tracker
(``baseline_q``, up to where it stopped) dashed in the same colour. Periodic joints
are drawn on [−π, π] with the line broken where it wraps
(:func:`smm_pin.viz.plot.wrap_breaks`); dotted vertical lines mark the waypoints where
the plan changes component; the title gives the plan's cost and the baseline's
outcome.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidParameter, SmmError
from ..files import atomic_savefig, check_output_path
from ..manifold import ManifoldSet
from .plot import MAX_PIXELS, MIN_PIXELS

__all__ = ["plot_plan"]

_COLORS = plt.get_cmap("tab10").colors


def _periodic(plan: ManifoldSet) -> NDArray[np.bool_]:
    try:
        return np.asarray(plan.load_robot().periodic, dtype=bool)
    except SmmError:  # the robot cannot be loaded here: treat in-range angles as periodic
        q = plan.q
        return (q.min(axis=0) >= -np.pi - 1e-9) & (q.max(axis=0) <= np.pi + 1e-9)


def _broken(x: NDArray, y: NDArray, periodic: bool) -> tuple[NDArray, NDArray]:
    """(x, y) with NaN inserted where a periodic y jumps across ±π."""
    if not periodic or len(y) < 2:
        return x, y
    jump = np.flatnonzero(np.abs(np.diff(y)) > np.pi) + 1
    return np.insert(x.astype(float), jump, np.nan), np.insert(y, jump, np.nan)


def plot_plan(
    plan: ManifoldSet,
    out: str | Path,
    *,
    size: tuple[float, float] | None = None,
    dpi: int = 100,
    baseline: bool = True,
) -> dict:
    """Draw a plan's joint trajectories to an image file (written atomically).

    Args:
        plan: a plan file's result (``method == "plan"``, see
            :mod:`smm_pin.motion.plan_file`).
        out: the image file; its suffix picks the format (``.png``, ``.svg``, ``.pdf`` …).
        size: figure size (width, height) [inch]; 8 × 4.5 when None.
        dpi: resolution; the image is ``size × dpi`` pixels.
        baseline: draw the baseline tracker's trajectory too (when the file has it).

    Returns:
        A summary: ``out``, ``width``, ``height`` [px], ``waypoints``, ``joints``,
        ``baseline_frames`` (0 when not drawn), ``component_changes``.

    Raises:
        InvalidParameter: not a plan, an infeasible plan (nothing to draw), a bad size,
            dpi or format.
    """
    if plan.method != "plan":
        raise InvalidParameter("result", plan.method, "a plan file (smm plan --out PLAN.npz)")
    if plan.points == 0:
        reason = plan.info.get("infeasible_reason") or "no configurations"
        raise InvalidParameter("plan", "infeasible", f"a feasible plan to draw ({reason})")
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 10 <= dpi <= 1000:
        raise InvalidParameter("dpi", dpi, "an integer in [10, 1000]")
    width, height = size if size is not None else (8.0, 4.5)
    lo, hi = MIN_PIXELS / dpi, MAX_PIXELS / dpi
    if not (lo <= width <= hi and lo <= height <= hi):
        raise InvalidParameter(
            "size", (width, height), f"a width and height in [{lo:.3g}, {hi:.3g}] inch at {dpi} dpi"
        )
    fmt = Path(out).suffix.lstrip(".").lower() or "png"
    fig = plt.figure(figsize=(width, height), dpi=dpi)
    try:
        if fmt not in fig.canvas.get_supported_filetypes():
            raise InvalidParameter(
                "image format",
                fmt,
                f"one of {', '.join(sorted(fig.canvas.get_supported_filetypes()))}",
            )
        check_output_path(out)
        times = plan.arrays.get("times")
        k = plan.points
        x = np.asarray(times, dtype=float) if times is not None else np.arange(k, dtype=float)
        periodic = _periodic(plan)
        base = plan.arrays.get("baseline_q") if baseline else None
        base = None if base is None or len(base) == 0 else np.asarray(base, dtype=float)
        ax = fig.add_subplot(1, 1, 1)
        for j, name in enumerate(plan.joint_names):
            color = _COLORS[j % len(_COLORS)]
            ax.plot(*_broken(x, plan.q[:, j], bool(periodic[j])), color=color, lw=1.6, label=name)
            if base is not None:
                xb = x[: len(base)]
                ax.plot(*_broken(xb, base[:, j], bool(periodic[j])), color=color, lw=1.0, ls="--")
        changes = [int(c) for c in plan.info.get("component_changes", []) if 0 <= int(c) < k]
        for c in changes:
            ax.axvline(x[c], color="0.4", lw=0.8, ls=":")
        if periodic.any():
            ax.set_yticks(
                [-np.pi, -np.pi / 2, 0.0, np.pi / 2, np.pi], ["−π", "−π/2", "0", "π/2", "π"]
            )
        ax.set_xlabel("t [s]" if times is not None else "waypoint")
        ax.set_ylabel("joint value [rad / m]")
        cost = plan.info.get("cost")
        title = f"{Path(plan.robot).name}: plan along {k} waypoints" + (
            f", cost {cost:.4g} rad" if isinstance(cost, int | float) else ""
        )
        b = plan.info.get("baseline") or {}
        if b:
            outcome = (
                "finished" if b.get("finished") else f"failed at waypoint {b.get('failed_at')}"
            )
            title += (
                f"\nbaseline (dashed): {outcome}, length {b.get('length', float('nan')):.4g} rad"
            )
        if changes:
            title += f"; dotted: component changes at {changes}"
        ax.set_title(title, fontsize=9)
        ax.legend(loc="upper right", fontsize=7, frameon=False, ncol=2)
        fig.tight_layout()

        atomic_savefig(fig, out, dpi=dpi, fmt=fmt)
    finally:
        plt.close(fig)
    return {
        "out": str(out),
        "width": round(width * dpi),
        "height": round(height * dpi),
        "waypoints": k,
        "joints": len(plan.joint_names),
        "baseline_frames": 0 if base is None else len(base),
        "component_changes": changes,
    }
