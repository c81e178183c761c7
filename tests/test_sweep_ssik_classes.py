"""The ssik sweep of every 7-DOF class ssik solves, against brute-force projection.

Four arm families, each written here as a URDF from ssik's own kinematics (the FK
equality is checked): xArm7 (``seven_r.spherical_shoulder_polished``), Gen3
(``seven_r.srs_polished``), Rizon 4 (``jointlock.seven_r``) and iiwa 14
(``seven_r.srs``, charts). Targets are FK of seeded random in-limit
configurations. The reference is :func:`reference.brute_force_reference`
(Pinocchio-only projection of a stratified sample, flooded, joined at 0.25 rad):
the same count, each reference component on one sweep component and back, every
sweep point on the task.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference import brute_force_reference, random_reachable

import smm_pin
from smm_pin.cli.main import main
from smm_pin.components.neighbors import WrappedKDTree, coverage_distance
from smm_pin.exceptions import InvalidParameter
from smm_pin.sweep import find_plugin, sweep
from smm_pin.sweep.ssik.bound import BoundSweep
from smm_pin.sweep.ssik.plugin import SsikPlugin
from smm_pin.sweep.ssik.seeded import SEEDED_CLASSES
from smm_pin.sweep.ssik.urdf import ssik_arm_urdf

pytest.importorskip("ssik")

#: The four families and ssik's class of each.
ARMS = {
    "xarm7_ik": "seven_r.spherical_shoulder_polished",
    "gen3_ik": "seven_r.srs_polished",
    "rizon4_ik": "jointlock.seven_r",
    "iiwa14_ik": "seven_r.srs",
}
#: Sweep resolution of the traced classes: trace step 2π/63 ≈ 0.1 rad.
N = 64
#: ... and of the chart class (joints move at most a grid step of the swivel: 0.042 rad).
N_CHARTS = 150
TOL = 1e-9


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    """name -> (robot loaded from the written URDF, ssik's Manipulator)."""
    out = {}
    folder = tmp_path_factory.mktemp("ssik_arms")
    for name in ARMS:
        urdf, manipulator = ssik_arm_urdf(name)
        path = folder / f"{name}.urdf"
        path.write_text(urdf)
        out[name] = (smm_pin.load_robot(str(path), frame="tool"), manipulator)
    return out


def pose_task(robot, seed: int) -> smm_pin.PoseTask:
    return smm_pin.PoseTask(robot, robot.frame_placement(random_reachable(robot, seed)))


@pytest.mark.parametrize("name", list(ARMS))
def test_written_urdf_has_ssiks_kinematics(arms, name):
    robot, manipulator = arms[name]
    assert manipulator.solver_name == ARMS[name]
    for q in np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(6, 7)):
        assert np.abs(robot.frame_placement(q).homogeneous - manipulator.fk(q)).max() < 1e-12


@pytest.mark.parametrize("name", list(ARMS))
def test_each_class_gets_its_sweep(arms, name):
    robot, _ = arms[name]
    assert find_plugin(robot).name == "ssik"
    bound = SsikPlugin().bind(pose_task(robot, 0))
    assert bound.arm.solver == ARMS[name]
    expected = SEEDED_CLASSES.get(ARMS[name], BoundSweep)
    assert type(bound) is expected


#: xArm7 seed 3: seeds crowd near a singular point (0.0015 rad apart) and an earlier chord
#: test, which let a track end at a seed just behind its start, split 4 components into 6.
@pytest.mark.parametrize(
    ("name", "seed"), [(n, 1) for n in ARMS] + [("rizon4_ik", 2), ("xarm7_ik", 3)]
)
def test_pose_sweep_matches_brute_force(arms, name, seed):
    robot, _ = arms[name]
    task = pose_task(robot, seed)
    result = sweep(task, n=N if ARMS[name] in SEEDED_CLASSES else N_CHARTS)
    assert result.points > 0
    assert task.errors(result.q).max() <= TOL
    assert robot.within_limits(result.q, tol=1e-12).all()
    ref = brute_force_reference(task, samples=4000, radius=0.25)
    assert ref.count > 0, ref.note
    assert result.n_components == ref.count, (sorted(result.component_sizes), sorted(ref.sizes))
    # one to one: each reference component's points lie nearest one sweep component
    _, nearest = WrappedKDTree(result.q, robot.periodic).query(ref.points)
    pairs = {(int(a), int(b)) for a, b in zip(ref.labels, result.component[nearest], strict=True)}
    assert len(pairs) == ref.count == len({b for _, b in pairs})
    # the sweep covers the reference within half its step and lies on it
    assert coverage_distance(ref.points, result.q, robot.periodic).max() <= 0.06
    if ARMS[name] in SEEDED_CLASSES:  # traced from ssik's seeds: no complete finder
        assert "warnings" not in result.info, result.info["warnings"]
        assert result.info["complete"] is False
        assert "seed" in result.info["incomplete_reason"]
    else:
        assert result.info["complete"] is True


@pytest.mark.slow
def test_spin_free_axis_sweep_matches_brute_force(arms):
    """xArm7, tool z along joint 7's axis: the loops of the spin-0 pose (joint 7 free) ×
    joint 7's range; 4 components, as brute force (at this pose an earlier layout, which
    walked the arcs by direction, split two of them)."""
    robot, _ = arms["xarm7_ik"]
    frame = robot.frame_placement(random_reachable(robot, 3))
    task = smm_pin.AxisTask(robot, [*frame.translation, *frame.rotation[:, 2]])
    result = sweep(task, n=32)
    assert task.errors(result.q).max() <= TOL
    assert robot.within_limits(result.q, tol=1e-12).all()
    ref = brute_force_reference(task, samples=1500, radius=0.4)
    assert ref.valid, ref.note
    assert result.n_components == ref.count == 4
    assert result.info["complete"] is False


def test_axis_task_not_about_the_last_joint_is_refused(arms):
    robot, _ = arms["xarm7_ik"]
    frame = robot.frame_placement(random_reachable(robot, 3))
    task = smm_pin.AxisTask(robot, [*frame.translation, *frame.rotation[:, 0]], tool_axis="x")
    with pytest.raises(InvalidParameter, match="last joint's axis"):
        sweep(task, n=N)


def test_a_7r_arm_ssik_does_not_ship_is_built_from_the_model(arms, tmp_path, monkeypatch):
    """A Gen3 with a longer forearm matches no prebuilt arm: ssik's arm is built from the
    robot's Pinocchio model (never from ssik's URDF loader, which needs urchin)."""
    import ssik

    def no_loader(*args, **kwargs):
        raise ImportError("urchin")

    monkeypatch.setattr(ssik.Manipulator, "from_urdf", no_loader)
    urdf, _ = ssik_arm_urdf("iiwa14_ik")
    robot0, _ = arms["iiwa14_ik"]
    z = robot0.model.jointPlacements[5].translation[2]
    assert z != 0
    old = f"{z:.17g}"
    assert old in urdf
    path = tmp_path / "iiwa_long.urdf"
    path.write_text(urdf.replace(old, f"{z + 0.05:.17g}", 1))
    robot = smm_pin.load_robot(str(path), frame="tool")
    bound = SsikPlugin().bind(pose_task(robot, 1))
    assert bound.arm.name == "model"
    result = sweep(pose_task(robot, 1), n=N)
    assert result.points > 0 and pose_task(robot, 1).errors(result.q).max() <= TOL


def test_no_ssik_sweep_says_why_in_one_line(capsys):
    code = main(["sweep", "ur5", "--target", "0.4", "0", "0.4"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "ssik: ssik's sweep solves 7-joint arms; this robot has 6 joints" in err[0]
