"""Continuation on generic URDF robots: 2-D atlases, closed curves, arcs at joint limits."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

import smm_pin
from smm_pin.atlas import all_components, build_atlas
from smm_pin.atlas.cuts import DEFAULT_ALPHA_MIN
from smm_pin.bench.atlas import PANDA_READY, panda_axis_task

from helpers import assert_finite

#: A configuration of the xarm7 whose pose self-motion is a closed loop inside the limits.
XARM7_Q = np.array([0.684, -0.132, -0.315, 2.382, -0.723, 0.763, -0.902])
UR5_Q = np.array([0.3, -1.2, 1.5, -1.8, -1.57, 0.4])
SIGMA = 0.3


def pose_task(robot, q):
    m = robot.frame_placement(q)
    return smm_pin.PoseTask(robot, np.concatenate([m.translation, pin.rpy.matrixToRpy(m.rotation)]))


def check_curve(res, task, *, closed: bool, sigma: float = SIGMA):
    robot = task.robot
    q = assert_finite(res.q, "curve points")
    assert res.info["dimension"] == 1
    assert task.errors(q).max() <= 1e-10
    assert np.all(robot.within_limits(q, tol=0.0))
    step = robot.distance(q[1:], q[:-1])
    # steps: at most σ, at least about the step floor α_min σ (a projected step may be shorter)
    assert step.max() <= sigma * (1 + 1e-9) and step.min() > 0.5 * DEFAULT_ALPHA_MIN * sigma
    assert list(res.arrays["curve_closed"]) == [closed]
    e = res.arrays["chart_edges"]
    assert len(e) == len(q) - (0 if closed else 1)
    if closed:
        assert robot.distance(q[0], q[-1]) <= sigma * (1 + 1e-9)
        assert res.info["closed_curves"] == 1
    else:
        assert res.arrays["chart_boundary"][[0, -1]].all()
    # tangents: unit, in the null space, consistently oriented along the curve
    t = res.arrays["chart_bases"][:, :, 0]
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-12)
    for k in range(0, len(q), 7):
        assert np.abs(task.jacobian(q[k]) @ t[k]).max() < 1e-9
    assert np.all(np.einsum("kn,kn->k", t[1:], t[:-1]) > 0)


@pytest.fixture(scope="module")
def panda_axis():
    task = panda_axis_task()
    return task, build_atlas(task, np.array(PANDA_READY), sigma=0.5, epsilon=0.15)


def test_panda_axis_task_is_a_2d_manifold(panda_axis):
    task, res = panda_axis
    robot = task.robot
    assert robot.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert robot.nq == 7 and task.redundancy == 2
    a = res.arrays
    k = res.info["charts"]
    assert k > 50 and res.info["dimension"] == 2 and res.info["complete"]
    assert a["chart_bases"].shape == (k, 7, 2)
    assert_finite(a["chart_vertices"], "domains")
    assert task.errors(res.q).max() <= 1e-10
    assert np.all(robot.within_limits(res.q, tol=0.0))
    # joint limits are a boundary: some charts were cut there
    assert res.info["boundary_charts"] > 0 and res.info["limit_failures"] > 0
    for c in range(0, k, 11):
        assert np.abs(task.jacobian(res.q[c]) @ a["chart_bases"][c]).max() < 1e-9


def test_panda_axis_all_components_are_disjoint():
    task = panda_axis_task()
    res = all_components(task, sigma=0.6, epsilon=0.2, starts=40)
    assert res.n_components >= 1
    assert res.max_residual <= 1e-10
    robot = task.robot
    for a in res.labels:
        for b in res.labels:
            if a < b:
                d = smm_pin.components.neighbors.coverage_distance(
                    res.component_points(a), res.component_points(b), robot.periodic
                )
                assert d.min() > 2 * 0.6


def test_panda_pose_curve_ends_at_joint_limits(panda):
    q = np.array(PANDA_READY)
    task = pose_task(panda, q)
    res = build_atlas(task, q)
    check_curve(res, task, closed=False)
    # the ends are at a joint limit (within one step)
    ends = res.q[[0, -1]]
    gap = np.minimum(ends - panda.lower, panda.upper - ends)
    assert np.all(gap.min(axis=1) < SIGMA)


def test_panda_pose_curve_closes_without_limits(panda):
    """With the arm joints unlimited (continuous), the same self-motion is a closed loop."""
    urdf = re.sub(
        r'(<joint name="panda_joint[1-7]" type=)"revolute"', r'\1"continuous"', panda.urdf
    )
    free = smm_pin.Robot.from_urdf_string(
        urdf, frame="panda_hand_tcp", locked_joints=panda.locked_joints
    )
    assert free.periodic.all()
    q = np.array(PANDA_READY)
    task = pose_task(free, q)
    check_curve(build_atlas(task, q), task, closed=True)


def test_xarm7_pose_closed_curve():
    xarm = smm_pin.load_robot("xarm7")
    task = pose_task(xarm, XARM7_Q)
    check_curve(build_atlas(task, XARM7_Q), task, closed=True)


def test_ur5_axis_closed_curve(ur5):
    m = ur5.frame_placement(UR5_Q)
    task = smm_pin.AxisTask(ur5, np.concatenate([m.translation, m.rotation[:, 2]]))
    res = build_atlas(task, UR5_Q)
    check_curve(res, task, closed=True)
    # the self-motion of an axis task spins the tool about its axis: once round, 2π
    assert res.points == pytest.approx(2 * np.pi / SIGMA, abs=1.5)


def test_curve_all_components_skips_covered_seeds(ur5):
    m = ur5.frame_placement(UR5_Q)
    task = smm_pin.AxisTask(ur5, np.concatenate([m.translation, m.rotation[:, 2]]))
    res = all_components(task)  # seeded by the CA (no sweep plugin for the ur5)
    assert res.info["finder"] == "ca" and res.info["disagreements"] == []
    assert res.n_components == res.info["finder_components"] >= 2  # IK branches, closed loops
    assert res.info["closed_curves"] == res.n_components
    assert res.max_residual <= 1e-10
    # random starts: each start on a traced curve is a hit, not a new curve
    rnd = all_components(task, seeding="random", starts=30)
    assert rnd.info["seeds_grown"] == rnd.n_components <= res.n_components
    assert sum(rnd.info["component_hits"]) == rnd.info["samples"] > rnd.n_components
    assert rnd.max_residual <= 1e-10


def test_r3_atlas_with_general_polytopes(ur5):
    task = smm_pin.PositionTask(ur5, ur5.frame_position(UR5_Q))
    assert task.redundancy == 3
    res = build_atlas(task, UR5_Q, sigma=1.0, epsilon=0.35, max_charts=400)
    k = res.info["charts"]
    assert k > 10
    assert res.arrays["chart_bases"].shape == (k, 6, 3)
    assert task.errors(res.q).max() <= 1e-10
    off = res.arrays["chart_vertex_offsets"]
    assert np.all(np.diff(off) >= 4)  # 3-D polytopes


def test_limit_floor_still_covers_the_limit_faces():
    """Charts toward a limit stop at the limit floor: the limits stay within σ of a chart."""
    from smm_pin.ca import cellular_automata

    task = panda_axis_task()
    robot = task.robot
    res = all_components(task)
    assert res.info["complete"] and res.info["cuts_at_limit"] > 0
    # an independent finder's points on the joint-limit faces (another cell, another seed)
    ca = cellular_automata(task, cell=0.15, seeds=1024, seed=1)
    bounded = ~robot.periodic
    gap = np.minimum(ca.q - robot.lower, robot.upper - ca.q)[:, bounded].min(axis=1)
    on_limit = ca.q[gap <= 1e-9]
    assert on_limit.shape[0] > 10
    d = smm_pin.components.neighbors.coverage_distance(on_limit, res.q, robot.periodic)
    assert d.max() <= 0.3  # σ
