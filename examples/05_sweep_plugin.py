"""Write a sweep plugin for your own arm: the closed form of a planar 4R arm.

The analytic sweep needs each arm's closed-form inverse kinematics. A plugin
says which joints are swept, how many branches a grid cell has and where
branches meet (folds), and implements ``forward`` and ``solve``; the driver
does the grid, chunking, joint limits and clustering. The plugin recognises its
robot by kinematics, so any URDF of the same arm uses it.

Here: four links of 0.3 m in a plane, q3 and q4 swept, the first two joints
solved as a 2R arm (two elbow branches that meet where the radicand vanishes).

    python examples/05_sweep_plugin.py
"""

import numpy as np

import smm_pin
from smm_pin.sweep import Solutions, SweepPlugin, find_plugin, register_plugin, sweep

LINK = 0.3  # [m]


class Planar4R(SweepPlugin):
    """Planar 4R arm, equal links: q1, q2 in closed form for swept (q3, q4)."""

    name = "planar4r"
    description = "planar 4R arm, links 0.3 m (example)"
    n_joints = 4
    swept = (2, 3)
    n_branches = 2
    folds = (((0, 1),),)  # margin 0: elbow-up and elbow-down meet

    def forward(self, q):
        """Tool position (P, 3) of configurations (P, 4)."""
        ang = np.cumsum(np.atleast_2d(q), axis=1)
        return LINK * np.stack(
            [np.cos(ang).sum(1), np.sin(ang).sum(1), np.zeros(ang.shape[0])], axis=1
        )

    def solve(self, target, params):
        """Both branches at swept values ``params`` (P, 2) for ``target`` (3,)."""
        q3, q4 = np.atleast_2d(params).T
        v = LINK * (1 + np.exp(1j * q3) + np.exp(1j * (q3 + q4)))  # links 2..4 seen from joint 2
        reach, gamma = np.abs(v), np.angle(v)
        p = complex(target[0], target[1])
        cos_elbow = (abs(p) ** 2 - LINK**2 - reach**2) / (2 * LINK * reach)
        margin = 1.0 - cos_elbow**2  # ≥ 0 where a solution exists
        sin_elbow = np.sqrt(np.clip(margin, 0.0, None))
        q = np.empty((q3.size, 2, 4))
        for branch, sign in enumerate((1.0, -1.0)):
            elbow = np.arctan2(sign * sin_elbow, cos_elbow)
            q1 = np.angle(p) - np.arctan2(reach * np.sin(elbow), LINK + reach * np.cos(elbow))
            q[:, branch] = np.stack([q1, elbow - gamma, q3, q4], axis=1)
        valid = np.repeat(((margin >= 0) & (abs(target[2]) < 1e-12))[:, None], 2, axis=1)
        return Solutions(smm_pin.wrap_to_pi(q), valid, margin[:, None])


register_plugin(Planar4R())
rows = [smm_pin.DHRow(a=LINK, alpha=0.0) for _ in range(4)]
robot = smm_pin.Robot.from_urdf_string(smm_pin.dh_to_urdf(rows, "planar4"), frame="ee")
print("plugin for this robot:", find_plugin(robot).name)
task = smm_pin.PositionTask(robot, [0.5, 0.3, 0.0])
result = sweep(task, n=200)
print(
    f"{result.points} points, {result.n_components} component(s), "
    f"max residual {result.max_residual:.1e} m"
)
