"""Writes that must not replace what they should not (issue 20, first family).

The rule (smm_pin/files.py): a regular file or a new path is replaced atomically; a
symlink is written through (its target replaced, the link kept); a folder, device, FIFO
or socket is refused with one line and left as it was; a destination that is one of the
command's inputs is refused; no temporary file is ever left behind.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import socket
import stat

import numpy as np
import pytest

from smm_pin.cli.main import main
from smm_pin.exceptions import OutputFileError
from smm_pin.files import atomic_write, check_output_path
from smm_pin.kinematics.catalog import ROBOTS_DIR
from smm_pin.manifold import ManifoldSet


def run(capsys, *argv):
    """Exit status, stdout and stderr of ``smm argv``."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, folder, *argv, needle):
    """``smm argv`` exits 2 with one line holding ``needle``; ``folder`` is unchanged."""
    before = {p: _fingerprint(folder / p) for p in os.listdir(folder)}
    code, _, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1, err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in err
    assert {p: _fingerprint(folder / p) for p in os.listdir(folder)} == before
    return lines[0]


def _fingerprint(path):
    """What a file is and holds: its kind, and a hash of a regular file's bytes."""
    st = os.lstat(path)
    if stat.S_ISREG(st.st_mode):
        return ("file", hashlib.sha256(path.read_bytes()).hexdigest())
    if stat.S_ISLNK(st.st_mode):
        return ("link", os.readlink(path))
    return (stat.S_IFMT(st.st_mode), None)


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    """A small real result (dh5 sweep, N = 40)."""
    path = tmp_path_factory.mktemp("res") / "s.npz"
    assert main(["sweep", "--n", "40", "--out", str(path), "--json"]) == 0
    return path


@pytest.fixture
def here(tmp_path, monkeypatch, capsys, result_file):
    monkeypatch.chdir(tmp_path)
    shutil.copy(result_file, tmp_path / "F.npz")
    capsys.readouterr()
    return tmp_path


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--n", "40", "--out", "{dst}"],
        ["ca", "dh5", "--out", "{dst}"],
        ["animate", "F.npz", "--html", "{dst}"],
        ["compare", "--report", "{dst}"],
        ["plot", "F.npz", "--out", "{dst}"],
        ["path", "F.npz", "--out", "{dst}"],
    ],
)
def test_fifo_is_refused_and_stays_a_fifo(capsys, here, argv):
    os.mkfifo(here / "pipe")
    refused(capsys, here, *[a.format(dst="pipe") for a in argv], needle="FIFO")
    assert stat.S_ISFIFO(os.lstat(here / "pipe").st_mode)


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_devices_survive(capsys, here, device):
    if not os.path.exists(device):
        pytest.skip(f"{device} is not on this system")
    for argv in (
        ["sweep", "--n", "40", "--out", device],
        ["plot", "F.npz", "--out", device],
        ["animate", "F.npz", "--html", device],
    ):
        refused(capsys, here, *argv, needle="character device")
        assert stat.S_ISCHR(os.lstat(device).st_mode), device  # still the device


def test_socket_and_folder_are_refused(here):
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(here / "sock"))
        with pytest.raises(OutputFileError, match="socket"):
            atomic_write(here / "sock", lambda tmp: open(tmp, "w").close())
        assert stat.S_ISSOCK(os.lstat(here / "sock").st_mode)
    (here / "dir").mkdir()
    with pytest.raises(OutputFileError, match="folder"):
        check_output_path(here / "dir")


def test_symlink_is_written_through(capsys, here):
    real = here / "data" / "real.npz"
    real.parent.mkdir()
    real.write_bytes(b"old")
    os.symlink(real, here / "link.npz")
    code, _, err = run(capsys, "sweep", "--n", "40", "--out", "link.npz")
    assert code == 0, err
    assert os.path.islink(here / "link.npz")  # the link is kept …
    res = ManifoldSet.load(real)  # … and its target replaced by the result
    assert res.method == "sweep" and len(res.q) > 0
    assert os.listdir(real.parent) == ["real.npz"]  # no temp file beside the target
    # a dangling link creates its target
    os.symlink(here / "data" / "new.npz", here / "dangling.npz")
    assert run(capsys, "sweep", "--n", "40", "--out", "dangling.npz")[0] == 0
    assert (here / "data" / "new.npz").is_file() and os.path.islink(here / "dangling.npz")


