"""The hybrid method and the comparison command (CA finder, and on a robot without a plugin)."""

import json

import numpy as np
import pytest

import smm_pin
from smm_pin.cli.main import main
from smm_pin.finder import find_components, sweep_applies
from smm_pin.hybrid import hybrid

Q_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.fixture(scope="module")
def panda_axis(panda):
    tool = panda.frame_placement(Q_READY)
    return smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])


@pytest.fixture(scope="module")
def panda_x_axis(panda):
    """The tool x axis: joint 7 moves it, so ssik's sweep of it is not complete."""
    tool = panda.frame_placement(Q_READY)
    return smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 0]], tool_axis="x")


def test_finder_choice(paper_task, panda_axis, panda_x_axis, monkeypatch):
    assert sweep_applies(paper_task)
    # the ssik plugin solves pose and axis tasks (the analytic extra is a test dependency)
    # and is a proven complete finder for pose tasks and for axis tasks about joint 7's
    # axis (the tool z axis); auto uses CA for the tool x axis
    assert sweep_applies(panda_axis)
    assert sweep_applies(panda_x_axis, complete=False) and not sweep_applies(panda_x_axis)
    pose = smm_pin.PoseTask(panda_axis.robot, panda_axis.robot.frame_placement(Q_READY))
    assert sweep_applies(pose, complete=False) and sweep_applies(pose)
    assert not sweep_applies(smm_pin.PositionTask(panda_axis.robot, [0.3, 0.0, 0.5]))
    monkeypatch.setattr("smm_pin.sweep.ssik.arms.ssik_available", lambda: False)
    assert not sweep_applies(smm_pin.AxisTask(smm_pin.load_robot("panda"), [0.3, 0, 0.5, 0, 0, -1]))
    with pytest.raises(smm_pin.InvalidParameter, match="finder"):
        find_components(paper_task, "dbscan")
    with pytest.raises(smm_pin.InvalidParameter, match="complete"):
        sweep_applies(paper_task, complete=1)


def test_complete_task_kinds(paper_task, panda_x_axis):
    """A plugin is a complete finder only for its stated kinds (default: all it solves),
    and a bound plugin may narrow them for its task."""
    from smm_pin.sweep import find_plugin, sweep

    dh5 = find_plugin(paper_task.robot)
    assert dh5.complete_task_kinds is None and dh5.is_complete_finder("position")
    ssik = find_plugin(panda_x_axis.robot)
    assert ssik.is_complete_finder("pose") and ssik.is_complete_finder("axis")
    assert not ssik.bind(panda_x_axis).is_complete_finder("axis")
    r = sweep(panda_x_axis, n=40)  # the sweep still runs, and says it is not complete
    assert r.points > 0 and r.info["complete"] is False
    assert "not proven a complete finder for axis" in r.info["incomplete_reason"]
    found = find_components(panda_x_axis, "auto", ca_cell=0.4)
    assert found.method == "ca"
    found = find_components(paper_task, "auto")  # dh5: complete for position tasks
    assert (
        found.method == "sweep" and found.info["complete"] and "incomplete_reason" not in found.info
    )


def test_hybrid_on_panda_uses_ca_and_agrees(panda_axis):
    r = hybrid(panda_axis, finder="ca", ca_cell=0.4, sigma=0.5)
    assert r.method == "hybrid" and r.params["finder"] == "ca"
    assert r.n_components == r.info["finder_components"] == 3
    assert r.info["disagreements"] == []
    assert panda_axis.errors(r.q).max() <= 1e-10
    assert panda_axis.robot.within_limits(r.q).all()
    assert "chart_edges" in r.arrays


def test_hybrid_cli_json(capsys, tmp_path):
    out = tmp_path / "h.npz"
    code = main(["hybrid", "dh5", "--sigma", "0.45", "--out", str(out), "--json"])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["method"] == "hybrid" and s["components"] == 2
    assert smm_pin.ManifoldSet.load(out).n_components == 2


def test_compare_cli_without_plugin_runs_atlas_and_ca(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr("smm_pin.sweep.ssik.arms.ssik_available", lambda: False)
    target = ["0.307", "0", "0.487", "0", "0", "-1"]
    report = tmp_path / "r.md"
    code = main(
        [
            "compare",
            "--robot",
            "panda",
            "--task",
            "axis",
            "--target",
            *target,
            "--ca-cell",
            "0.4",
            "--json",
            "--report",
            str(report),
        ]
    )
    s = json.loads(capsys.readouterr().out)
    assert {r["method"] for r in s["rows"]} == {"ca", "atlas", "hybrid"}
    assert s["reference"] == "ca"
    assert s["agree"] and code == 0
    assert all(r["paper_s"] is None for r in s["rows"])  # the paper's figures are for dh5 only
    assert "| ca |" in report.read_text()


def test_compare_bad_repeat_is_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["compare", "--repeat", "0"])
    assert exc.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
