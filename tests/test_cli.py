import json
import subprocess
import sys

import pytest

from smm_pin.cli.main import main


def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_info_text(capsys):
    code, out, _ = run_cli(capsys, "info", "dh5")
    assert code == 0 and "default tool frame: ee" in out and "joint5" in out


def test_info_json(capsys):
    code, out, _ = run_cli(capsys, "info", "panda", "--json")
    d = json.loads(out)
    assert code == 0 and d["nq"] == 7 and d["default_frame"] == "panda_hand_tcp"
    assert [j["periodic"] for j in d["joints"]] == [False] * 7


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["info", "pandaa"], "unknown robot 'pandaa'"),
        (["info", "/nonexistent/robot.urdf"], "URDF file not found"),
        (["info", "dh5", "--frame", "tool"], "frame 'tool' not found"),
        (["info", "panda", "--lock", "nope"], "invalid locked joint 'nope'"),
        (["bogus"], "invalid choice"),
    ],
)
def test_bad_input_exit_2_one_line(capsys, argv, needle):
    with pytest.raises(SystemExit) as exc:
        sys.exit(main(argv))
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_malformed_urdf_from_console(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot>")
    proc = subprocess.run(
        [sys.executable, "-m", "smm_pin", "info", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "malformed URDF" in proc.stderr
