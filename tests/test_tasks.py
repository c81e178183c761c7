import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import smm_pin
from smm_pin import AxisTask, InvalidTarget, NotRedundant, PoseTask, PositionTask, make_task

from helpers import assert_finite, finite_difference_jacobian

TARGETS = {
    "position": [0.3, 0.1, 0.4],
    "pose": [0.3, 0.1, 0.4, 0.1, 0.2, 0.3],
    "axis": [0.3, 0.1, 0.4, 0.0, 0.6, 0.8],
}


@pytest.mark.parametrize("robot_name", ["dh5", "panda", "ur5"])
@pytest.mark.parametrize("kind", ["position", "pose", "axis"])
def test_jacobian_matches_finite_differences(robot_name, kind, rng):
    robot = smm_pin.load_robot(robot_name)
    if robot.nq <= smm_pin.kinematics.tasks.TASK_KINDS[kind].dim:
        with pytest.raises(NotRedundant):
            make_task(robot, kind, TARGETS[kind])
        return
    task = make_task(robot, kind, TARGETS[kind])
    for q in rng.uniform(robot.lower, robot.upper, size=(5, robot.nq)):
        jac = assert_finite(task.jacobian(q), "J")
        num = finite_difference_jacobian(task.residual, q)
        assert np.max(np.abs(jac - num)) <= 1e-7


def test_dimensions(dh5, panda):
    assert PositionTask(dh5, [0.2, 0, 0.3]).redundancy == 2
    assert AxisTask(panda, TARGETS["axis"]).redundancy == 2
    assert PoseTask(panda, TARGETS["pose"]).redundancy == 1


def test_manifold_dimension_at_projected_point(paper_task):
    proj = smm_pin.project(paper_task, np.full(5, 0.3))
    assert proj.converged and proj.error <= 1e-12
    assert paper_task.manifold_dimension(proj.q) == 2


def test_manifold_dimension_at_singularity(dh5):
    # Stretched arm: the reach boundary, where the position Jacobian loses rank.
    task = PositionTask(dh5, [1.0, 0.0, 0.0])
    assert task.rank(np.zeros(5)) == 2
    assert task.manifold_dimension(np.zeros(5)) == 3


def test_axis_error_rejects_reversed_axis(panda):
    q = panda.reference_configuration()
    placement = panda.frame_placement(q)
    z = placement.rotation[:, 2]
    good = AxisTask(panda, [*placement.translation, *z])
    flipped = AxisTask(panda, [*placement.translation, *(-z)])
    assert np.linalg.norm(flipped.residual(q)) < 1e-12  # the residual alone can't tell
    assert good.error(q) < 1e-12
    assert flipped.error(q) == pytest.approx(2.0)


def test_pose_target_forms_agree(panda):
    q = panda.reference_configuration()
    m = panda.frame_placement(q)
    a = PoseTask(panda, m)
    b = PoseTask(panda, m.homogeneous)
    c = PoseTask(panda, a.target_numbers())
    for task in (a, b, c):
        assert task.error(q) < 1e-12


@pytest.mark.parametrize(
    ("target", "match"),
    [
        ([0.2, 0.0], "3 numbers, got 2"),
        ([0.2, float("nan"), 0.3], "finite"),
        ([0.2, float("inf"), 0.3], "finite"),
        ("abc", "expected"),
    ],
)
def test_bad_targets(dh5, target, match):
    with pytest.raises(InvalidTarget, match=match):
        PositionTask(dh5, target)


def test_zero_direction(panda):
    with pytest.raises(InvalidTarget, match="non-zero direction"):
        AxisTask(panda, [0.3, 0, 0.4, 0, 0, 0])


def test_not_redundant_names_robot_and_task(ur5):
    with pytest.raises(NotRedundant, match="'ur5' has 6 joints.*'pose' has dimension 6"):
        PoseTask(ur5, TARGETS["pose"])


def test_round_trip_dict(panda):
    task = AxisTask(panda, TARGETS["axis"], tool_axis="x")
    again = smm_pin.task_from_dict(panda, task.to_dict())
    assert again.to_dict() == task.to_dict()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-np.pi, np.pi), min_size=5, max_size=5))
def test_projection_lands_on_manifold_or_says_not(paper_task, q0):
    proj = smm_pin.project(paper_task, np.array(q0))
    assert np.all(np.isfinite(proj.q))
    if proj.converged:
        assert paper_task.error(proj.q) <= 1e-11
