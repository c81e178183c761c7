"""Collisions: the Panda on a table with a shelf, self-collision on.

Loads the scene file beside this script, checks two configurations (the ready
pose, and the arm folded down into the table), then takes the axis-task
manifold at the ready pose and says how much of it is collision-free. The
methods that respect ``robot.collisions`` return only free configurations; the
check here (``robot.feasible``, limits and collisions) is independent of them.

    python examples/08_collisions.py [OUT_DIR]   # panda_shelf.npz goes to OUT_DIR
    smm info panda --scene examples/scenes/panda_table_shelf.yaml --collisions
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import smm_pin
from smm_pin.atlas import all_components

# Output: the folder given as the first argument (created if missing; only the files named
# here are written in it), else a fresh temporary folder that is removed when the script ends.
_tmp = tempfile.TemporaryDirectory(prefix="smm-example-")
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else _tmp.name)
OUT.mkdir(parents=True, exist_ok=True)
if len(sys.argv) < 2:
    print(f"no output folder given: writing to {OUT}, removed at exit")

SCENE = Path(__file__).resolve().parent / "scenes" / "panda_table_shelf.yaml"

robot = smm_pin.load_robot("panda", scene=SCENE)  # self-collision on, SRDF pairs disabled
cm = robot.collisions
print(
    f"scene: {len(cm.scene.obstacles)} obstacles ({', '.join(o.name for o in cm.scene.obstacles)})"
)
print(f"pairs checked: {len(cm.pair_names)}, disabled: {len(cm.disabled_pairs)}")

q_ready = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
d, k = cm.distance(q_ready)
print(
    f"ready pose free: {cm.is_free(q_ready)}, clearance {float(d):.3f} m to {cm.pair_names[int(k)]}"
)

q_down = q_ready.copy()
q_down[1] = 1.6  # shoulder forward: the hand goes down through the table
d, k = cm.distance(q_down)
print(f"shoulder at 1.6 rad in collision: {not cm.is_free(q_down)} ({cm.pair_names[int(k)]})")

tool = robot.frame_placement(q_ready)
task = smm_pin.AxisTask(robot, [*tool.translation, *tool.rotation[:, 2]])
result = all_components(task, sigma=0.5, starts=60, rng=0)
free = robot.feasible(result.q)
print(
    f"axis-task manifold: {result.n_components} components, {result.points} points, "
    f"{np.count_nonzero(free)} collision-free"
)
saved = result.save(OUT / "panda_shelf.npz")
print(f"saved panda_shelf.npz in {OUT}")
print(f"  smm plot {saved} --out free.png --color free --scene {SCENE}")
