"""Reproduce the paper's Table 2 on this machine: every method at p = [0.2, 0, 0.3] m.

Runs the sweep (N = 300), the cellular automaton, the atlas (paper parameters,
random seeds only) and the hybrid on the dh5 arm, matches their components and
prints the table beside the paper's figures. ``smm compare --repeat 5 --full``
does the same from the command line, with medians and the N = 6000 sweep.

    python examples/01_reproduce_table2.py
"""

import smm_pin
from smm_pin.compare import compare_methods

robot = smm_pin.load_robot("dh5")
task = smm_pin.PositionTask(robot, [0.2, 0.0, 0.3])
comparison = compare_methods(task, repeat=1, ca_cell=0.1, progress=print)
print(comparison.table())
print("methods agree:", comparison.agree)
for line in comparison.disagreements:
    print("  disagreement:", line)
