"""Everything around the planner (issue 22): the tool-path CSV reader, step bounds, the
local baseline tracker, ``smm plan`` (exit codes, JSON, the plan file), and ``smm plot`` /
``smm animate --html`` on a plan.

The robot is a yaw + planar 3R arm (links 0.35 m, joints 2–4 limited to ±1.7 rad): one
degree of redundancy for a position task, self-motions in closed form, and a tool line
on which the local tracker runs into joint limits from most starts.
"""

from __future__ import annotations

import json
import math
import os
import sys
import zipfile

import numpy as np
import pytest

import smm_pin
from smm_pin.cli.main import main
from smm_pin.exceptions import SmmError, ToolPathError
from smm_pin.kinematics.newton import project
from smm_pin.kinematics.tasks import TASK_KINDS
from smm_pin.motion.baseline import DRIFT_LOOPS, track
from smm_pin.motion.steps import step_bounds
from smm_pin.motion.toolpath import COLUMNS, parse_tool_path, read_tool_path

LINK = 0.35
LIMIT = 1.7
TOL = 1e-9


def yaw3r_urdf(limit: float = LIMIT) -> str:
    rows = [smm_pin.DHRow(a=0.0, alpha=math.pi / 2, d=0.3, lower=-2.8, upper=2.8)]
    rows += [smm_pin.DHRow(a=LINK, alpha=0.0, lower=-limit, upper=limit) for _ in range(3)]
    return smm_pin.dh_to_urdf(rows, "yaw3r")


@pytest.fixture(scope="module")
def arm_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("arm") / "yaw3r.urdf"
    path.write_text(yaw3r_urdf())
    return path


@pytest.fixture(scope="module")
def arm(arm_file):
    return smm_pin.load_robot(str(arm_file), frame="ee")


def line_waypoints(k: int = 56) -> np.ndarray:
    """A straight tool line from far to near (0.6 m, about 1.1 cm between waypoints)."""
    x = np.linspace(0.85, 0.25, k)
    return np.stack([x, np.full(k, 0.1), np.full(k, 0.25)], axis=1)


def circle_waypoints(robot, q0, radius: float = 0.1, k: int = 80) -> np.ndarray:
    """A vertical tool circle through FK(q0), ``k`` waypoints, not repeating the first."""
    p0 = robot.frame_position(q0)
    th = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    return p0 + radius * np.stack([np.cos(th) - 1.0, np.zeros(k), np.sin(th)], axis=1)


def write_csv(path, waypoints, header="x,y,z", times=None) -> str:
    lines = [header + (",t" if times is not None else "")]
    for k, w in enumerate(waypoints):
        row = ",".join(f"{v:.12g}" for v in w)
        lines.append(row + (f",{times[k]:.12g}" if times is not None else ""))
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def run_cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


# -- the CSV reader -------------------------------------------------------------------------