def test_symlink_to_a_device_or_fifo_is_refused(capsys, here):
    os.mkfifo(here / "pipe")
    os.symlink(here / "pipe", here / "to_pipe.npz")
    os.symlink("/dev/null", here / "to_null.npz")
    refused(capsys, here, "sweep", "--n", "40", "--out", "to_pipe.npz", needle="FIFO")
    line = refused(capsys, here, "sweep", "--n", "40", "--out", "to_null.npz", needle="device")
    assert "/dev/null" in line  # the message names the link's target
    assert stat.S_ISCHR(os.lstat("/dev/null").st_mode)


def test_symlink_loop_is_one_line(capsys, here):
    os.symlink("b.npz", here / "a.npz")
    os.symlink("a.npz", here / "b.npz")
    refused(capsys, here, "sweep", "--n", "40", "--out", "a.npz", needle="a.npz")


@pytest.mark.parametrize(
    "argv",
    [
        ["animate", "F.npz", "--html", "F.npz"],
        ["plot", "F.npz", "--out", "F.npz"],
        ["plot", "F.npz", "--out", "hard.npz"],  # a hard link to the input
        ["plot", "F.npz", "--out", "soft.npz"],  # a symlink to the input
        ["path", "F.npz", "--out", "F.npz"],
        ["path", "F.npz", "--compare", "F.npz", "--out", "./F.npz"],
        ["ca", "robot.urdf", "--out", "robot.urdf"],
        ["compare", "robot.urdf", "--report", "robot.urdf"],
        ["sweep", "--n", "40", "--scene", "scene.yaml", "--out", "scene.yaml"],
    ],
)
def test_own_input_is_refused(capsys, here, argv):
    os.link(here / "F.npz", here / "hard.npz")
    os.symlink("F.npz", here / "soft.npz")
    shutil.copy(ROBOTS_DIR / "dh5.urdf", here / "robot.urdf")
    (here / "scene.yaml").write_text("obstacles: []\n")
    refused(capsys, here, *argv, needle="this command's input")
    ManifoldSet.load(here / "F.npz")  # still a readable result


def test_map_folder_files_are_inputs_of_plot(capsys, here):
    folder = here / "m"
    folder.mkdir()
    (folder / "_smm_map.json").write_text("{}")
    refused(capsys, here, "plot", "m", "--out", "m/_smm_map.json", needle="input")


def test_failed_write_leaves_no_temp_file_and_keeps_the_old_file(here):
    dst = here / "keep.npz"
    dst.write_bytes(b"precious")

    def broken(tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"half")
        raise RuntimeError("writer failed")

    before = sorted(os.listdir(here))
    with pytest.raises(RuntimeError, match="writer failed"):
        atomic_write(dst, broken)
    assert dst.read_bytes() == b"precious"
    assert sorted(os.listdir(here)) == before
    # through a symlink: the temporary file lives beside the target, and goes too
    (here / "sub").mkdir()
    os.symlink(dst, here / "sub" / "link.npz")
    before = sorted(os.listdir(here))
    with pytest.raises(RuntimeError):
        atomic_write(here / "sub" / "link.npz", broken)
    assert sorted(os.listdir(here)) == before and os.listdir(here / "sub") == ["link.npz"]
    assert dst.read_bytes() == b"precious"


def test_api_save_refuses_a_device_and_an_input(here):
    res = ManifoldSet.load(here / "F.npz")
    with pytest.raises(OutputFileError, match="device"):
        res.save("/dev/null")
    assert stat.S_ISCHR(os.lstat("/dev/null").st_mode)
    with pytest.raises(OutputFileError, match="input"):
        atomic_write(here / "F.npz", lambda tmp: np.save(tmp, 0), inputs=[here / "F.npz"])
    # a regular file is still replaced atomically, keeping the usual permissions
    out = res.save(here / "G.npz")
    assert ManifoldSet.load(out).q.shape == res.q.shape
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o666 & ~umask
    os.chmod(out, 0o600)  # a replaced file keeps its permissions
    res.save(out)
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o600
