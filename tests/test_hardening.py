"""Bad and edge input on the command line: one line on stderr, exit 2, no file left behind.

Each case is a family from issue 14: parameters that make a method meaningless,
output paths that cannot be written, malformed result files, work whose memory
would exceed the budget, and messages that must name the real problem.
"""

import json
import os
import warnings

import numpy as np
import pytest

from smm_pin.cli.main import main
from smm_pin.manifold import ManifoldSet


def run(capsys, *argv):
    """Exit status, stdout and stderr of ``smm argv`` (argparse errors included)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse errors exit through OneLineParser.error
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, folder, *argv, needle):
    """Assert ``smm argv`` exits 2 with one line naming ``needle`` and leaves no file."""
    before = sorted(os.listdir(folder))
    code, _, err = run(capsys, *argv)
    lines = err.strip().splitlines()
    assert code == 2, (argv, code, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("smm ") and needle in lines[0], lines[0]
    assert "Traceback" not in err and "np.float64" not in err
    assert sorted(os.listdir(folder)) == before  # no output, no hidden temp file
    return lines[0]


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """A quick real result file (dh5 sweep, N = 60)."""
    path = tmp_path_factory.mktemp("res") / "s.npz"
    assert main(["sweep", "--n", "60", "--out", str(path), "--json"]) == 0
    return path


@pytest.fixture
def here(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    capsys.readouterr()
    return tmp_path


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["ca", "dh5", "--cell", "1e-300"], "invalid cell"),
        (["atlas", "dh5", "--sigma", "100"], "invalid sigma 100.0"),
        (["atlas", "dh5", "--theta", "1e-9"], "invalid theta"),
        (["atlas", "dh5", "--epsilon", "0.5"], "invalid epsilon 0.5"),
        (["atlas", "dh5", "--rng-seed", "-1"], "--rng-seed"),
        (["ca", "dh5", "--rng-seed", "-1"], "--rng-seed"),
        (["sweep", "--n", "12000"], "memory budget"),
        (["sweep", "--cluster", "dbscan", "--eps", "100"], "memory budget"),
        (["ca", "dh5", "--seeds", "100000000"], "memory budget"),
        (["sweep", "--frame", "link3"], "invalid frame 'link3'"),
        (["info", "dh5", "--lock", "joint1", "joint2", "joint3", "joint4", "joint5"], "move"),
        (["sweep", "--target", "1e308", "0", "0"], "magnitude"),
        (["sweep", "--out", "."], "folder"),
        (["sweep", "--out", "nodir/x.npz"], "does not exist"),
        (["compare", "--report", "nodir/x.md"], "does not exist"),
    ],
)
def test_refused_with_one_line(capsys, here, argv, needle):
    line = refused(capsys, here, *argv, needle=needle)
    assert "malformed URDF" not in line and "plugins: dh5" not in line


def test_compare_report_refused_before_computing(capsys, here):
    # one line and nothing else: no "running sweep" progress, so nothing was computed
    line = refused(capsys, here, "compare", "--report", "nodir/x.md", needle="nodir")
    assert "running" not in line


def test_out_existing_folder_and_demo_out_dir_file(capsys, here):
    (here / "sub").mkdir()
    refused(capsys, here, "sweep", "--n", "20", "--out", "sub", needle="folder")
    (here / "f.npz").write_bytes(b"x")
    refused(capsys, here, "demo", "--out-dir", "f.npz", needle="--out-dir takes a folder")
    assert (here / "f.npz").read_bytes() == b"x"  # untouched


def test_out_on_a_read_only_file_system(capsys, here):
    # /proc refuses new files: the error is one line, whatever the user's rights
    code, _, err = run(capsys, "sweep", "--n", "20", "--out", "/proc/x.npz")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "/proc/x.npz" in err


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--out", "fig.txt"], "image format 'txt'"),
        (["--out", "fig.png", "--size", "1000", "1000"], "invalid size"),
        (["--out", "fig.png", "--size", "0.001", "0.001"], "invalid size"),
        (["--out", "."], "folder"),
    ],
)
def test_plot_bad_output(capsys, here, small_sweep, argv, needle):
    refused(capsys, here, "plot", small_sweep, *argv, needle=needle)


def _write_npz(path, meta, q=None, component=None):
    q = np.zeros((3, 5)) if q is None else q
    component = np.zeros(len(q), dtype=np.int64) if component is None else component
    np.savez(path, q=q, component=component, meta=np.array(json.dumps(meta)))


def _meta(small_sweep):
    with np.load(small_sweep) as npz:
        return json.loads(str(npz["meta"]))


@pytest.mark.parametrize("kind", ["random", "meta_empty", "meta_list", "q_1d", "q_nan", "pickle"])
@pytest.mark.parametrize("command", ["path", "plot", "animate"])
def test_bad_result_files(capsys, here, small_sweep, kind, command):
    f = here / f"{kind}.npz"
    if kind == "random":
        f.write_bytes(np.random.default_rng(0).bytes(2000))
    elif kind == "meta_empty":
        _write_npz(f, {})
    elif kind == "meta_list":
        _write_npz(f, [1, 2])
    elif kind == "q_1d":
        _write_npz(f, _meta(small_sweep), q=np.zeros(5), component=np.zeros(5, np.int64))
    elif kind == "q_nan":
        _write_npz(f, _meta(small_sweep), q=np.full((3, 5), np.nan))
    else:  # an object array: numpy's own message would advise allow_pickle
        np.savez(f, q=np.array([object()]), component=np.zeros(1), meta=np.array("{}"))
    extra = {"path": [], "plot": ["--out", "fig.png"], "animate": ["--html", "a.html"]}[command]
    line = refused(capsys, here, command, f, *extra, needle="cannot read result file")
    assert "allow_pickle" not in line


def test_path_work_bounds(capsys, here):
    # the paper's sweep: a 10⁶-NN graph of its 118,568-point component would need ≈ 600 GiB
    assert run(capsys, "sweep", "--out", "s.npz")[0] == 0
    refused(capsys, here, "path", "s.npz", "--neighbors", "1000000", needle="memory budget")
    refused(capsys, here, "path", "s.npz", "--step", "1e-6", needle="invalid step 1e-06")


def test_memory_budget_override(capsys, here, monkeypatch):
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "1M")  # the smallest budget accepted
    line = refused(capsys, here, "sweep", "--n", "400", needle="memory budget of 1 MiB")
    assert "SMM_MEMORY_BUDGET" in line
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "lots")
    refused(capsys, here, "sweep", "--n", "100", needle="SMM_MEMORY_BUDGET 'lots'")
    monkeypatch.setenv("SMM_MEMORY_BUDGET", "64G")
    assert run(capsys, "sweep", "--n", "100")[0] == 0


def test_exponent_negative_numbers_parse(capsys):
    from smm_pin.cli.main import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    with_target = [n for n, p in sub.choices.items() if "--target" in p._option_string_actions]
    assert set(with_target) >= {"sweep", "atlas", "ca", "hybrid", "compare"}
    for name in with_target:
        robot = [] if name in ("sweep", "compare") else ["dh5"]
        args = parser.parse_args([name, *robot, "--target", "-2e-1", "-2.7E-16", "0.3", "-.5e+0"])
        assert args.target == ["-2e-1", "-2.7E-16", "0.3", "-.5e+0"], name
    args = parser.parse_args(["path", "f.npz", "--from", "-1e-3", "2", "-3.5", "0", "1e-2"])
    assert args.start == [-1e-3, 2.0, -3.5, 0.0, 1e-2]
    # an option after the numbers is still an option
    args = parser.parse_args(["sweep", "--target", "-2e-1", "0", "0.3", "--n", "5"])
    assert args.target == ["-2e-1", "0", "0.3"] and args.n == 5


def test_fk_output_as_target(capsys):
    # FK output is full of tiny exponent-form numbers; the target runs as given
    code, out, err = run(
        capsys, "sweep", "--target", "-2e-1", "-2.7e-16", "0.3", "--n", "40", "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["target"] == [-0.2, -2.7e-16, 0.3] and d["points"] > 0 and d["max_residual"] < 1e-12


def test_robot_first_and_deprecated_option(capsys):
    code, out, err = run(capsys, "sweep", "dh5", "--n", "30", "--json")
    assert code == 0 and err == "" and json.loads(out)["robot"] == "dh5"
    code, out, err = run(capsys, "sweep", "--robot", "dh5", "--n", "30", "--json")
    assert code == 0 and json.loads(out)["robot"] == "dh5"
    assert err.count("\n") == 1 and "--robot is deprecated" in err
    code, _, err = run(capsys, "sweep", "panda", "--robot", "dh5")
    assert code == 2 and "invalid --robot 'dh5'" in err
    from smm_pin.cli.common import robot_name
    from smm_pin.cli.main import build_parser

    parser = build_parser()
    assert robot_name(parser.parse_args(["compare", "ur5"])) == "ur5"
    assert robot_name(parser.parse_args(["compare"])) == "dh5"
    assert robot_name(parser.parse_args(["compare", "--robot", "panda"])) == "panda"
    assert "deprecated" in capsys.readouterr().err


def test_unreachable_atlas_target_is_zero_points(capsys):
    code, out, err = run(
        capsys, "atlas", "dh5", "--target", "5", "5", "5", "--starts", "5", "--json"
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["points"] == 0 and d["complete"] is False and "unreachable" in d["empty_reason"]


def test_plot_of_an_empty_result_is_quiet(capsys, here, small_sweep):
    res = ManifoldSet.load(small_sweep)
    res.q, res.component = res.q[:0], res.component[:0]
    res.save(here / "empty.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning (matplotlib's legend one) fails
        code, out, err = run(capsys, "plot", "empty.npz", "--out", "e.png")
    assert code == 0 and err == "" and "0 of 0 points" in out
    assert (here / "e.png").stat().st_size > 0


def test_messages_are_plain():
    from smm_pin.exceptions import InvalidParameter, InvalidTarget, plain

    assert str(InvalidParameter("x", np.float64(1.0), "y")) == "invalid x 1.0: valid is y"
    assert plain((np.int64(3), np.float64(0.5))) == "(3, 0.5)"
    assert "np." not in str(InvalidTarget(np.array([1.0, 2.0]), "three numbers"))
