"""A workspace map: how many self-motion manifolds dh5 has at every target of a box.

Runs the sweep at every target of a 0.2 m grid on a local Dask cluster (two
worker processes on 127.0.0.1), using the arm's symmetry about its base z axis
(each (radius, z) is computed once), into a resumable Parquet directory; then
draws heat-map slices and a Meshcat page. Run it twice into the same folder:
the second run only reads what the first wrote.

    python examples/07_workspace_map.py [OUT_DIR]   # OUT_DIR/dh5_map/, dh5_map.png, .html

Without OUT_DIR everything goes to a temporary folder removed at the end.
``SMM_EXAMPLE_SMALL=1`` maps a coarser grid (0.4 m instead of 0.2 m), for quick tests.
"""

import os
import sys
import tempfile
from pathlib import Path

from smm_pin.workspace import compute_map, grid_targets
from smm_pin.workspace.html import write_map_html
from smm_pin.workspace.plot import plot_map


def main(out: Path) -> None:
    """Map dh5 into ``out / "dh5_map"`` and draw it beside."""
    step = 0.4 if os.environ.get("SMM_EXAMPLE_SMALL") else 0.2
    targets = grid_targets([-1.0, 1.0, -1.0, 1.0, 0.0, 0.6], step)  # step 0.2: 11 × 11 × 4 [m]
    df = compute_map("dh5", targets, out / "dh5_map", method="sweep", params={"n": 200}, workers=2)
    ok = df[df["error"].isna()]
    reachable, errors = int(df["reachable"].fillna(False).sum()), int(df["error"].notna().sum())
    print(f"{len(df)} targets, {reachable} reachable, {errors} on the base axis (sweep refuses)")
    for k, n in ok.groupby("components").size().items():
        print(f"  {n:4d} targets with {k} self-motion manifold(s)")
    computed = df[df["seconds"] > 0]
    print(f"{len(computed)} computed (symmetry), median {computed['seconds'].median():.3f} s each")
    plot_map(df, out / "dh5_map.png", slices=4)
    write_map_html(df, out / "dh5_map.html")
    print(f"wrote dh5_map.png and dh5_map.html in {out}")


if __name__ == "__main__":  # Dask's worker processes import this file again
    if len(sys.argv) > 1:
        main(Path(sys.argv[1]))
    else:
        with tempfile.TemporaryDirectory(prefix="smm-example-") as tmp:
            print(f"no output folder given: writing to {tmp}, removed at exit")
            main(Path(tmp))
