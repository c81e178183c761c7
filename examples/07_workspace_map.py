"""A workspace map: how many self-motion manifolds dh5 has at every target of a box.

Runs the sweep at every target of a 0.2 m grid on a local Dask cluster (two
worker processes on 127.0.0.1), using the arm's symmetry about its base z axis
(each (radius, z) is computed once), into a resumable Parquet directory; then
draws heat-map slices and a Meshcat page. Run it twice: the second run only
reads what the first wrote.

    python examples/07_workspace_map.py
"""

from smm_pin.workspace import compute_map, grid_targets
from smm_pin.workspace.html import write_map_html
from smm_pin.workspace.plot import plot_map

if __name__ == "__main__":  # Dask's worker processes import this file again
    targets = grid_targets([-1.0, 1.0, -1.0, 1.0, 0.0, 0.6], 0.2)  # 11 × 11 × 4 targets [m]
    df = compute_map("dh5", targets, "dh5_map", method="sweep", params={"n": 200}, workers=2)
    ok = df[df["error"].isna()]
    reachable, errors = int(df["reachable"].fillna(False).sum()), int(df["error"].notna().sum())
    print(f"{len(df)} targets, {reachable} reachable, {errors} on the base axis (sweep refuses)")
    for k, n in ok.groupby("components").size().items():
        print(f"  {n:4d} targets with {k} self-motion manifold(s)")
    computed = df[df["seconds"] > 0]
    print(f"{len(computed)} computed (symmetry), median {computed['seconds'].median():.3f} s each")
    plot_map(df, "dh5_map.png", slices=4)
    write_map_html(df, "dh5_map.html")
    print("wrote dh5_map.png and dh5_map.html")
