"""More command-line nonsense and hostile environments (issue 20, "more tracebacks").

Each case: one line on stderr and exit 2, or a result that is right; no traceback,
no file left behind.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import smm_pin
from smm_pin.cli.main import main

SMM = [sys.executable, "-m", "smm_pin"]


def run(capsys, *argv):
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, folder, *argv, needle: str) -> str:
    before = sorted(os.listdir(folder))
    code, _, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    assert sorted(os.listdir(folder)) == before  # no output, no temporary
    return lines[0]


@pytest.fixture
def here(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    return tmp_path


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A quick dh5 sweep result (N = 40)."""
    path = tmp_path_factory.mktemp("res") / "s.npz"
    assert main(["sweep", "--n", "40", "--out", str(path), "--json"]) == 0
    return path


def _arm(folder: Path, *, fixed_first: bool = False, prismatic_huge: bool = False) -> Path:
    text = (Path(smm_pin.__file__).parent / "robots" / "dh5.urdf").read_text()
    if fixed_first:
        text = text.replace('type="continuous"', 'type="fixed"', 1)
    if prismatic_huge:
        old = '<joint name="joint5" type="continuous">'
        assert old in text
        text = text.replace(old, '<joint name="joint5" type="prismatic">')
        text = text.replace(
            '<child link="link5"/>\n    <origin xyz="0.25 0 0" rpy="0 0 0"/>\n'
            '    <axis xyz="0 0 1"/>',
            '<child link="link5"/>\n    <origin xyz="0.25 0 0" rpy="0 0 0"/>\n'
            '    <axis xyz="1 0 0"/>\n'
            '    <limit lower="-1e300" upper="1e300" effort="1" velocity="1"/>',
        )
        assert 'lower="-1e300"' in text
    f = folder / "arm.urdf"
    f.write_text(text)
    return f


# -- arguments that made tracebacks or nonsense ------------------------------------------
def test_a_joint_locked_twice_is_one_line(capsys, here):
    refused(capsys, here, "info", "dh5", "--lock", "joint1", "joint1", needle="'joint1'")
    with pytest.raises(smm_pin.InvalidParameter, match="twice"):
        smm_pin.load_robot("dh5", locked_joints=["joint2", "joint2"])


def test_a_result_whose_robot_changed_joint_count(capsys, here):
    urdf = _arm(here)
    assert run(capsys, "ca", urdf, "--target", "0.2", "0", "0.3", "--cell", "0.5", "--seeds",
               "256", "--out", "c.npz")[0] == 0  # fmt: skip
    _arm(here, fixed_first=True)  # the same file, joint 1 now fixed: 4 joints
    for argv in (["path", "c.npz"], ["animate", "c.npz", "--html", "c.html"]):
        line = refused(capsys, here, *argv, needle="5 joints")
        assert "now has 4" in line


def test_path_needs_two_neighbors(capsys, here, small):
    refused(capsys, here, "path", small, "--neighbors", "1", needle="--neighbors")
    from smm_pin.motion.path import self_motion_path

    with pytest.raises(smm_pin.InvalidParameter, match="neighbors"):
        self_motion_path(smm_pin.ManifoldSet.load(small), neighbors=1)
    code, out, _ = run(capsys, "path", small, "--neighbors", "2", "--json")
    assert code == 0 and json.loads(out)["length_rad"] > 0  # a real loop


def test_animate_frame_budget(capsys, here, small):
    line = refused(capsys, here, "animate", small, "--step", "1e-4", "--html", "a.html",
                   needle="--step")  # fmt: skip
    assert "20,000 frames" in line and "--max-frames" in line
    line = refused(capsys, here, "animate", small, "--max-frames", "50", "--html", "a.html",
                   needle="--step 0.05")  # fmt: skip
    assert "at most 50 frames" in line and "--max-frames" in line
    # each route of the loop fits (≈ 190 frames), the page (out and back) does not
    line = refused(capsys, here, "animate", small, "--max-frames", "250", "--html", "a.html",
                   needle="--max-frames 250")  # fmt: skip
    assert "frames for this page" in line
    code, out, _ = run(capsys, "animate", small, "--max-frames", "5000", "--html", "a.html",
                       "--json")  # fmt: skip
    assert code == 0 and 50 < json.loads(out)["frames"] <= 5000


@pytest.mark.parametrize("fps", ["1e-9", "0.5", "241", "1e12", "nan"])
def test_fps_is_bounded(capsys, here, small, fps):
    refused(capsys, here, "animate", small, "--fps", fps, "--html", "a.html", needle="--fps")


