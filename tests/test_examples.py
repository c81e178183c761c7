"""Every example script runs from a clean folder and prints what it promises."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

CASES = {
    "01_reproduce_table2.py": "methods agree: True",
    "02_own_urdf.py": "self-motion curve(s)",
    "03_panda_axis_task.py": "atlas: 3 components",
    "04_animate_self_motion.py": "wrote self_motion.html",
    "05_sweep_plugin.py": "plugin for this robot: planar4r",
    "06_analytic_vs_numeric_paths.py": "wrote analytic_vs_numeric.html",
    "07_workspace_map.py": "wrote dh5_map.png and dh5_map.html",
    "09_plan_tool_path.py": "wrote plan_tool_path/plan.npz",
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_example_runs(name, tmp_path):
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / name)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert CASES[name] in proc.stdout, proc.stdout[-2000:]
