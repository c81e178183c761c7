"""Animate a self-motion: the arm moves along a manifold while the tool stays still.

Computes the dh5 manifolds at the paper's target, takes a closed loop on the
largest one (every frame re-projected onto the manifold, consecutive frames at
most 0.05 rad apart) and writes a standalone HTML page that plays it in any
browser, with no server. ``smm animate loop.npz --serve`` shows it live on
http://127.0.0.1 instead.

    python examples/04_animate_self_motion.py ~/smm-examples   # then open its self_motion.html
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import smm_pin
from smm_pin.motion.path import self_motion_path
from smm_pin.sweep import sweep
from smm_pin.viz.html import write_animation_html

# Output: the folder given as the first argument (created if missing; only the files named
# here are written in it), else a fresh temporary folder that is removed when the script ends.
_tmp = tempfile.TemporaryDirectory(prefix="smm-example-")
OUT = Path(sys.argv[1] if len(sys.argv) > 1 else _tmp.name)
OUT.mkdir(parents=True, exist_ok=True)
if len(sys.argv) < 2:
    print(f"no output folder given: writing to {OUT}, removed at exit")

task = smm_pin.PositionTask(smm_pin.load_robot("dh5"), [0.2, 0.0, 0.3])
manifolds = sweep(task, n=300)
loop = self_motion_path(manifolds)  # largest component, a closed loop
errors = task.errors(loop.q)
steps = task.robot.distance(loop.q[1:], loop.q[:-1])
print(f"{loop.points} frames, tool error ≤ {errors.max():.1e} m, step ≤ {steps.max():.3f} rad")
loop.save(OUT / "self_motion.npz")
write_animation_html(loop, OUT / "self_motion.html", ghosts=3)
print(
    f"wrote self_motion.html in {OUT}; joint ranges over the loop [rad]:",
    np.round(np.ptp(np.unwrap(loop.q, axis=0), axis=0), 2).tolist(),
)