def test_reader_column_order_whitespace_comments_and_times():
    text = "# a tool path\n\n  Z , t,x ,Y\n 0.3, 0, 0.1 , 0.2\n\n0.6,0.5,0.4,0.5\n"
    tp = parse_tool_path(text, task="position")
    assert tp.kind == "position" and tp.n_waypoints == 2
    np.testing.assert_array_equal(tp.waypoints, [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    np.testing.assert_array_equal(tp.times, [0.0, 0.5])
    assert parse_tool_path(text).kind == "position"  # the header names the kind


def test_reader_infers_pose_and_axis_and_normalises_the_axis():
    pose = parse_tool_path("yaw,pitch,roll,x,y,z\n3,2,1,0,0,0\n6,5,4,1,1,1\n")
    assert pose.kind == "pose" and pose.waypoints[0].tolist() == [0, 0, 0, 1, 2, 3]
    axis = parse_tool_path("x,y,z,dx,dy,dz\n0,0,0,0,0,2\n1,1,1,3,4,0\n")
    assert axis.kind == "axis"
    np.testing.assert_allclose(axis.waypoints[:, 3:], [[0, 0, 1], [0.6, 0.8, 0]], atol=1e-15)
    assert set(COLUMNS) == set(TASK_KINDS)


@pytest.mark.parametrize(
    ("text", "task", "needle"),
    [
        ("x,y\n1,2\n3,4\n", "position", "missing column(s) z"),
        ("x,y,z,roll\n1,2,3,4\n1,2,3,4\n", None, "fit no task kind"),
        ("x,y,z,speed\n1,2,3,4\n1,2,3,4\n", None, "unknown column 'speed'"),
        ("x,y,x,z\n1,2,3,4\n1,2,3,4\n", None, "column 'x' appears twice"),
        ("x,,z\n1,2,3\n1,2,3\n", None, "column 2 has no name"),
        ("1,2,3\n4,5,6\n7,8,9\n", None, "not a header"),
        ("x,y,z\n1,2,3\n4,5,6\n", "pose", "missing column(s) roll,pitch,yaw for --task pose"),
        ("x,y,z,dx,dy,dz\n1,2,3,0,0,1\n1,2,3,0,0,1\n", "pose", "dx,dy,dz not used by a pose"),
        ("x,y,z\n1,2,nan\n1,2,3\n", None, "row 2, column z): 'nan' is not finite"),
        ("x,y,z\n1,2,3\n1,inf,3\n", None, "row 3, column y): 'inf' is not finite"),
        ("x,y,z\n1,2,3\n1,two,3\n", None, "row 3, column y): 'two' is not a number"),
        ("x,y,z\n1,2,3\n1,2\n", None, "row 3): 2 values for 3 columns"),
        ("x,y,z\n1,2,3\n", None, "1 waypoint row(s)"),
        ("x,y,z\n", None, "0 waypoint row(s)"),
        ("x,y,z,dx,dy,dz\n1,2,3,0,0,1\n1,2,3,0,0,0\n", None, "row 3): the axis direction"),
        ("x,y,z,t\n1,2,3,0\n1,2,3,1\n1,2,3,1\n", None, "row 4, column t): t = 1 s"),
        ("x,y,z,t\n1,2,3,2\n1,2,3,1\n", None, "does not come after"),
        ("", None, "the file is empty"),
        ("# only a comment\n\n", None, "the file is empty"),
    ],
)
def test_reader_refuses_bad_contents(text, task, needle):
    with pytest.raises(ToolPathError) as err:
        parse_tool_path(text, source="p.csv", task=task)
    msg = str(err.value)
    assert needle in msg and "'p.csv'" in msg
    assert isinstance(err.value, SmmError) and isinstance(err.value, ValueError)


def test_reader_refuses_bad_files(tmp_path):
    cases = {
        tmp_path / "missing.csv": "no such file",
        tmp_path: "it is a folder",
    }
    binary = tmp_path / "bin.csv"
    binary.write_bytes(b"x,y,z\n\x00\x01\x02\n")
    cases[binary] = "binary file"
    latin = tmp_path / "latin.csv"
    latin.write_bytes("x,y,z\n1,2,3\n1,2,\xe9\n".encode("latin-1"))
    cases[latin] = "not UTF-8"
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    cases[empty] = "the file is empty"
    for path, needle in cases.items():
        with pytest.raises(ToolPathError, match=needle) as err:
            read_tool_path(path)
        assert str(path) in str(err.value)
    bom = tmp_path / "bom.csv"
    bom.write_bytes("\ufeffx,y,z\n1,2,3\n4,5,6\n".encode())
    assert read_tool_path(bom).n_waypoints == 2


# -- step bounds -------------------------------------------------------------------------------


def test_step_bounds_are_min_of_max_step_and_velocity_times_dt(panda, dh5):
    times = np.array([0.0, 0.01, 0.1, 0.12])
    b = step_bounds(panda, 4, max_step=0.1, times=times)
    v = np.asarray(panda.model.velocityLimit)  # 2.175 and 2.61 rad/s in the Panda URDF
    dt = np.diff(times)
    expected = np.array([[min(0.1, vj * d) for vj in v] for d in dt])
    np.testing.assert_allclose(b.bounds, expected, rtol=0, atol=1e-15)
    assert b.velocity_limited and b.uniform == pytest.approx(2.175 * 0.01)
    cyc = step_bounds(panda, 4, max_step=0.1, times=times, cyclic=True)
    assert cyc.bounds.shape == (4, 7)
    np.testing.assert_allclose(cyc.bounds[-1], expected[0])  # the closing step: smallest Δt
    assert not step_bounds(panda, 4, max_step=0.1).velocity_limited  # no times
    # dh5 gives no velocity limits (0 in its URDF): times change nothing
    plain = step_bounds(dh5, 4, max_step=0.1, times=times)
    assert not plain.velocity_limited and np.all(plain.bounds == 0.1)


# -- the baseline tracker ------------------------------------------------------------------------


def _on_path(robot, waypoints, q):
    return max(smm_pin.PositionTask(robot, w).error(x) for w, x in zip(waypoints, q, strict=False))


def test_tracker_finishes_a_short_line_within_the_bounds(arm):
    q0 = np.array([0.1, 0.5, 0.8, 0.6])
    p0 = arm.frame_position(q0)
    wp = p0 + np.linspace(0, 0.05, 11)[:, None] * np.array([1.0, 0.0, -0.5])
    t = track(arm, "position", wp, start=q0 * 1.0, max_step=0.1)
    assert t.finished and t.failed_at is None and t.q.shape == (11, 4)
    assert _on_path(arm, wp, t.q) <= TOL
    steps = np.abs(arm.delta(t.q[1:], t.q[:-1]))
    assert steps.max() <= 0.1 and t.max_step_taken == pytest.approx(steps.max())
    assert t.length == pytest.approx(np.linalg.norm(arm.delta(t.q[1:], t.q[:-1]), axis=1).sum())
    assert bool(np.all(arm.within_limits(t.q)))


def test_tracker_reports_a_needed_jump_and_a_joint_limit(arm):
    wp = line_waypoints()
    start = project(smm_pin.PositionTask(arm, wp[0]), [0.1, -0.7, 0.5, 1.0], tol=1e-12).q
    jump = track(arm, "position", wp, start=start, max_step=1e-4)
    assert not jump.finished and jump.failed_at == 1 and "needs a jump" in jump.failure
    assert len(jump.q) == 1  # only the start: the failed step is not taken
    limit = track(arm, "position", wp, start=start, max_step=0.1)
    assert not limit.finished and "joint limit" in limit.failure
    k = limit.failed_at
    assert 1 <= k < len(wp) and len(limit.q) == k and f"waypoint {k}:" in limit.failure
    # independently: the pseudo-inverse step to waypoint k leaves the limits
    nxt = project(smm_pin.PositionTask(arm, wp[k]), limit.q[-1], tol=1e-12).q
    assert np.max(np.abs(nxt[1:])) > LIMIT
    assert bool(np.all(arm.within_limits(limit.q))) and _on_path(arm, wp, limit.q) <= TOL


def test_tracker_drift_on_a_closed_circle_matches_an_independent_tracker(arm):
    q0 = np.array([0.3, 0.5, 0.8, 0.6])
    wp = circle_waypoints(arm, q0, radius=0.1, k=80)
    t = track(arm, "position", wp, start=q0, max_step=0.1, cyclic=True)
    assert t.finished and t.loops_completed == DRIFT_LOOPS and len(t.drift) == DRIFT_LOOPS
    q, ref = q0.copy(), []
    order = [*range(1, len(wp)), 0]
    for _ in range(DRIFT_LOOPS):
        for k in order:
            for _ in range(40):
                placement, jac = arm.frame_jacobian(q)
                f = placement.translation - wp[k]
                if np.linalg.norm(f) < 1e-13:
                    break
                q = q - np.linalg.pinv(jac[:3]) @ f
        ref.append(float(np.linalg.norm(arm.delta(q, q0))))
    np.testing.assert_allclose(t.drift, ref, rtol=1e-6, atol=1e-10)
    assert t.drift_after(1) > 1e-4  # it does not come back
    assert t.drift_after(DRIFT_LOOPS) > 5 * t.drift_after(1)
    d = t.to_dict()
    assert d["drift_1"] == t.drift[0] and d["drift_10"] == t.drift[-1]


def test_tracker_on_a_still_tool_has_no_drift_and_no_start_is_reported(arm):
    q0 = np.array([0.3, 0.5, 0.8, 0.6])
    still = np.repeat(arm.frame_position(q0)[None, :], 5, axis=0)
    t = track(arm, "position", still, start=q0, cyclic=True)
    assert t.finished and t.length == 0.0 and max(t.drift) == 0.0
    far = np.array([[3.0, 0.0, 0.3], [3.0, 0.1, 0.3]])  # beyond the reach of 1.05 m
    t = track(arm, "position", far)
    assert not t.finished and t.failed_at == 0 and t.start is None and "no start" in t.failure


# -- smm plan: bad input -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("contents", "extra", "needle"),
    [
        ("x,y\n1,2\n3,4\n", [], "missing column(s) z"),
        ("x,y,z\n0.5,0.1,0.25\n", [], "1 waypoint row(s)"),
        ("x,y,z\n0.5,0.1,nan\n0.5,0.1,0.2\n", [], "'nan' is not finite"),
        ("x,y,z\n0.5,0.1,0.2\n0.5,0.1,0.25\n", ["--task", "pose"], "for --task pose"),
        ("x,y,z\n0.5,0.1,0.2\n0.5,0.1,0.25\n", ["--start", "0", "0"], "invalid --start"),
        ("x,y,z\n0.5,0.1,0.2\n0.5,0.1,0.25\n", ["--max-step", "0"], "must be a finite number"),
    ],
)
def test_plan_cli_bad_input_exits_2_with_one_line(
    capsys, tmp_path, arm_file, contents, extra, needle
):
    csv = tmp_path / "p.csv"
    csv.write_text(contents)
    with pytest.raises(SystemExit) as exc:
        sys.exit(main(["plan", str(arm_file), "--frame", "ee", "--path", str(csv), *extra]))
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_plan_cli_refuses_to_write_over_its_input(capsys, tmp_path, arm_file):
    csv = tmp_path / "p.csv"
    write_csv(csv, line_waypoints(4))
    code, _, err = run_cli(capsys, "plan", arm_file, "--frame", "ee", "--path", csv, "--out", csv)
    assert code == 2 and "the command's input" in err and len(err.strip().splitlines()) == 1
    code, _, err = run_cli(capsys, "plan", arm_file, "--path", csv, "--out", tmp_path)
    assert code == 2 and "folder" in err
    fifo, link = tmp_path / "fifo", tmp_path / "link.npz"
    os.mkfifo(fifo)
    link.symlink_to(tmp_path / "elsewhere.npz")
    for out, needle in ((fifo, "not a regular file"), (link, "symbolic link")):
        code, _, err = run_cli(capsys, "plan", arm_file, "--path", csv, "--out", out)
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1
    assert csv.read_text().startswith("x,y,z")  # untouched
    assert not (tmp_path / "elsewhere.npz").exists()


def test_cost_choices_match_the_planner():
    from smm_pin.cli.plan import COST_CHOICES
    from smm_pin.motion.plan import COSTS

    assert tuple(COST_CHOICES) == tuple(COSTS)


# -- smm plan with the planner (issue 22's core) -----------------------------------------------
# The arm of tests/plan_reference.py (yaw + planar 3R, links 0.5, 0.4, tool 0.3) with its
# sweep plugin, so that the planner samples each waypoint with the quick complete finder.


@pytest.fixture(scope="module")
def ref_arm(tmp_path_factory):
    """The reference arm with j2–j4 limited to ±1.5 rad, as a URDF file; plugin registered."""
    import plan_reference as ref

    from smm_pin.sweep import register_plugin, unregister_plugin

    path = tmp_path_factory.mktemp("ref") / "yaw3r_ref.urdf"
    path.write_text(ref.arm_urdf(limits=(1.5, 1.5, 1.5)))
    free = path.with_name("yaw3r_free.urdf")
    free.write_text(ref.arm_urdf())
    plugin = register_plugin(ref.Yaw3RPlugin())
    yield path, free
    unregister_plugin(plugin.name)


def ref_dh_urdf(limit: float = 2.8) -> str:
    """The reference arm's kinematics from a DH table: the same FK, with drawn links."""
    rows = [smm_pin.DHRow(a=0.0, alpha=math.pi / 2, d=0.3)]
    rows += [smm_pin.DHRow(a=a, alpha=0.0, lower=-limit, upper=limit) for a in (0.5, 0.4, 0.3)]
    return smm_pin.dh_to_urdf(rows, "yaw3r_dh")


def ref_line(k: int = 18) -> np.ndarray:
    """A straight tool line of 0.45 m (2.6 cm between waypoints)."""
    a, b = np.array([1.0, 0.1, 0.6]), np.array([0.55, 0.1, 0.6])
    return a + np.linspace(0.0, 1.0, k)[:, None] * (b - a)


def ref_circle(k: int = 20) -> np.ndarray:
    th = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    return np.column_stack(
        [0.65 + 0.12 * np.cos(th), 0.1 + 0.06 * np.sin(th), 0.8 + 0.12 * np.sin(th)]
    )


@pytest.fixture(scope="module")
def line_plan(tmp_path_factory, ref_arm):
    """``smm plan`` on the tool line from a fixed start where the local tracker fails."""
    urdf, _ = ref_arm
    robot = smm_pin.load_robot(str(urdf), frame="ee")
    d = tmp_path_factory.mktemp("plan")
    wp = ref_line()
    first = smm_pin.PositionTask(robot, wp[0])
    start = project(first, [0.1, 0.72, -0.39, -0.9], tol=1e-12).q
    csv = write_csv(d / "line.csv", wp, times=0.2 * np.arange(len(wp)))
    out = d / "line.npz"
    argv = ["plan", str(urdf), "--frame", "ee", "--task", "position", "--path", csv]
    argv += ["--start", *[repr(float(v)) for v in start], "--out", str(out), "--json"]
    code = main(argv)
    return code, out, wp, start, d, robot


def test_plan_file_fields_and_the_fixed_start_where_the_tracker_fails(line_plan):
    code, out, wp, start, _, robot = line_plan
    assert code == 0 and out.is_file()
    with np.load(out, allow_pickle=False) as npz:  # a result file: no pickle
        assert {"q", "component", "meta", "waypoints", "tool_path", "times"} <= set(npz.files)
        q = npz["q"]
        segments = npz["component"]
        meta = json.loads(str(npz["meta"]))
    info = meta["info"]
    for key in (
        "feasible",
        "cost",
        "waypoints",
        "cyclic",
        "max_step",
        "resolution",
        "components_per_waypoint",
        "component_changes",
        "seconds",
        "baseline",
    ):
        assert key in info, key
    assert meta["method"] == "plan" and info["kind"] == "plan"
    assert info["waypoints"] == len(wp) and len(info["tool_path"]) == len(wp)
    np.testing.assert_allclose(info["tool_path"], wp, atol=1e-12)
    # the plan: feasible, valid (task, start, step bound, limits), checked here
    assert info["feasible"] is True, info["infeasible_reason"]
    assert q.shape == (len(wp), 4) and segments.shape == (len(wp),)
    assert _on_path(robot, wp, q) <= TOL
    np.testing.assert_allclose(q[0], start, atol=1e-9)
    assert np.abs(robot.delta(q[1:], q[:-1])).max() <= info["max_step"] * (1 + 1e-9)
    assert bool(np.all(robot.within_limits(q)))
    length = float(np.linalg.norm(robot.delta(q[1:], q[:-1]), axis=1).sum())
    assert info["cost"] == pytest.approx(length, rel=1e-9)
    # the tracker from the same start runs into a joint limit
    base = info["baseline"]
    assert base["finished"] is False and "joint limit" in base["failure"]
    assert base["start_source"] == "fixed" and base["failed_at"] >= 1
    # the URDF's velocity limits (1 rad/s) × Δt (0.2 s) are looser than --max-step 0.1
    assert meta["params"]["step_bounds"]["velocity_limited"] is False
    assert info["max_step"] == 0.1


def test_plan_text_output_shows_plan_and_baseline(capsys, line_plan):
    _, _, _, start, d, _ = line_plan
    urdf = line_plan[5].source
    argv = ["plan", urdf, "--frame", "ee", "--path", d / "line.csv", "--max-step", "0.1"]
    code, out, _ = run_cli(capsys, *argv, "--start", *[repr(float(v)) for v in start])
    assert code == 0
    assert "plan: feasible" in out and "baseline (local J⁺ tracker)" in out
    assert "failed at waypoint" in out and "joint limit" in out


def test_plot_and_animate_a_plan(capsys, line_plan):
    from PIL import Image

    _, out, wp, _, d, _ = line_plan
    png = d / "joints.png"
    code, text, err = run_cli(capsys, "plot", out, "--out", png, "--json")
    assert code == 0, err
    s = json.loads(text)
    assert s["waypoints"] == len(wp) and s["joints"] == 4 and s["baseline_frames"] >= 1
    assert Image.open(png).size == (800, 450)
    html = d / "plan.html"
    code, text, err = run_cli(capsys, "animate", out, "--html", html, "--json")
    assert code == 0, err
    assert json.loads(text)["frames"] == len(wp)
    page = html.read_text()
    assert '"kind": "plan"' in page and f'"tool_path_points": {len(wp)}' in page
    assert "red: tool path" in page and zipfile.is_zipfile(out)


def test_infeasible_plan_exits_0_and_has_nothing_to_draw(capsys, tmp_path, ref_arm):
    wp = ref_line()
    wp[10] = [3.0, 0.1, 0.6]  # beyond the reach of 1.2 m: waypoint 10 is unreachable
    csv = write_csv(tmp_path / "far.csv", wp)
    out = tmp_path / "far.npz"
    argv = ["plan", ref_arm[0], "--frame", "ee", "--path", csv, "--out", out, "--json"]
    code, text, err = run_cli(capsys, *argv)
    assert code == 0, err
    s = json.loads(text)
    assert s["feasible"] is False and s["infeasible_reason"].startswith("waypoint 10 ")
    assert s["components_per_waypoint"][10] == 0
    assert s["baseline"]["finished"] is False and s["baseline"]["failed_at"] <= 10
    for cmd in (
        ["plot", out, "--out", tmp_path / "f.png"],
        ["animate", out, "--html", tmp_path / "f.html"],
    ):
        code, _, err = run_cli(capsys, *cmd)
        assert code == 2 and "infeasible" in err and len(err.strip().splitlines()) == 1


def test_a_start_off_the_first_waypoint_exits_2(capsys, tmp_path, ref_arm):
    csv = write_csv(tmp_path / "line.csv", ref_line(4))
    argv = ["plan", ref_arm[0], "--frame", "ee", "--path", csv, "--start", "0", "0", "0", "0"]
    code, _, err = run_cli(capsys, *argv)
    assert code == 2 and "start" in err and len(err.strip().splitlines()) == 1


def test_cyclic_plan_returns_exactly_and_the_tracker_drift_is_reported(capsys, tmp_path, ref_arm):
    _, urdf = ref_arm
    robot = smm_pin.load_robot(str(urdf), frame="ee")
    wp = ref_circle()
    csv = write_csv(tmp_path / "circle.csv", wp)
    out = tmp_path / "circle.npz"
    argv = ["plan", urdf, "--frame", "ee", "--path", csv, "--cyclic", "--out", out, "--json"]
    code, text, err = run_cli(capsys, *argv)
    assert code == 0, err
    s = json.loads(text)
    assert s["feasible"] is True and s["cyclic"] is True
    for key in (
        "cost",
        "waypoints",
        "max_step",
        "resolution",
        "components_per_waypoint",
        "component_changes",
        "seconds",
        "infeasible_reason",
        "step_bounds",
    ):
        assert key in s, key
    assert s["waypoints"] == len(wp) and len(s["components_per_waypoint"]) == len(wp)
    assert s["infeasible_reason"] is None and s["resolution"] > 0 and s["seconds"] > 0
    q = smm_pin.ManifoldSet.load(out).q
    # the closing step (last → first waypoint) obeys the bound and counts in the cost
    steps = robot.delta(np.vstack([q[1:], q[:1]]), q)
    assert np.abs(steps).max() <= s["max_step"] * (1 + 1e-9)
    assert s["cost"] == pytest.approx(float(np.linalg.norm(steps, axis=1).sum()), rel=1e-9)
    assert _on_path(robot, wp, q) <= TOL
    # the tracker from the plan's start finishes each loop but comes back elsewhere
    base = s["baseline"]
    assert base["start_source"] == "plan" and base["finished"] is True
    np.testing.assert_allclose(base["start"], q[0], atol=1e-9)
    assert base["loops_completed"] == DRIFT_LOOPS
    assert base["drift_1"] > 1e-3 and base["drift_10"] > base["drift_1"]


def test_a_scene_travels_with_the_plan_file(capsys, tmp_path, ref_arm):
    """``--scene``: the plan keeps clear of the obstacle; the file and page carry the scene."""
    from smm_pin.viz.collision import collision_model_of

    urdf = tmp_path / "yaw3r_dh.urdf"  # the reference arm with collision cylinders
    urdf.write_text(ref_dh_urdf())
    scene = tmp_path / "scene.yaml"
    ball = "{name: ball, shape: sphere, radius: 0.1, pose: [0.45, -0.25, 0.75, 0, 0, 0]}"
    scene.write_text(f"obstacles:\n  - {ball}\n")
    csv = write_csv(tmp_path / "circle.csv", ref_circle())
    out = tmp_path / "circle.npz"
    argv = ["plan", urdf, "--frame", "ee", "--path", csv, "--cyclic", "--scene", scene]
    code, text, err = run_cli(capsys, *argv, "--no-self-collision", "--out", out, "--json")
    assert code == 0, err
    assert json.loads(text)["feasible"] is True
    plan = smm_pin.ManifoldSet.load(out)
    assert plan.info["collisions"]["scene"] == str(scene)
    clearance = plan.arrays["clearance"]
    assert clearance.shape == (plan.points,) and np.all(clearance > 0)
    assert clearance.min() < 0.5  # the ball is near the arm, so the check is not vacuous
    robot = plan.load_robot()  # rebuilt with the scene from the file
    assert robot.collisions is not None and bool(np.all(robot.feasible(plan.q)))
    assert collision_model_of(plan, robot) is not None  # the page draws the obstacles
    code, _, err = run_cli(capsys, "animate", out, "--html", tmp_path / "p.html")
    assert code == 0, err


def test_where_the_tracker_finishes_the_plan_is_feasible_and_no_longer(ref_arm):
    """A finished tracker run is a feasible route: the plan from its start must exist and
    cost at most 2 % more (the planner's stated accuracy), here checked independently."""
    from smm_pin.motion.plan import plan

    robot = smm_pin.load_robot(str(ref_arm[0]), frame="ee")
    wp = ref_line()
    start = project(smm_pin.PositionTask(robot, wp[0]), [0.1, -0.265, 0.734, 0.517]).q
    local = track(robot, "position", wp, start=start, max_step=0.1)
    assert local.finished, local.failure  # the witness
    result = plan(robot, "position", wp, max_step=0.1, start=start)
    assert result.feasible, result.infeasible_reason
    assert result.cost <= 1.02 * local.length, (result.cost, local.length)
    assert _on_path(robot, wp, result.q) <= TOL
