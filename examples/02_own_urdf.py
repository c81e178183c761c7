"""Load your own URDF and compute its self-motion manifolds.

Any URDF with revolute, continuous or prismatic joints works. Here a 4-DOF
spatial arm is written from a DH table to a file (as you would have your own
robot's URDF), loaded by path, and given a position task: n = 4, m = 3, so the
self-motions are curves (r = 1), traced by continuation on every component.

    python examples/02_own_urdf.py [OUT_DIR]   # arm4.urdf and arm4.npz go to OUT_DIR
"""

import math
import sys
import tempfile
from pathlib import Path

import smm_pin
from smm_pin.atlas import all_components

# Output: the folder given as the first argument (created if missing; only the files named
# here are written in it), else a fresh temporary folder that is removed when the script ends.
_tmp = tempfile.TemporaryDirectory(prefix="smm-example-")
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else _tmp.name)
OUT.mkdir(parents=True, exist_ok=True)
if len(sys.argv) < 2:
    print(f"no output folder given: writing to {OUT}, removed at exit")

rows = [
    smm_pin.DHRow(a=0.0, alpha=math.pi / 2, d=0.2),
    smm_pin.DHRow(a=0.3, alpha=0.0),
    smm_pin.DHRow(a=0.25, alpha=math.pi / 2),
    smm_pin.DHRow(a=0.2, alpha=0.0),
]
path = OUT / "arm4.urdf"
path.write_text(smm_pin.dh_to_urdf(rows, "arm4"))

robot = smm_pin.load_robot(str(path))  # any URDF path
print(robot, "periodic joints:", robot.periodic.tolist())
task = smm_pin.PositionTask(robot, [0.3, 0.2, 0.35])
result = all_components(task, sigma=0.1, starts=100)
print(
    f"{result.n_components} self-motion curve(s), {result.points} points,"
    f" closed: {result.arrays['curve_closed'].tolist()}, max residual {result.max_residual:.1e} m"
)
result.save(path.with_suffix(".npz"))
print("saved", path.with_suffix(".npz"))
