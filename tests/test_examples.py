"""Every example script runs, prints what it promises, and writes only into its output folder."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

#: What each example prints, and the files it writes into the folder it is given.
CASES = {
    "01_reproduce_table2.py": ("methods agree: True", set()),
    "02_own_urdf.py": ("self-motion curve(s)", {"arm4.urdf", "arm4.npz"}),
    "03_panda_axis_task.py": ("atlas: 3 components", {"panda_axis.npz"}),
    "04_animate_self_motion.py": (
        "wrote self_motion.html",
        {"self_motion.npz", "self_motion.html"},
    ),
    "05_sweep_plugin.py": ("plugin for this robot: planar4r", set()),
    "06_analytic_vs_numeric_paths.py": (
        "wrote analytic_vs_numeric.html",
        {"my_arm.urdf", "analytic_vs_numeric.html"},
    ),
    "07_workspace_map.py": (
        "wrote dh5_map.png and dh5_map.html",
        {"dh5_map", "dh5_map.png", "dh5_map.html"},
    ),
    "08_collisions.py": ("collision-free", {"panda_shelf.npz"}),
    "09_plan_tool_path.py": (
        "wrote plan.npz, plan.html and plan_joints.png",
        {"yaw3r.urdf", "plan.npz", "plan.html", "plan_joints.png"},
    ),
}


def test_every_example_is_listed():
    assert sorted(CASES) == sorted(p.name for p in EXAMPLES.glob("[0-9][0-9]_*.py"))


@pytest.mark.parametrize("name", sorted(CASES))
def test_example_runs(name, tmp_path):
    """Run from a working folder with an output folder given: files only in the latter."""
    work, out = tmp_path / "work", tmp_path / "out"
    work.mkdir()
    env = {**os.environ, "SMM_EXAMPLE_SMALL": "1", "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name), str(out)],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    promise, files = CASES[name]
    assert promise in proc.stdout, proc.stdout[-2000:]
    written = {p.name for p in out.iterdir()} if out.exists() else set()
    assert written == files
    assert list(work.iterdir()) == []  # nothing in the folder it ran from
