"""The analytic sweep: the paper's count, residuals, established component counts, degenerate
targets, the plugin API (recognition by kinematics, a user plugin), the CLI."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import smm_pin
from smm_pin.cli.main import main
from smm_pin.exceptions import InvalidParameter, InvalidTarget, NoPluginForRobot, SmmError
from smm_pin.sweep import (
    Dh5Plugin,
    Solutions,
    SweepPlugin,
    find_plugin,
    plugins,
    register_plugin,
    sweep,
    unregister_plugin,
)

from helpers import PAPER_TARGET, assert_finite

TOL = 1e-9  # position residual [m]


@pytest.fixture(scope="module")
def paper300(paper_task):
    return sweep(paper_task, n=300, cluster="grid")


def test_paper_count_and_result_type(paper300, dh5):
    assert paper300.points == 144_648  # the paper's Table 2
    assert paper300.method == "sweep" and paper300.robot == "dh5"
    assert paper300.q.shape == (144_648, 5) and paper300.joint_names == dh5.joint_names
    assert paper300.params == {"n": 300, "cluster": "grid", "refine": False, "plugin": "dh5"}
    assert paper300.info["swept_joints"] == ["joint4", "joint5"]
    assert paper300.info["valid_cells"] * 4 == 144_648
    q = assert_finite(paper300.q)
    assert q.min() >= -math.pi and q.max() < math.pi  # wrapped to [-pi, pi)


def test_residual_closed_form_on_all_and_pinocchio_on_a_sample(paper300, paper_task, rng):
    err = np.linalg.norm(Dh5Plugin().forward(paper300.q) - np.array(PAPER_TARGET), axis=1)
    assert err.max() <= TOL
    sample = paper300.q[rng.choice(paper300.points, 300, replace=False)]
    assert paper_task.errors(sample).max() <= TOL
    assert paper300.max_residual <= TOL


def test_seam_duplicates_are_kept(paper300):
    # q4 = -pi (first row) and q4 = +pi (last row, wrapped) give the same points, both kept
    seam = paper300.q[paper300.q[:, 3] == -math.pi]
    first, last = seam[: seam.shape[0] // 2], seam[seam.shape[0] // 2 :]
    assert seam.shape[0] > 0 and np.allclose(first, last, atol=1e-12)


def test_points_are_in_grid_order(paper300):
    q4, q5 = paper300.q[:, 3], paper300.q[:, 4]
    axis = smm_pin.wrap_to_pi(np.linspace(-math.pi, math.pi, 300))
    row = np.searchsorted(np.unique(axis), q4)
    assert np.all(np.diff(np.where(q4 == -math.pi, 0, row)[: paper300.points // 2]) >= 0)
    assert np.isin(q5, axis).all()


# Established counts (grid graph; identical at N = 300, 1000 and 3000, see the report):
COUNTS = [
    (PAPER_TARGET, 2),
    ((0.5, 0.0, 0.2), 2),
    ((0.6, 0.3, -0.2), 2),
    ((0.8, 0.1, 0.3), 2),
    ((0.2, 0.1, 0.05), 2),
    ((0.1, 0.1, 0.6), 1),
    ((0.05, 0.0, 0.9), 1),
    ((0.3, 0.2, 0.1), 1),  # through a' = 0: joined at the junctions
    ((0.3, 0.0, 0.0), 1),  # through a' = 0
]


@pytest.mark.parametrize(("target", "count"), COUNTS)
def test_established_component_counts_n300_n1000(dh5, target, count):
    task = smm_pin.PositionTask(dh5, target)
    for n in (300, 1000):
        r = sweep(task, n=n)
        assert r.n_components == count, (target, n, r.component_sizes)
        assert r.component_sizes == sorted(r.component_sizes, reverse=True)


def test_paper_count_stable_at_n3000_and_fragments_are_noise(paper_task):
    r = sweep(paper_task, n=3000, check="sample")
    assert r.n_components == 2
    # two isolated 4-point cells (a neck of the large component thinner than the grid)
    assert 0 < r.summary()["noise_points"] <= 16
    assert r.info["noise_components"] >= 1
    sizes = np.array(r.component_sizes) / r.points
    assert np.allclose(sizes, [0.82, 0.18], atol=0.01)  # same split as at N = 300


def test_dbscan_agrees_with_the_grid_graph(dh5):
    task = smm_pin.PositionTask(dh5, (0.8, 0.1, 0.3))
    db = sweep(task, n=300, cluster="dbscan", refine=True)
    grid = sweep(task, n=300, cluster="grid", refine=True)
    assert db.n_components == grid.n_components == 2
    assert np.array_equal(db.component, grid.component)


def test_cluster_none_labels_everything_zero(paper_task):
    r = sweep(paper_task, n=50, cluster="none")
    assert np.all(r.component == 0)


def test_base_axis_is_a_clear_error(dh5):
    task = smm_pin.PositionTask(dh5, (0.0, 0.0, 0.3))
    with pytest.raises(InvalidTarget, match="base axis"):
        sweep(task)


def test_unreachable_is_empty_with_a_reason(dh5):
    r = sweep(smm_pin.PositionTask(dh5, (1.2, 0.0, 0.3)), n=50)
    assert r.points == 0 and r.n_components == 0
    assert r.info["empty_reason"].startswith("unreachable")
    assert r.summary()["empty_reason"]


def test_target_through_a_prime_zero_warns_and_has_junctions(dh5):
    r = sweep(smm_pin.PositionTask(dh5, (0.3, 0.2, 0.1)), n=300)
    assert r.info["junctions"] == 4 and "a' = 0" in r.info["warnings"][0]
    assert r.info["junction_joins"] > 0
    assert not Dh5Plugin().junctions(np.array(PAPER_TARGET))  # 16 z^2 > 1 at the paper target


def test_a_prime_zero_cells_are_invalid_not_nan():
    plug = Dh5Plugin()
    # a' = 1 + cos q4 + cos(q4 + q5) = 0 at q4 = q5 = 2 pi / 3
    sol = plug.solve(np.array([0.3, 0.2, 0.1]), np.array([[2 * math.pi / 3, 2 * math.pi / 3]]))
    assert sol.valid.shape == (1, 4)
    assert not sol.valid.any() or np.all(np.isfinite(sol.q[sol.valid]))


def test_no_plugin_for_robot():
    ur5 = smm_pin.load_robot("ur5")
    with pytest.raises(NoPluginForRobot, match="plugins: dh5"):
        sweep(smm_pin.PositionTask(ur5, (0.4, 0.0, 0.4)))
    assert find_plugin(ur5) is None and "dh5" in plugins()


def test_plugin_recognises_dh5_by_kinematics(tmp_path, dh5):
    text = dh5.urdf.replace('name="dh5"', 'name="some_arm"', 1)
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    robot = smm_pin.load_robot(str(path), frame="ee")
    assert find_plugin(robot).name == "dh5"
    r = sweep(smm_pin.PositionTask(robot, PAPER_TARGET), n=300, cluster="none")
    assert r.points == 144_648 and r.robot == str(path)
    # another link length: not the dh5 closed form
    other = tmp_path / "other.urdf"
    other.write_text(Path(path).read_text().replace('xyz="0.25 0 0"', 'xyz="0.3 0 0"', 1))
    assert find_plugin(smm_pin.load_robot(str(other), frame="ee")) is None


@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"n": 1}, "n"),
        ({"n": 300.0}, "n"),
        ({"cluster": "kmeans"}, "cluster"),
        ({"refine": "yes"}, "refine"),
        ({"noise_fraction": 2.0}, "noise_fraction"),
        ({"eps": -1.0}, "eps"),
        ({"check": "some"}, "check"),
    ],
)
def test_bad_options(paper_task, options, name):
    with pytest.raises(InvalidParameter) as err:
        sweep(paper_task, **options)
    assert err.value.name == name and isinstance(err.value, SmmError)


def test_dbscan_refuses_too_many_points(paper_task, monkeypatch):
    from smm_pin.sweep import driver

    monkeypatch.setattr(driver, "DBSCAN_MAX_POINTS", 1000)
    with pytest.raises(InvalidParameter, match="grid or none"):
        sweep(paper_task, n=100, cluster="dbscan")


# -- a user plugin: a planar 4R arm (links 0.3 m), q3 and q4 swept, two branches --------
A = 0.3


class Planar4R(SweepPlugin):
    name = "planar4r-test"
    n_joints = 4
    swept = (2, 3)
    n_branches = 2
    folds = (((0, 1),),)

    def forward(self, q):
        q = np.atleast_2d(q)
        ang = np.cumsum(q, axis=1)
        x = A * np.cos(ang).sum(axis=1)
        y = A * np.sin(ang).sum(axis=1)
        return np.stack([x, y, np.zeros_like(x)], axis=1)

    def solve(self, target, params):
        params = np.atleast_2d(params)
        q3, q4 = params[:, 0], params[:, 1]
        v = A + A * np.exp(1j * q3) + A * np.exp(1j * (q3 + q4))  # links 2-4 in link 2's frame
        lv, gamma = np.abs(v), np.angle(v)
        p = complex(target[0], target[1])
        c = (abs(p) ** 2 - A * A - lv * lv) / (2 * A * lv)
        margin = 1.0 - c * c
        ok = (margin >= 0) & (abs(target[2]) < 1e-12)
        s = np.sqrt(np.clip(margin, 0, None))
        q = np.full((params.shape[0], 2, 4), np.nan)
        for b, sign in enumerate((1.0, -1.0)):
            q2p = np.arctan2(sign * s, c)
            q1 = np.angle(p) - np.arctan2(lv * np.sin(q2p), A + lv * np.cos(q2p))
            q[:, b] = np.stack([q1, q2p - gamma, q3, q4], axis=1)
        q = smm_pin.wrap_to_pi(q)
        return Solutions(q, np.repeat(ok[:, None], 2, axis=1), margin[:, None])


@pytest.fixture
def planar():
    rows = [smm_pin.DHRow(a=A, alpha=0.0) for _ in range(4)]
    robot = smm_pin.Robot.from_urdf_string(smm_pin.dh_to_urdf(rows, "planar4"), frame="ee")
    plugin = register_plugin(Planar4R())
    yield robot
    unregister_plugin(plugin.name)


def test_user_plugin_sweep(planar):
    task = smm_pin.PositionTask(planar, (0.5, 0.3, 0.0))
    assert find_plugin(planar).name == "planar4r-test"
    r = sweep(task, n=200)
    assert r.points > 0 and r.params["plugin"] == "planar4r-test"
    assert task.errors(r.q[:: max(1, r.points // 200)]).max() <= TOL
    assert r.max_residual <= TOL
    assert r.n_components == 1  # the two elbow branches meet on the fold


def test_user_plugin_with_joint_limits(planar):
    rows = [smm_pin.DHRow(a=A, alpha=0.0, lower=-1.0, upper=1.0)] + [
        smm_pin.DHRow(a=A, alpha=0.0) for _ in range(3)
    ]
    robot = smm_pin.Robot.from_urdf_string(smm_pin.dh_to_urdf(rows, "planar4l"), frame="ee")
    r = sweep(smm_pin.PositionTask(robot, (0.5, 0.3, 0.0)), n=200)
    free = sweep(smm_pin.PositionTask(planar, (0.5, 0.3, 0.0)), n=200)
    assert 0 < r.points < free.points
    assert np.all(np.abs(r.q[:, 0]) <= 1.0 + 1e-12)


def test_register_rejects_bad_plugins():
    with pytest.raises(InvalidParameter):
        register_plugin(object())

    class Bad(Planar4R):
        name = "bad"
        swept = (2, 7)

    with pytest.raises(InvalidParameter, match="swept"):
        register_plugin(Bad())


# -- command line --------------------------------------------------------------------------
def run_cli(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_json_default_target(capsys, tmp_path):
    out_file = tmp_path / "s.npz"
    code, out, err = run_cli(capsys, "sweep", "--json", "--out", str(out_file))
    d = json.loads(out)
    assert code == 0 and d["points"] == 144_648 and d["components"] == 2
    assert d["method"] == "sweep" and d["target"] == list(PAPER_TARGET) and d["n"] == 300
    assert err == ""
    back = smm_pin.ManifoldSet.load(out_file)
    assert back.points == 144_648 and back.n_components == 2


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["sweep", "--target", "0", "0", "0.3"], "base axis"),
        (["sweep", "--robot", "ur5", "--target", "0.4", "0", "0.4"], "no sweep plugin"),
        (["sweep", "--robot", "panda", "--target", "0.4", "0", "0.4"], "task kind"),
        (["sweep", "--n", "0"], "must be"),
    ],
)
def test_cli_bad_input_exit_2(capsys, argv, needle):
    try:
        code, _, err = run_cli(capsys, *argv)
    except SystemExit as exc:
        code, err = exc.code, capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_cli_unreachable_exit_0(capsys):
    code, out, _ = run_cli(capsys, "sweep", "--target", "2", "0", "0", "--n", "50", "--json")
    d = json.loads(out)
    assert code == 0 and d["points"] == 0 and "unreachable" in d["empty_reason"]


def test_progress_bar_goes_to_stderr(capsys, paper_task):
    sweep(paper_task, n=100, progress=True, chunk_cells=1000)
    out = capsys.readouterr()
    assert out.out == ""
