"""Robustness of the API and the files: validation on entry, safe writes, lazy imports."""

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import smm_pin
from smm_pin import (
    MalformedUrdf,
    PositionTask,
    Robot,
    SmmError,
    build_atlas,
    cellular_automata,
    known_robots,
    load_robot,
)
from smm_pin.cli.main import main
from smm_pin.exceptions import OutputFileError
from smm_pin.manifold import atomic_write

from helpers import PAPER_TARGET

HEAVY = ("sklearn", "matplotlib", "meshcat", "yourdfpy", "scipy")


def _urdf(joint: str) -> str:
    links = "".join(f'<link name="l{i}"/>' for i in range(3))
    fixed = '<joint name="j0" type="revolute"><parent link="l0"/><child link="l1"/>'
    fixed += '<origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>'
    fixed += '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    return f'<robot name="t">{links}{fixed}{joint}</robot>'


def _joint(axis="0 1 0", lower="-1", upper="1"):
    return (
        '<joint name="j1" type="revolute"><parent link="l1"/><child link="l2"/>'
        f'<origin xyz="0 0 0.3"/><axis xyz="{axis}"/>'
        f'<limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/></joint>'
    )


def test_urdf_limits_and_axes_are_checked():
    assert Robot.from_urdf_string(_urdf(_joint())).nq == 2
    with pytest.raises(MalformedUrdf, match=r"joint 'j1' has lower limit 2 > upper limit 1"):
        Robot.from_urdf_string(_urdf(_joint(lower="2", upper="1")))
    with pytest.raises(MalformedUrdf, match=r"joint 'j1' has axis '0 0 0'"):
        Robot.from_urdf_string(_urdf(_joint(axis="0 0 0")))
    with pytest.raises(MalformedUrdf, match="joint 'j1' has axis 'x y'"):
        Robot.from_urdf_string(_urdf(_joint(axis="x y")))
    with pytest.raises(MalformedUrdf, match="joint 'j1' has limits 'a'"):
        Robot.from_urdf_string(_urdf(_joint(lower="a")))


