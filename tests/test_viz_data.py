"""Small manifold sets for the path / animation / plot tests (built once, cached).

- ``dh5_set()``: the dh5 arm at the paper target, points from Newton projections
  of seeded random starts, components labelled by a 0.5 rad neighbour graph.
- ``panda_curve()``: a 1-D self-motion curve of the Panda with a pose task,
  traced by a small tangent-step continuation.

The tests in this module check the data themselves.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import smm_pin
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.kinematics.newton import project
from smm_pin.manifold import ManifoldSet

PAPER_TARGET = (0.2, 0.0, 0.3)


@functools.cache
def dh5_set(starts: int = 2500, seed: int = 7) -> ManifoldSet:
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, PAPER_TARGET)
    rng = np.random.default_rng(seed)
    pts = []
    for q0 in robot.random_configurations(starts, rng):
        p = project(task, q0, max_step=0.5)
        if p.converged:
            pts.append(p.q)
    q = np.array(pts)
    pairs = WrappedKDTree(q, robot.periodic).query_pairs(0.5)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(q),) * 2)
    _, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels)
    big = np.flatnonzero(sizes >= 20)
    relabel = np.full(len(sizes), -1)
    relabel[big[np.argsort(-sizes[big], kind="stable")]] = np.arange(len(big))
    return ManifoldSet(
        q=q,
        component=relabel[labels],
        method="projection-test",
        robot="dh5",
        task=task.to_dict(),
        joint_names=list(robot.joint_names),
        max_residual=float(task.errors(q).max()),
    )


def trace_curve(task, q0, h=0.05, max_steps=2000) -> np.ndarray:
    """Points of the 1-D manifold through q0, stepping along the Jacobian's null space."""
    robot = task.robot
    out = [np.asarray(q0, dtype=float)]
    for sign in (1.0, -1.0):
        q, prev, line = out[0].copy(), None, []
        for _ in range(max_steps):
            t = np.linalg.svd(task.jacobian(q))[2][-1]
            t = sign * t if prev is None else (t if t @ prev >= 0 else -t)
            p = project(task, q + h * t, max_distance=2 * h)
            if not p.converged or not robot.within_limits(p.q):
                break
            q, prev = p.q, t
            line.append(q)
            if len(line) > 10 and robot.distance(q, out[0]) < 0.7 * h:
                break  # closed curve
        out = line[::-1] + out if sign < 0 else out + line
    return np.array(out)


@functools.cache
def panda_curve() -> ManifoldSet:
    robot = smm_pin.load_robot("panda")
    q0 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8])
    m = robot.frame_placement(q0)
    task = smm_pin.PoseTask(robot, np.r_[m.translation, pin.rpy.matrixToRpy(m.rotation)])
    q = trace_curve(task, q0)
    return ManifoldSet(
        q=q,
        component=np.zeros(len(q), dtype=np.int64),
        method="curve-test",
        robot="panda",
        task=task.to_dict(),
        joint_names=list(robot.joint_names),
        locked_joints=list(robot.locked_joints),
        max_residual=float(task.errors(q).max()),
    )


@functools.cache
def panda_page() -> tuple[ManifoldSet, str]:
    """A path on the Panda curve and its standalone page (meshes embedded)."""
    from smm_pin.motion.path import self_motion_path
    from smm_pin.viz.html import animation_html

    path = self_motion_path(panda_curve(), step=0.1)
    return path, animation_html(path)


def test_dh5_set_is_on_the_manifold_with_two_large_components():
    ms = dh5_set()
    task = ms.load_task()
    assert task.errors(ms.q).max() <= 1e-10
    assert ms.n_components >= 2 and min(ms.component_sizes[:2]) >= 200


def test_panda_curve_is_a_one_dimensional_pose_manifold():
    ms = panda_curve()
    task = ms.load_task()
    assert task.kind == "pose" and task.redundancy == 1
    assert ms.points > 50 and task.errors(ms.q).max() <= 1e-10
    robot = task.robot
    assert np.all(robot.within_limits(ms.q))
    gaps = robot.distance(ms.q[1:], ms.q[:-1])
    assert gaps.max() < 0.2  # ordered along the curve
