"""Batched FK / frame Jacobians / task residuals / Newton against Pinocchio and the scalar code."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import smm_pin
from smm_pin.exceptions import InvalidParameter
from smm_pin.kinematics.batch import BatchKinematics
from smm_pin.kinematics.batch_task import BatchTask, batch_log3, batch_task, newton_project
from smm_pin.kinematics.newton import project

from helpers import assert_finite, finite_difference_jacobian

# A tree with a prismatic joint, a revolute joint about an unaligned axis, fixed joints
# with rotated origins, a side branch, and a tool frame behind a fixed joint.
TREE_URDF = """
<robot name="tree">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="side"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.1 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.2 0" rpy="0.5 0 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="fixed1" type="fixed"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.05 0.05 0.1" rpy="0 0.7 -0.4"/></joint>
  <joint name="j3" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jside" type="continuous"><parent link="l1"/><child link="side"/>
    <origin xyz="0 0 0.4"/><axis xyz="1 0 0"/></joint>
  <joint name="j4" type="revolute"><parent link="l4"/><child link="tool"/>
    <origin xyz="0 0.25 0.1" rpy="0.3 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def tree():
    return smm_pin.Robot.from_urdf_string(TREE_URDF, frame="tool")


def _check_against_pinocchio(robot, frame, q):
    bk = BatchKinematics(robot, frame)
    rot, pos, jac = bk.frame_jacobian(q)
    rot2, pos2 = bk.placements(q)
    assert rot.shape == (q.shape[0], 3, 3) and jac.shape == (q.shape[0], 6, robot.nq)
    assert_finite(jac, "batched Jacobian")
    for i, qi in enumerate(q):
        placement, j_ref = robot.frame_jacobian(qi, frame)
        assert np.abs(rot[i] - placement.rotation).max() <= 1e-12
        assert np.abs(pos[i] - placement.translation).max() <= 1e-12
        assert np.abs(jac[i] - j_ref).max() <= 1e-12
    assert np.abs(rot2 - rot).max() <= 1e-15 and np.abs(pos2 - pos).max() <= 1e-15


@pytest.mark.parametrize("name", ["dh5", "panda", "ur5"])
def test_fk_and_jacobian_match_pinocchio(name, request, rng):
    robot = request.getfixturevalue(name)
    _check_against_pinocchio(robot, None, robot.random_configurations(40, rng))


def test_tree_prismatic_unaligned_fixed_match_pinocchio(tree, rng):
    assert "prismatic" in tree.joint_kinds
    q = tree.random_configurations(40, rng)
    _check_against_pinocchio(tree, "tool", q)
    _check_against_pinocchio(tree, "side", q)  # a frame on the side branch
    bk = BatchKinematics(tree, "side")
    assert sorted(bk.support.tolist()) == [tree.joint_names.index(j) for j in ("j1", "jside")]


def test_frame_on_the_universe(dh5, rng):
    rot, pos, jac = BatchKinematics(dh5, "base_link").frame_jacobian(
        dh5.random_configurations(3, rng)
    )
    assert np.allclose(rot, np.eye(3)) and np.allclose(pos, 0) and not jac.any()


def test_bad_block_shape(dh5):
    with pytest.raises(InvalidParameter):
        BatchKinematics(dh5).placements(np.zeros(5))


def _tasks(panda, dh5):
    return [
        smm_pin.PositionTask(dh5, [0.2, 0.0, 0.3]),
        smm_pin.PositionTask(panda, [0.4, 0.1, 0.5]),
        smm_pin.PoseTask(panda, [0.4, 0.1, 0.5, 3.0, 0.2, -0.4]),
        smm_pin.AxisTask(panda, [0.4, 0.1, 0.5, 0.0, 0.3, -1.0]),
        smm_pin.AxisTask(panda, [0.4, 0.1, 0.5, 1.0, 0.0, 0.0], tool_axis="x"),
    ]


def test_task_residual_jacobian_error_match_scalar(panda, dh5, rng):
    for task in _tasks(panda, dh5):
        bt = batch_task(task)
        q = task.robot.random_configurations(25, rng)
        f, jac = bt.residual_and_jacobian(q)
        assert np.abs(bt.residual(q) - f).max() <= 1e-15
        err = bt.errors(q)
        for i, qi in enumerate(q):
            f1, j1 = task.residual_and_jacobian(qi)
            assert np.abs(f[i] - f1).max() <= 1e-12, task
            assert np.abs(jac[i] - j1).max() <= 1e-10, task
            assert abs(err[i] - task.error(qi)) <= 1e-12, task


