"""Analytic against numeric: a 7-DOF arm from a URDF file, sweep, atlas, two paths, one page.

1. Load a 7-DOF arm from a URDF file (here the Panda's URDF, written to a file
   first, as your own arm's would be); the analytic plugin recognises it by its
   kinematics (needs ``pip install 'smm_pin[analytic]'``, the library ssik).
2. Pose task at the tool pose of a configuration; the analytic sweep (all
   closed-form branches over q7, folds glued, refined) finds every component.
3. The atlas (continuation) covers the same manifold, seeded by the sweep.
4. The same self-motion between two configurations on both results, compared
   (length, largest step, task error, time, discrete Fréchet distance).
5. A standalone page plays both paths side by side (open it in a browser).

    python examples/06_analytic_vs_numeric_paths.py [OUT_DIR]   # my_arm.urdf and the page
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.motion.path_compare import compare_paths
from smm_pin.sweep import find_plugin, sweep
from smm_pin.viz.compare_html import write_comparison_html

# Output: the folder given as the first argument (created if missing; only the files named
# here are written in it), else a fresh temporary folder that is removed when the script ends.
_tmp = tempfile.TemporaryDirectory(prefix="smm-example-")
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else _tmp.name)
OUT.mkdir(parents=True, exist_ok=True)
if len(sys.argv) < 2:
    print(f"no output folder given: writing to {OUT}, removed at exit")

# 1. a URDF file of a 7-DOF arm (a copy of the Panda's, its meshes referenced by absolute
#    path; use your own file here)
panda = smm_pin.load_robot("panda")
urdf = OUT / "my_arm.urdf"
urdf.write_text(panda.urdf.replace("package://", f"file://{panda.package_dirs[0]}/"))
robot = smm_pin.load_robot(
    urdf, frame="panda_hand_tcp", locked_joints=["panda_finger_joint1", "panda_finger_joint2"]
)
plugin = find_plugin(robot)
print(f"{robot.name}: {robot.nq} joints, analytic plugin: {plugin.name if plugin else None}")

# 2. the pose of a configuration, and the analytic sweep of its self-motion manifold
q_pose = np.array([0.3, -0.4, 0.2, -2.2, 0.3, 1.9, 0.6])
task = smm_pin.PoseTask(robot, robot.frame_placement(q_pose))
analytic = sweep(task, n=300, refine=True)
print(
    f"sweep: {analytic.n_components} components {analytic.component_sizes}, "
    f"{analytic.points} points in {analytic.seconds * 1e3:.0f} ms, "
    f"max task error {task.errors(analytic.q).max():.1e}"
)

# 3. the atlas of every component (seeded by the sweep's components, no random starts)
numeric = all_components(task, starts=0)
print(f"atlas: {numeric.n_components} components, {numeric.points} charts")

# 4. the same self-motion on both, between two configurations of q_pose's component
label = int(analytic.component[np.argmin(robot.distance(analytic.q, q_pose))])
points = analytic.component_points(label)
start, goal = points[len(points) // 5], points[len(points) // 2]
cmp = compare_paths(analytic, numeric, start=start, goal=goal, names=("sweep", "atlas"))
print(cmp.table())

# 5. both paths side by side: solid arm (sweep) and green ghost (atlas)
page = write_comparison_html(cmp.to_manifold_set(), OUT / "analytic_vs_numeric.html")
print(f"wrote {page.name} in {OUT}")
