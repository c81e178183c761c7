"""Plan a motion along a tool path over every self-motion manifold, beside a local tracker.

The arm: a yaw joint and a planar 3R arm (links 0.35 m, joints 2–4 limited to
±1.7 rad), generated from its DH table. The tool path: a straight line of 0.4 m in
20 waypoints, 0.1 s apart (``paths/yaw3r_line.csv``); the step bound is
min(0.1 rad, URDF velocity limit × Δt) per joint. From a fixed start on the first waypoint the
local pseudo-inverse tracker (what a user writes with Pinocchio) runs into a joint
limit; the planner moves along the self-motion while it follows the line and finishes.
Writes the URDF, the plan file, a page that plays it and a plot of the joint
trajectories into the folder given as its argument (created if missing), or, with
none, into a temporary folder removed when it ends.

    python examples/09_plan_tool_path.py ~/smm-examples

The same from the command line:

    smm plan ~/smm-examples/yaw3r.urdf --frame ee --task position \
        --path examples/paths/yaw3r_line.csv \
        --start 0.117108744567 -0.703489305645 0.496006020565 0.997014443838 --out plan.npz
"""

import math
import sys
import tempfile
from pathlib import Path

import smm_pin
from smm_pin.motion.baseline import track
from smm_pin.motion.plan import plan
from smm_pin.motion.plan_file import plan_to_manifold_set
from smm_pin.motion.steps import step_bounds
from smm_pin.viz.plan_html import write_plan_html
from smm_pin.viz.plan_plot import plot_plan

HERE = Path(__file__).resolve().parent
# Output: the folder given as the first argument (created if missing; only the files named
# here are written in it), else a fresh temporary folder that is removed when the script ends.
_tmp = tempfile.TemporaryDirectory(prefix="smm-example-")
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else _tmp.name)
OUT.mkdir(parents=True, exist_ok=True)
if len(sys.argv) < 2:
    print(f"no output folder given: writing to {OUT}, removed at exit")

rows = [smm_pin.DHRow(a=0.0, alpha=math.pi / 2, d=0.3, lower=-2.8, upper=2.8)]
rows += [smm_pin.DHRow(a=0.35, alpha=0.0, lower=-1.7, upper=1.7) for _ in range(3)]
urdf = OUT / "yaw3r.urdf"
urdf.write_text(smm_pin.dh_to_urdf(rows, "yaw3r"))
robot = smm_pin.load_robot(str(urdf), frame="ee")

path = smm_pin.read_tool_path(HERE / "paths" / "yaw3r_line.csv", task="position")
first = smm_pin.PositionTask(robot, path.waypoints[0])
start = smm_pin.project(first, [0.1, -0.7, 0.5, 1.0], tol=1e-12).q  # on the first waypoint

bound = step_bounds(robot, path.n_waypoints, max_step=0.1, times=path.times).uniform
result = plan(robot, path.kind, path.waypoints, start=start, max_step=bound)
local = track(robot, path.kind, path.waypoints, start=start, start_source="fixed", max_step=bound)
result.baseline = local.to_dict()

print(f"{path.n_waypoints} waypoints, at most {bound:.3g} rad per joint per waypoint")
if result.feasible:
    print(f"plan: feasible, joint-path length {result.cost:.3f} rad")
else:
    print(f"plan: infeasible: {result.infeasible_reason}")
if local.finished:
    print(f"local tracker: finished, length {local.length:.3f} rad")
else:
    print(f"local tracker: failed ({local.failure})")

if result.feasible:
    plan_file = plan_to_manifold_set(result, tool_path=path, baseline_q=local.q)
    plan_file.save(OUT / "plan.npz")
    write_plan_html(plan_file, OUT / "plan.html")
    plot_plan(plan_file, OUT / "plan_joints.png")
    print(f"wrote plan.npz, plan.html and plan_joints.png in {OUT}")