def test_bad_urdf_on_the_command_line(tmp_path, capsys):
    f = tmp_path / "bad.urdf"
    f.write_text(_urdf(_joint(lower="3", upper="-3")))
    assert main(["info", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "joint 'j1' has lower limit 3 > upper limit -3" in err


@pytest.mark.parametrize("name", known_robots())
def test_every_known_robot_runs_info(name, capsys):
    assert main(["info", name, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    robot = load_robot(name)
    assert d["nq"] == robot.nq >= 5 and d["default_frame"] == robot.default_frame
    q = robot.reference_configuration()
    assert np.all(np.isfinite(robot.frame_position(q)))


def test_so100_tool_frame():
    import pinocchio as pin

    robot = load_robot("so100")
    # the link 'gripper' (fixed jaw), not the joint of the same name that moves the jaw
    frame = robot.model.frames[robot.frame_id()]
    assert robot.default_frame == "gripper" and frame.type == pin.FrameType.BODY
    assert robot.locked_joints == ("gripper",) and "gripper" not in robot.joint_names
    assert robot.model.names[frame.parentJoint] == "wrist_roll"


def test_api_type_errors_name_the_value():
    robot = load_robot("dh5")
    task = PositionTask(robot, PAPER_TARGET)
    cases = [
        (lambda: task.errors(np.zeros((10, 4))), "(10, 4)"),
        (lambda: PositionTask(robot, PAPER_TARGET, frame=5), "invalid frame 5"),
        (lambda: PositionTask("dh5", PAPER_TARGET), "invalid robot 'dh5'"),
        (lambda: cellular_automata(task, cell="a"), "invalid cell 'a'"),
        (lambda: build_atlas(task, "abc"), "'abc'"),
        (lambda: build_atlas(task, [0.1, 0.2]), "5 finite numbers"),
        (lambda: load_robot("dh5", locked_joints="joint1"), "list of joint names"),
    ]
    for call, needle in cases:
        with pytest.raises(SmmError, match=None) as info:
            call()
        assert needle in str(info.value), (needle, str(info.value))
        assert isinstance(info.value, ValueError | KeyError)
    assert task.errors(np.zeros((2, 5))).shape == (2,)


def test_disk_full_leaves_no_temp_file(tmp_path):
    target = tmp_path / "x.npz"

    def full(tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputFileError, match="No space left on device"):
        atomic_write(target, full)
    assert os.listdir(tmp_path) == []


def test_sigterm_while_saving_leaves_no_temp_file(tmp_path):
    # the child starts an atomic write that blocks halfway; SIGTERM must unwind through
    # the cleanup (no hidden .x.npz.*.tmp) and end the process with status 143
    code = textwrap.dedent(
        f"""
        import sys, time
        from smm_pin.manifold import atomic_write

        def slow(tmp):
            with open(tmp, "wb") as fh:
                fh.write(b"0" * 1000)
                fh.flush()
                print("writing", flush=True)
                time.sleep(30)

        atomic_write({str(tmp_path / "x.npz")!r}, slow)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    assert any(f.endswith(".tmp") for f in os.listdir(tmp_path))
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 143
    assert os.listdir(tmp_path) == []


def _modules_after(code: str) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json\nprint(json.dumps(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    mods = json.loads(out.strip().splitlines()[-1])
    return sorted({m.split(".")[0] for m in mods} & set(HEAVY))


def test_import_and_help_load_no_heavy_modules():
    assert _modules_after("import smm_pin") == []
    assert _modules_after("import smm_pin.viz") == []
    help_ = "from smm_pin.cli.main import main\ntry:\n    main(['info', '--help'])\n"
    help_ += "except SystemExit:\n    pass"
    assert _modules_after(help_) == []


def test_info_and_paper_sweep_load_no_heavy_modules():
    info = "from smm_pin.cli.main import main\nmain(['info', 'dh5'])"
    assert _modules_after(info) == []
    sweep = "from smm_pin.cli.main import main\nmain(['sweep', '--json'])"
    assert _modules_after(sweep) == []


def test_public_names_resolve_lazily():
    for name in smm_pin.__all__:
        assert getattr(smm_pin, name) is not None
    with pytest.raises(AttributeError):
        smm_pin.no_such_name  # noqa: B018


def test_cli_constants_match_the_library():
    from smm_pin.cli import animate, common, hybrid, path, plot
    from smm_pin.finder import FINDERS
    from smm_pin.kinematics.tasks import TASK_KINDS
    from smm_pin.motion.path import DEFAULT_STEP
    from smm_pin.viz.plot import DEFAULT_MAX_POINTS
    from smm_pin.viz.server import DEFAULT_HOST

    assert common.TASK_CHOICES == tuple(sorted(TASK_KINDS))
    assert hybrid.FINDERS == FINDERS
    assert path.DEFAULT_STEP == DEFAULT_STEP
    assert plot.DEFAULT_MAX_POINTS == DEFAULT_MAX_POINTS
    assert animate.DEFAULT_HOST == DEFAULT_HOST
    from smm_pin.atlas import build, cuts
    from smm_pin.cli import atlas
    from smm_pin.components.unseen import DEFAULT_UNSEEN_BOUND

    assert atlas.SEEDINGS == build.SEEDINGS and atlas.DEFAULT_CA_CELL == build.DEFAULT_CA_CELL
    assert atlas.DEFAULT_ALPHA_MIN == cuts.DEFAULT_ALPHA_MIN and atlas.FINDERS == FINDERS
    assert atlas.DEFAULT_UNSEEN_BOUND == DEFAULT_UNSEEN_BOUND


def test_parse_bytes_and_budget(monkeypatch):
    from smm_pin.validation import DEFAULT_MEMORY_BUDGET, memory_budget, parse_bytes

    assert parse_bytes("8G") == 8 * 2**30 and parse_bytes("1.5GiB") == 3 * 2**29
    assert parse_bytes("512m") == 512 * 2**20 and parse_bytes("2000000") == 2_000_000
    for bad in ("", "-1G", "G", "1e400", "0", "1000", "1K"):  # below 1 MiB: a unit typo
        with pytest.raises(SmmError):
            parse_bytes(bad)
    monkeypatch.delenv("SMM_MEMORY_BUDGET", raising=False)
    assert memory_budget() == DEFAULT_MEMORY_BUDGET


def test_urdf_parser_messages_stay_off_the_terminal(tmp_path, capfd):
    # urdfdom prints its diagnostics on file descriptor 2: they become part of our one line
    f = tmp_path / "orphan.urdf"
    joint = _joint().replace('<parent link="l1"/>', '<parent link="nowhere"/>')
    f.write_text(_urdf(joint))
    assert main(["info", str(f)]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and "parent link [nowhere]" in err
