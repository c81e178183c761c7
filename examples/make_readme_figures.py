"""Make the README figures: a self-motion screenshot and a manifold plot, into a given folder.

The dh5 arm at the paper's target p = [0.2, 0, 0.3] m:

1. the sweep (N = 300) and the atlas (all components) compute the manifolds;
2. a closed self-motion loop is taken on the sweep's largest component
   (``smm path``), animated as a standalone page (``smm animate --html``) and
   photographed at one frame in headless Chromium (``#frame=K,still``);
3. the two results are drawn side by side, the loop over the sweep
   (``smm plot --axes q4 q5 q1``).

It writes only when asked, and only into the folder it is given (the README's
copies live in ``docs/img/``; regenerate them with
``python examples/make_readme_figures.py docs/img``). Needs Debian's
``chromium`` for the screenshot. With no folder it prints this usage and exits 2.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.motion.path import self_motion_path
from smm_pin.sweep import sweep
from smm_pin.viz.html import write_animation_html
from smm_pin.viz.plot import plot_manifolds

TARGET = (0.2, 0.0, 0.3)


def screenshot(page: Path, fragment: str, out: Path, size=(560, 420)) -> None:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        sys.exit("chromium not found (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [
                exe,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
                "--hide-scrollbars",
                "--virtual-time-budget=3000",
                f"--user-data-dir={profile}",
                f"--window-size={size[0]},{size[1]}",
                f"--screenshot={out}",
                f"{page.resolve().as_uri()}#{fragment}",
            ],
            check=True,
            capture_output=True,
            timeout=300,
        )


def main(out: Path) -> None:
    """Compute, photograph and plot, writing two PNG files into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, TARGET)
    swept = sweep(task, n=300)
    atlas = all_components(task)
    loop = self_motion_path(swept)  # the largest component, frames ≤ 0.05 rad apart
    print("sweep:", swept.points, "points, components", swept.component_sizes)
    print("atlas:", atlas.points, "charts, components", atlas.component_sizes)
    print("loop:", loop.info)

    with tempfile.TemporaryDirectory() as tmp:
        page = write_animation_html(loop, Path(tmp) / "loop.html", ghosts=3)
        shot = out / "dh5_self_motion.png"
        screenshot(page, f"frame={loop.points // 3},still", shot)
        Image.open(shot).convert("P", palette=Image.Palette.ADAPTIVE, colors=256).save(shot)

    plot = out / "dh5_manifolds.png"
    plot_manifolds(
        [[swept, loop], atlas],
        plot,
        axes=["q4", "q5", "q1"],
        size=(10.0, 4.5),
        dpi=80,
        max_points=20_000,
        titles=[
            f"sweep N = 300: {swept.points:,} points (20,000 drawn) + a self-motion loop",
            f"atlas: {atlas.points:,} charts",
        ],
    )
    Image.open(plot).convert("P", palette=Image.Palette.ADAPTIVE, colors=256).save(plot)
    for f in (shot, plot):
        print(f"wrote {f} ({f.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        usage = "usage: python examples/make_readme_figures.py OUT_DIR  (e.g. docs/img)"
        print(usage, file=sys.stderr)
        sys.exit(2)
    main(Path(sys.argv[1]))
