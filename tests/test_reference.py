"""The independent references themselves: conventions, residuals, and agreement with each other."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from reference import (
    ARM4_URDF,
    brute_force_reference,
    dh5_axis_reference,
    panda_pose_reference,
    random_reachable,
)

import smm_pin
from smm_pin.components.neighbors import WrappedKDTree

frankik = pytest.importorskip("frankik")


def test_frankik_fk_is_the_panda_hand_tcp(panda):
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(panda.lower, panda.upper)
        t = np.asarray(frankik.fk(q))
        assert np.abs(t - panda.frame_placement(q).homogeneous).max() < 1e-9


@pytest.mark.parametrize("seed", [0, 5])
def test_panda_pose_reference_is_on_the_manifold_and_holds_the_generator(panda, seed):
    q = random_reachable(panda, seed)
    target = panda.frame_placement(q)
    ref = panda_pose_reference(panda, target)
    assert ref.valid, ref.note
    assert ref.count >= 1 and sum(ref.sizes) == ref.points.shape[0]
    assert panda.within_limits(ref.points).all()
    for p in ref.points[:: max(1, ref.points.shape[0] // 200)]:
        assert np.linalg.norm(pin.log6(target.inverse() * panda.frame_placement(p)).vector) < 1e-9
    # the configuration that made the target is on a reference arc (q7 step ~1e-3 rad)
    d, _ = WrappedKDTree(ref.points, panda.periodic).query(q[None])
    assert d[0] < 0.02


def test_brute_force_agrees_with_frankik_on_a_pose(panda):
    q = random_reachable(panda, 0)
    target = panda.frame_placement(q)
    closed = panda_pose_reference(panda, target)
    brute = brute_force_reference(smm_pin.PoseTask(panda, target), samples=4000, radius=0.3)
    assert closed.valid and brute.valid
    assert brute.count == closed.count == 4
    # one-to-one: each brute-force component sits on exactly one closed-form component
    _, nn = WrappedKDTree(closed.points, panda.periodic).query(brute.points)
    pairs = set(zip(brute.labels.tolist(), closed.labels[nn].tolist(), strict=True))
    assert len(pairs) == 4


def test_dh5_axis_reference_has_the_singular_circle():
    ref = dh5_axis_reference()
    assert ref.valid, ref.note
    assert ref.count == 2
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, [0.0, 0.0, 0.5])
    circle = ref.points[ref.labels == 1]
    assert np.abs(task.errors(circle)).max() < 1e-12
    j = task.residual_and_jacobian(circle[0])[1]
    assert np.linalg.matrix_rank(j, tol=1e-9) == 2


def test_arm4_brute_force_is_stable_in_radius():
    arm = smm_pin.Robot.from_urdf_string(ARM4_URDF, frame="tool")
    task = smm_pin.PositionTask(arm, arm.frame_position(random_reachable(arm, 0)))
    a = brute_force_reference(task, samples=4000, radius=0.3)
    b = brute_force_reference(task, samples=4000, radius=0.2, seed=1)
    assert a.valid and b.valid
    assert a.count == b.count >= 1
