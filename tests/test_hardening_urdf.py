"""Robot descriptions accepted wrong (issue 20, second family).

The URDFs are generated here. Rules under test: smm_pin/kinematics/urdf.py (limits,
mimic, closed chains, xacro), smm_pin/kinematics/tree.py (task frames, the default
tool frame of a branched tree), smm_pin/kinematics/geometry.py (meshes),
smm_pin/kinematics/pin_data.py (Pinocchio's data within the memory budget) and the CA's
stratified seeding (a tiny joint range).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from smm_pin import PositionTask, Robot, cellular_automata, load_robot
from smm_pin.ca.seeding import strata_counts
from smm_pin.cli.main import main
from smm_pin.exceptions import InvalidParameter, MalformedUrdf
from smm_pin.kinematics.pin_data import data_bytes

LIMIT = '<limit lower="-2" upper="2" effort="1" velocity="1"/>'


def joint(name, parent, child, kind="revolute", limit=LIMIT, axis="0 1 0", z=0.2, extra=""):
    """One URDF joint element."""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 {z}"/><axis xyz="{axis}"/>{limit}{extra}</joint>'
    )


def robot_xml(joints, links=None, body=""):
    """A URDF with ``joints`` and a link for every name they use."""
    if links is None:
        links = []
        for j in joints:
            for part in j.split('link="')[1:]:
                name = part.split('"')[0]
                if name not in links:
                    links.append(name)
    return (
        '<robot name="t">' + "".join(f'<link name="{n}"/>' for n in links) + body
        + "".join(joints) + "</robot>"
    )  # fmt: skip


def chain(n, **kw):
    """A serial chain l0 → … → l{n} of revolute joints j1 … jn (first axis z, then y)."""
    return [
        joint(f"j{i}", f"l{i - 1}", f"l{i}", axis="0 0 1" if i == 1 else "0 1 0", **kw)
        for i in range(1, n + 1)
    ]


def branched():
    """A torso joint, then two 3-joint arms ending in frames ``left_tip`` and ``right_tip``."""
    js = [joint("torso", "base", "chest", axis="0 0 1")]
    for side, y in (("left", 0.2), ("right", -0.2)):
        prev = "chest"
        for i in range(1, 4):
            js.append(joint(f"{side}{i}", prev, f"{side}_l{i}", z=0.25))
            prev = f"{side}_l{i}"
        js.append(
            f'<joint name="{side}_tool" type="fixed"><parent link="{prev}"/>'
            f'<child link="{side}_tip"/><origin xyz="0 {y} 0.1"/></joint>'
        )
    return robot_xml(js)


def run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def one_line(capsys, *argv, needle):
    """``smm argv`` exits 2 with one line on stderr holding every word of ``needle``."""
    code, _, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in needle if isinstance(needle, list | tuple) else [needle]:
        assert word in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def write(tmp_path, capsys):
    capsys.readouterr()

    def _write(text, name="r.urdf"):
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write


# -- limits ------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["revolute", "prismatic"])
def test_missing_limit_is_refused(capsys, write, kind):
    js = chain(3)
    js[1] = joint("j2", "l1", "l2", kind=kind, limit="")
    with pytest.raises(MalformedUrdf, match=r"joint 'j2' has no <limit>.*continuous"):
        Robot.from_urdf_string(robot_xml(js))
    one_line(capsys, "info", write(robot_xml(js)), needle=["'j2'", "<limit>"])


@pytest.mark.parametrize(
    "limit",
    [
        '<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>',
        '<limit effort="1" velocity="1"/>',  # lower and upper default to 0 (URDF spec)
    ],
)
def test_lower_equal_upper_is_refused_unless_locked(capsys, write, limit):
    js = chain(4)
    js[2] = joint("j3", "l2", "l3", limit=limit)
    one_line(capsys, "info", write(robot_xml(js)), needle=["'j3'", "lower limit == upper"])
    robot = Robot.from_urdf_string(robot_xml(js), locked_joints=["j3"])  # locking is the fix
    assert robot.joint_names == ["j1", "j2", "j4"]
    assert not robot.periodic.any()  # nothing became a free circle


# -- mimic ---------------------------------------------------------------------------------
def test_mimic_is_refused_unless_it_and_its_leader_are_locked(capsys, write):
    js = chain(4)
    js[3] = joint("j4", "l3", "l4", extra='<mimic joint="j3" multiplier="1" offset="0"/>')
    path = write(robot_xml(js))
    one_line(capsys, "info", path, needle=["'j4' mimics 'j3'", "--lock j3 j4"])
    one_line(capsys, "info", path, "--lock", "j4", needle="mimics")  # the leader still free
    robot = load_robot(path, locked_joints=["j3", "j4"])
    assert robot.joint_names == ["j1", "j2"]
    # the Panda's second finger mimics the first: both are locked by default, so it loads
    assert load_robot("panda").nq == 7
    with pytest.raises(MalformedUrdf, match="panda_finger_joint2' mimics"):
        load_robot("panda", locked_joints=[])


def test_mimic_of_a_missing_joint_is_refused(capsys, write):
    js = chain(3)
    js[2] = joint("j3", "l2", "l3", extra='<mimic joint="ghost"/>')
    for lock in ([], ["--lock", "j3"]):
        one_line(capsys, "info", write(robot_xml(js)), *lock, needle="mimics 'ghost', which")


# -- closed chains -------------------------------------------------------------------------
def test_closed_chain_and_duplicate_names_are_refused(capsys, write):
    js = [*chain(3), joint("loop", "l3", "l1")]  # l1 gets a second parent
    one_line(
        capsys, "info", write(robot_xml(js)), needle=["'l1'", "'j1'", "'loop'", "closed chain"]
    )
    js = [*chain(2), joint("loop", "l2", "l3"), joint("loop", "l3", "l4")]
    one_line(capsys, "info", write(robot_xml(js)), needle="two joints are named 'loop'")
    links = ["l0", "l1", "l1", "l2"]
    one_line(capsys, "info", write(robot_xml(chain(2), links)), needle="two links")


# -- task frames ---------------------------------------------------------------------------
def test_frame_no_joint_moves_is_refused(capsys, dh5):
    for frame in ("universe", "base_link"):
        with pytest.raises(InvalidParameter, match=f"no joint moves '{frame}'"):
            PositionTask(dh5, [0.2, 0, 0.3], frame=frame)
    one_line(capsys, "ca", "dh5", "--frame", "universe", needle="no joint moves 'universe'")
    argv = ["atlas", "dh5", "--target", "0.2", "0", "0.3", "--frame", "base_link"]
    one_line(capsys, *argv, needle="fixed to the base")


def test_fixed_frame_of_a_urdf_is_refused(capsys, write):
    body = (
        '<link name="camera"/><joint name="mount" type="fixed"><parent link="l0"/>'
        '<child link="camera"/><origin xyz="0.3 0 0"/></joint>'
    )
    path = write(robot_xml(chain(4), ["l0", "l1", "l2", "l3", "l4"], body))
    argv = ["ca", path, "--target", "0", "0", "0.5", "--frame", "camera"]
    one_line(capsys, *argv, needle="no joint moves 'camera'")
    assert load_robot(path).default_frame == "l4"  # a chain: its tip


def test_branched_tree_default_frame_is_refused_with_its_tips(capsys, write):
    path = write(branched())
    line = one_line(capsys, "info", path, needle=["branches", "left_tip", "right_tip"])
    assert "--frame" in line


def test_joints_off_the_tool_chain_are_refused_then_locked(capsys, write, dh5):
    path = write(branched())
    needle = ["3 joint(s) do not move 'left_tip'", "--lock right1 right2 right3"]
    argv = ["atlas", path, "--frame", "left_tip", "--target", "0", "0.2", "0.9"]
    one_line(capsys, *argv, needle=needle)
    robot = load_robot(path, frame="left_tip", locked_joints=["right1", "right2", "right3"])
    assert robot.joint_names == ["torso", "left1", "left2", "left3"]
    # the task on it has the dimension the arm has: 4 joints − 3 = 1 (not 4)
    rng = np.random.default_rng(3)
    q = robot.random_configurations(1, rng)[0]
    task = PositionTask(robot, robot.frame_position(q))
    _, jac = robot.frame_jacobian(q)
    assert np.linalg.matrix_rank(jac[:3]) == 3 and robot.nq - task.dim == 1
    # a mid-chain frame of a serial arm: the joints past it are named
    with pytest.raises(InvalidParameter, match=r"2 joint\(s\) do not move 'link3'.*joint4 joint5"):
        PositionTask(dh5, [0.2, 0, 0.3], frame="link3")


# -- a tiny joint range and the CA's memory ---------------------------------------------------
def test_tiny_joint_range_keeps_the_ca_within_budget(monkeypatch):
    span = np.array([2 * np.pi, 2 * np.pi, 1e-12, 2 * np.pi])
    for count in (1, 10, 5000, 20000):
        k = strata_counts(span, count)
        assert k[2] == 1 and np.all(k >= 1)
        assert count / 1.5 <= np.prod(k) <= max(1.5 * count, 2)
    js = chain(4)
    js[2] = joint(
        "j3", "l2", "l3", limit='<limit lower="0" upper="1e-12" effort="1" velocity="1"/>'
    )
    robot = Robot.from_urdf_string(robot_xml(js))
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "1G")
    q = np.array([0.3, 0.4, 0.0, -0.5])
    task = PositionTask(robot, robot.frame_position(q))
    res = cellular_automata(task, cell=0.2, seeds=2000, max_rounds=1)
    assert res.points > 0
    assert np.max(task.errors(res.q)) <= 1e-9 and np.all(robot.within_limits(res.q))


# -- meshes ------------------------------------------------------------------------------------
def _mesh_robot(filename):
    body = (
        f'<link name="l1"><collision><geometry><mesh filename="{filename}"/></geometry>'
        "</collision></link>"
    )
    return robot_xml(chain(2), ["l0", "l2"], body)


@pytest.mark.parametrize("kind", ["missing", "garbage"])
def test_bad_collision_mesh_is_one_line_on_every_command(capsys, write, tmp_path, kind):
    if kind == "garbage":
        (tmp_path / "meshes").mkdir()
        (tmp_path / "meshes" / "arm.stl").write_bytes(bytes(range(256)) * 3)
        needle = ["collision mesh", "arm.stl", "cannot be read"]
    else:
        needle = ["collision mesh 'meshes/arm.stl' not found"]
    path = write(_mesh_robot("meshes/arm.stl"))
    for argv in (
        ["info", path, "--collisions"],
        ["ca", path, "--target", "0", "0", "0.3", "--clearance", "0"],
        ["atlas", path, "--target", "0", "0", "0.3", "--clearance", "0.01"],
        ["hybrid", path, "--target", "0", "0", "0.3", "--clearance", "0"],
    ):
        line = one_line(capsys, *argv, needle=needle)
        assert "assimp.cpp" not in line and "From file" not in line


# -- xacro -------------------------------------------------------------------------------------
def test_xacro_is_refused_with_a_hint(capsys, write):
    text = (
        '<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:macro name="m"><link name="a"/></xacro:macro><xacro:m/></robot>'
    )
    for name in ("arm.urdf.xacro", "arm.urdf"):
        one_line(capsys, "info", write(text, name), needle=["xacro", "expand it first"])
    one_line(capsys, "info", write(robot_xml(chain(2)), "plain.xacro"), needle="xacro")


# -- a long chain --------------------------------------------------------------------------------
def test_long_chain_info_is_small_and_data_is_budgeted(tmp_path):
    if not os.path.exists("/proc/self/status"):
        pytest.skip("needs /proc (VmHWM, the peak resident set of this process image)")
    long, mid = tmp_path / "chain300.urdf", tmp_path / "chain150.urdf"
    long.write_text(robot_xml(chain(300, z=0.01)))
    mid.write_text(robot_xml(chain(150, z=0.01)))
    # a fresh process: ru_maxrss would carry the test runner's peak across exec, VmHWM not
    code = textwrap.dedent(
        f"""
        import json, os, sys
        from smm_pin.cli.main import main

        def peak_mib():
            with open("/proc/self/status") as fh:
                line = next(ln for ln in fh if ln.startswith("VmHWM:"))
            return int(line.split()[1]) / 1024

        info = main(["info", {str(long)!r}, "--json"])
        after_info = peak_mib()
        os.environ["SMM_MEMORY_BUDGET"] = "64M"  # data_bytes(150) is about 300 MiB
        # the Python API: every command refuses r = 147 first (issue 19), before any Data
        from smm_pin import SmmError, load_robot

        robot = load_robot({str(mid)!r})
        try:
            robot.data
            ca = 0
        except SmmError as err:
            sys.stderr.write(str(err) + "\\n")
            ca = 2
        sys.stderr.write(json.dumps([info, after_info, ca, peak_mib()]) + "\\n")
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    lines = proc.stderr.strip().splitlines()
    info, after_info, ca, after_ca = json.loads(lines[-1])
    assert info == 0 and json.loads(proc.stdout.splitlines()[0])["nq"] == 300
    assert after_info < 400, after_info  # was 1.8 GB: Pinocchio's Data (64 n³ B) not built
    assert ca == 2 and len(lines) == 2, lines  # one line: the budget, before allocating
    assert "memory budget" in lines[0] and "Pinocchio's data" in lines[0] and "150" in lines[0]
    assert after_ca < 400, after_ca
    assert data_bytes(300) > 1.5 * 2**30
