"""Panda with an axis task: the tool tip at a point, its z axis along a direction.

A tool that may spin about its own axis (welding, drilling, spraying) leaves
the 7-DOF Panda two redundant degrees of freedom (m = 5): 2-D manifolds in
7-D joint space, cut by the joint limits. The cellular automaton finds every
component in the joint box; the atlas covers them uniformly. With the
``analytic`` extra (ssik) the sweep finds them exactly: the Panda's tool z axis
is joint 7's axis, so q7 only spins the tool and each manifold is a curve of
joints 1-6 times q7's range.

    python examples/03_panda_axis_task.py [OUT_DIR]   # panda_axis.npz goes to OUT_DIR
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.ca import cellular_automata
from smm_pin.finder import sweep_applies

# Output: the folder given as the first argument (created if missing; only the files named
# here are written in it), else a fresh temporary folder that is removed when the script ends.
_tmp = tempfile.TemporaryDirectory(prefix="smm-example-")
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else _tmp.name)
OUT.mkdir(parents=True, exist_ok=True)
if len(sys.argv) < 2:
    print(f"no output folder given: writing to {OUT}, removed at exit")

robot = smm_pin.load_robot("panda")  # fingers locked
q_ready = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
tool = robot.frame_placement(q_ready)
target = [*tool.translation, *tool.rotation[:, 2]]  # point and tool z axis of the ready pose
task = smm_pin.AxisTask(robot, target)
print(
    "target", np.round(target, 3).tolist(), "manifold dimension", task.manifold_dimension(q_ready)
)

if sweep_applies(task):  # the analytic extra is installed: an exact, complete finder
    from smm_pin.sweep import sweep

    sw = sweep(task, n=150)
    print(
        f"sweep: {sw.n_components} components, complete {sw.info['complete']},"
        f" grid {sw.info['grid']} ({', '.join(sw.info['swept_joints'])}), {sw.seconds:.2f} s"
    )
ca = cellular_automata(task, cell=0.3)
print(f"CA: {ca.n_components} components, sizes {ca.component_sizes}, {ca.seconds:.1f} s")
atlas = all_components(task, sigma=0.5, starts=200)
print(
    f"atlas: {atlas.n_components} components, {atlas.points} charts, {atlas.seconds:.1f} s,"
    f" max residual {atlas.max_residual:.1e}"
)
saved = atlas.save(OUT / "panda_axis.npz")
print(f"saved panda_axis.npz in {OUT} (smm plot {saved} --out panda_axis.png)")
