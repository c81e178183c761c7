import numpy as np
import pytest

import smm_pin
from smm_pin import FrameNotFound, MalformedUrdf, RobotFileNotFound, UnknownRobot, load_robot

TWO_LINK = """<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/>
  <joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


def test_dh5_is_five_periodic_joints(dh5):
    assert dh5.nq == 5
    assert dh5.default_frame == "ee"
    assert dh5.periodic.all()
    assert dh5.joint_names == [f"joint{i}" for i in range(1, 6)]


def test_panda_fingers_locked(panda):
    assert panda.nq == 7
    assert panda.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert not panda.periodic.any()


def test_lock_nothing_keeps_fingers():
    # the z1's gripper joint does not move its tool frame: unlocked, it is kept, but a task
    # on the tool names it rather than count it as one more free direction of every manifold
    z1 = load_robot("z1", locked_joints=[])
    assert z1.nq == 7
    target = z1.frame_position(z1.reference_configuration())
    with pytest.raises(smm_pin.InvalidParameter, match=r"move 'gripperStator'.*jointGripper"):
        smm_pin.PositionTask(z1, target)
    smm_pin.PositionTask(z1, target, frame="gripperMover")  # every joint moves the jaw
    # the Panda's second finger mimics the first (<mimic>), which smm_pin does not model:
    # unlocked, it would be a ninth independent joint of a robot that does not exist
    with pytest.raises(MalformedUrdf, match="'panda_finger_joint2' mimics"):
        load_robot("panda", locked_joints=[])


def test_ur5_full_turn_joints_are_periodic(ur5):
    assert ur5.periodic.all()
    assert np.allclose(ur5.lower, -np.pi) and np.allclose(ur5.upper, np.pi)


@pytest.mark.parametrize("name", ["xarm7", "kinova", "z1", "ur10", "so101"])
def test_known_robots_load(name):
    robot = load_robot(name)
    q = robot.reference_configuration()
    assert np.all(np.isfinite(robot.frame_position(q)))
    assert robot.nq == robot.model.nv


def test_continuous_joint_becomes_one_angle():
    robot = smm_pin.Robot.from_urdf_string(TWO_LINK)
    assert robot.nq == 2
    assert robot.continuous.tolist() == [True, False]
    assert robot.periodic.tolist() == [True, False]
    assert np.allclose(robot.frame_position([np.pi / 2, 0.0], "l2"), [0.0, 1.0, 0.0], atol=1e-12)


def test_urdf_path_loads(tmp_path):
    path = tmp_path / "two.urdf"
    path.write_text(TWO_LINK)
    robot = load_robot(str(path))
    assert robot.name == "two" and robot.default_frame == "l2"


def test_wrap_and_distance(dh5):
    a = np.array([np.pi - 0.1, 0, 0, 0, 0])
    b = np.array([-np.pi + 0.1, 0, 0, 0, 0])
    assert dh5.distance(a, b) == pytest.approx(0.2)
    assert np.all(dh5.wrap(a + 2 * np.pi) < np.pi)


def test_within_limits(panda):
    q = panda.reference_configuration()
    assert panda.within_limits(q)
    q[3] = 0.5  # panda_joint4 upper limit is −0.0698
    assert not panda.within_limits(q)


def test_unknown_robot_lists_known():
    with pytest.raises(UnknownRobot, match="pandaa.*did you mean panda.*known robots: dh5"):
        load_robot("pandaa")


def test_missing_file():
    with pytest.raises(RobotFileNotFound, match="nope.urdf"):
        load_robot("/tmp/nope.urdf")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(MalformedUrdf, match="not well-formed"):
        load_robot(str(bad))
    with pytest.raises(MalformedUrdf, match="expected <robot>"):
        smm_pin.Robot.from_urdf_string("<html/>")


def test_unknown_frame_suggests(dh5):
    with pytest.raises(FrameNotFound, match="close matches: ee"):
        dh5.frame_id("eee")


def test_errors_are_builtin_refinements():
    assert issubclass(UnknownRobot, ValueError)
    assert issubclass(RobotFileNotFound, FileNotFoundError)
    assert issubclass(FrameNotFound, KeyError)