def test_task_jacobian_finite_differences(panda, dh5, rng):
    for task in _tasks(panda, dh5):
        bt = batch_task(task)
        q = task.robot.random_configurations(1, rng)
        fd = finite_difference_jacobian(lambda x, bt=bt: bt.residual(x[None])[0], q[0])
        assert np.abs(bt.residual_and_jacobian(q)[1][0] - fd).max() <= 1e-6


def test_axis_errors_reject_reversed_axis(panda):
    q = panda.reference_configuration()
    placement = panda.frame_placement(q)
    target = np.concatenate([placement.translation, -placement.rotation[:, 2]])
    task = smm_pin.AxisTask(panda, target)
    assert np.abs(BatchTask(task).residual(q[None])).max() <= 1e-12  # f vanishes …
    assert BatchTask(task).errors(q[None])[0] == pytest.approx(2.0)  # … the error does not


def test_log3_matches_pinocchio_including_near_pi_and_zero(rng):
    rots = [np.eye(3), pin.exp3(np.array([1e-7, -2e-7, 3e-8]))]
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        for angle in (rng.uniform(0, np.pi), np.pi - 1e-3, np.pi - 1e-6, np.pi):
            rots.append(pin.exp3(angle * axis))
    w = batch_log3(np.array(rots))
    for rot, wi in zip(rots, w, strict=True):
        # compare as rotations: at θ = π, w and −w are the same rotation
        assert np.abs(pin.exp3(wi) - rot).max() <= 1e-9
        ref = pin.log3(rot)
        if np.linalg.norm(ref) < np.pi - 1e-2:
            assert np.abs(wi - ref).max() <= 1e-12


def test_newton_project_matches_scalar_and_converges(paper_task, rng):
    bt = BatchTask(paper_task)
    q0 = paper_task.robot.random_configurations(60, rng)
    pr = newton_project(bt, q0, max_step=0.5, max_iter=50)
    assert pr.converged.mean() > 0.9
    assert pr.q.shape == q0.shape and pr.iterations.shape == (60,)
    assert np.all(bt.errors(pr.q[pr.converged]) <= 1e-11)
    assert np.all(pr.q >= -np.pi) and np.all(pr.q < np.pi)
    for i in range(10):
        ref = project(paper_task, q0[i], max_step=0.5, max_iter=50)
        if ref.converged and pr.converged[i]:
            assert paper_task.robot.distance(ref.q, pr.q[i]) <= 1e-8


def test_newton_fixed_coordinates_and_budgets(paper_task, panda, rng):
    bt = BatchTask(paper_task)
    q0 = paper_task.robot.random_configurations(50, rng)
    fixed = np.arange(50) % 5
    pr = newton_project(bt, q0, max_step=0.3, max_iter=60, fixed=fixed)
    ok = pr.converged
    assert ok.sum() > 20
    rows = np.arange(50)[ok]
    assert np.abs(smm_pin.wrap_to_pi(pr.q[rows, fixed[ok]] - q0[rows, fixed[ok]])).max() <= 1e-12
    mask = np.zeros((50, 5), dtype=bool)
    mask[:, 3] = mask[:, 4] = True
    pr2 = newton_project(bt, q0, max_iter=60, max_step=0.3, fixed=mask)
    moved = smm_pin.wrap_to_pi(pr2.q[pr2.converged][:, 3:] - q0[pr2.converged][:, 3:])
    assert pr2.converged.any() and np.abs(moved).max() <= 1e-12
    near = newton_project(bt, q0, max_distance=0.05)
    assert np.all(near.distance[near.converged] <= 0.05 + 1e-12)
    assert not near.converged.all()
    # clipping keeps bounded joints inside the limits
    axis = smm_pin.AxisTask(panda, [0.4, 0.1, 0.5, 0.0, 0.0, -1.0])
    pa = newton_project(BatchTask(axis), panda.random_configurations(40, rng), max_step=0.5)
    assert panda.within_limits(pa.q, tol=0.0).all()
    with pytest.raises(InvalidParameter):
        newton_project(bt, q0, tol=0.0)
    with pytest.raises(InvalidParameter):
        newton_project(bt, q0[:, :3])