def test_fps_bounds_themselves_are_accepted(capsys, here, small):
    for fps in ("1", "240"):
        code, out, err = run(capsys, "animate", small, "--fps", fps, "--html", "a.html", "--json")
        assert code == 0, err
        s = json.loads(out)
        assert s["duration_s"] == pytest.approx((s["frames"] - 1) / float(fps), abs=1e-3)


def test_ca_cap_hit_is_refused_not_a_component_count(capsys, here):
    line = refused(capsys, here, "ca", "dh5", "--max-cells", "1", "--cell", "0.2", "--seeds",
                   "256", "--out", "c.npz", needle="--max-cells 1")  # fmt: skip
    assert "fragments" in line


def test_a_huge_prismatic_range_names_the_joint_not_the_cell(capsys, tmp_path, here):
    urdf = _arm(tmp_path, prismatic_huge=True)
    for command in ("ca", "hybrid"):
        line = refused(capsys, here, command, urdf, "--target", "0.2", "0", "0.3",
                       needle="joint range")  # fmt: skip
        assert "joint5" in line and "--lock joint5" in line and "invalid cell" not in line
    line = refused(capsys, here, "ca", "dh5", "--cell", "1e-300", needle="invalid cell")
    assert "joint range" not in line  # a cell that is really too fine is still the cell


def test_memory_hints_name_each_commands_own_flag(capsys, here, monkeypatch):
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "1G")
    line = refused(capsys, here, "sweep", "--n", "20000", needle="memory budget")
    assert "smaller N (--n)" in line
    line = refused(capsys, here, "hybrid", "dh5", "--sweep-n", "20000", needle="memory budget")
    assert "smaller N (--sweep-n)" in line and "(--n)" not in line
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "1M")
    code, _, err = run(capsys, "compare")  # compare says which method runs, then refuses
    line = err.strip().splitlines()[-1]
    assert code == 2 and "memory budget" in line and "Traceback" not in err
    assert "(--n)" not in line and "--full" not in line  # compare has no --n
    from smm_pin.exceptions import MemoryBudgetExceeded
    from smm_pin.sweep import sweep

    with pytest.raises(MemoryBudgetExceeded, match=r"smaller N \(parameter n\)"):  # Python
        sweep(smm_pin.PositionTask(smm_pin.load_robot("dh5"), [0.2, 0, 0.3]), n=20000)


def test_map_method_parameters_without_method_name_the_flag(capsys, here):
    for flag, value in (("--n", "50"), ("--cell", "0.2"), ("--seeds", "64")):
        line = refused(capsys, here, "map", "dh5", "--box", "0.2", "0.2", "0", "0", "0.3", "0.3",
                       "--step", "0.1", flag, value, "--scheduler", "serial", "--out", "m",
                       needle=f"invalid {flag} ")  # fmt: skip
        assert "'auto'" not in line and "--method" in line


def test_bench_list_json(capsys):
    code, out, _ = run(capsys, "bench", "--list", "--json")
    data = json.loads(out)
    names = [c["case"] for c in data["cases"]]
    assert code == 0 and "sweep-n300" in names and all(c["description"] for c in data["cases"])


# -- the environment --------------------------------------------------------------------------
def test_an_ascii_stdout_escapes_what_it_cannot_show(capsys, here, small, monkeypatch):
    raw = io.BytesIO()
    ascii_out = io.TextIOWrapper(raw, encoding="ascii")  # as PYTHONIOENCODING=ascii makes it
    monkeypatch.setattr(sys, "stdout", ascii_out)
    assert main(["plot", str(small), "--out", "f.png"]) == 0  # "500×450 px"
    ascii_out.flush()
    text = raw.getvalue().decode("ascii")
    assert "\\xd7" in text and "px" in text
    assert (here / "f.png").is_file()


def test_a_closed_stdout_is_quiet(capsys, here, monkeypatch):
    monkeypatch.setattr(sys, "stdout", None)  # what Python makes of `smm … >&-`
    assert main(["info", "dh5", "--json"]) == 0


def test_real_streams_and_backend_in_a_fresh_process(tmp_path, small):
    env = {**os.environ, "PYTHONIOENCODING": "ascii", "MPLBACKEND": "bogus"}
    argv = [*SMM, "plot", str(small), "--out", str(tmp_path / "f.png")]
    r = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "\\xd7" in r.stdout and (tmp_path / "f.png").is_file()
    assert "MPLBACKEND 'bogus'" in r.stderr and "Agg" in r.stderr and "Traceback" not in r.stderr
    closed = subprocess.run(["sh", "-c", f"'{sys.executable}' -m smm_pin info dh5 --json >&-"],
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert closed.returncode == 0 and closed.stderr == ""
