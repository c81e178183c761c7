"""The analytic (ssik) sweep of the Panda, checked against CA, frankik and Pinocchio FK.

Targets are FK of seeded random in-limit configurations. Independent checks:
the cellular automaton (numeric, complete over the box) for the component
count and the point sets both ways; frankik (a second closed-form Panda IK,
used only here) for the points at fixed q7; Pinocchio's FK for every point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import ISSUE_POSE, panda_pose_reference, random_reachable

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.cli.main import main
from smm_pin.matching import match_components
from smm_pin.neighbors import coverage_distance
from smm_pin.sweep import find_plugin, sweep

pytest.importorskip("ssik")

CA_CELL = 0.1
TOL = 1e-9


def random_pose_task(panda, seed: int) -> smm_pin.PoseTask:
    q = np.random.default_rng(seed).uniform(panda.lower, panda.upper)
    return smm_pin.PoseTask(panda, panda.frame_placement(q))


def check_points(task, result) -> None:
    """Every configuration satisfies the task (Pinocchio FK) and is inside the limits."""
    assert result.points > 0
    assert task.errors(result.q).max() <= TOL
    assert task.robot.within_limits(result.q, tol=1e-12).all()  # the filter allows 1e-12


def check_against_ca(task, result, ca) -> None:
    """Same component count, matched one to one, point sets within grid resolution."""
    assert ca.info["complete"]
    assert result.n_components == ca.n_components, (result.component_sizes, ca.component_sizes)
    matches, issues = match_components(result, ca, task.robot.periodic)
    assert issues == [] and len(matches) == ca.n_components
    n = task.robot.nq
    # a sweep point lies in an occupied cell, whose representative is within a diagonal
    assert coverage_distance(result.q, ca.q, task.robot.periodic).max() <= math.sqrt(n) * CA_CELL
    # a CA representative is on the manifold: the sweep covers it within its resolution
    return coverage_distance(ca.q, result.q, task.robot.periodic).max()


@pytest.mark.parametrize("seed", [1, 3, 4])
def test_panda_pose_components_match_ca(panda, seed):
    task = random_pose_task(panda, seed)
    assert find_plugin(panda).name == "ssik"
    result = sweep(task, n=300)
    check_points(task, result)
    assert result.info["complete"]
    assert "q7 axis" in result.info["complete_bound"]  # the bound it rests on, not the grid's
    ca = cellular_automata(task, cell=CA_CELL)
    assert check_against_ca(task, result, ca) <= 0.05


def test_pose_sweep_finds_a_piece_narrower_than_a_grid_step(panda):
    """At the issue pose one in-limit piece is 1.4e-3 rad of q7 wide (an N = 300 step is
    0.019): the sweep has it; 10 components, as frankik's closed form and the CA."""
    task = smm_pin.PoseTask(panda, ISSUE_POSE)
    result = sweep(task, n=300)
    check_points(task, result)
    ref = panda_pose_reference(panda, task.placement)
    assert ref.valid, ref.note
    ca = cellular_automata(task, cell=CA_CELL)
    assert result.n_components == ref.count == ca.n_components == 10
    assert check_against_ca(task, result, ca) <= 0.05
    assert coverage_distance(ref.points, result.q, panda.periodic).max() <= 0.05
    assert min(result.component_sizes) < 300 / 8  # the narrow piece, between grid values


@pytest.mark.parametrize("seed", [None, 7])
def test_pose_axis_runs_are_ssiks_in_limit_arcs(panda, seed):
    """Per slot, the maximal runs of in-limit values of the pose axis are the in-limit
    arcs ssik computes by its own bracketing (``Chart.in_limits``), ends within 1e-6."""
    pose = ISSUE_POSE if seed is None else panda.frame_placement(random_reachable(panda, seed))
    plugin = find_plugin(panda).bind(smm_pin.PoseTask(panda, pose))
    t = plugin.grid_axes(panda, 300)[0][0]
    valid = plugin._accept(plugin._pose_samples[1].copy())
    manifold = plugin.arm.charts(plugin.pose())
    limits = np.stack([panda.lower, panda.upper], axis=1)
    arcs = 0
    for label in manifold.labels():
        edge = np.diff(np.concatenate([[0], valid[:, plugin._slot(label)], [0]]).astype(int))
        runs = np.stack([t[edge[:-1] == 1], t[np.flatnonzero(edge == -1) - 1]], axis=1)
        theirs = np.array(manifold.by_label(label).in_limits(limits)).reshape(-1, 2)
        assert runs.shape == theirs.shape and np.abs(runs - theirs).max(initial=0) <= 1e-6
        arcs += len(theirs)
    assert arcs > 0


def test_panda_pose_points_are_frankiks(panda):
    """At fixed q7 the sweep's in-limit points are exactly frankik's (a second closed form)."""
    frankik = pytest.importorskip("frankik")
    for seed in (0, 3):
        q = np.random.default_rng(seed).uniform(panda.lower, panda.upper)
        task = smm_pin.PoseTask(panda, panda.frame_placement(q))
        plugin = find_plugin(panda).bind(task)
        flange = panda.frame_placement(q, "panda_link8").homogeneous  # frankik's IK frame
        compared = 0
        for t in np.linspace(panda.lower[6], panda.upper[6], 25):
            sol = plugin.solve(np.zeros(0), np.array([[t]]))
            ours = sol.q[0][sol.valid[0]]
            theirs = np.asarray(frankik.ik_full(flange, q7=float(t)))
            theirs = theirs[~np.isnan(theirs).any(axis=1)]
            theirs = np.array([b for b in theirs if task.error(b) <= TOL]).reshape(-1, 7)
            theirs = theirs[panda.within_limits(theirs)]
            assert len(ours) == len(theirs), t
            for b in theirs:
                assert np.abs(ours - b).max(axis=1).min() <= 1e-6
            compared += len(ours)
        assert compared > 0


def test_panda_pose_from_a_urdf_file_is_recognised(tmp_path, panda):
    path = tmp_path / "my_arm.urdf"
    path.write_text(panda.urdf.replace('name="panda"', 'name="my_arm"', 1))
    robot = smm_pin.load_robot(
        str(path), frame="panda_hand_tcp", locked_joints=list(panda.locked_joints)
    )
    assert find_plugin(robot).name == "ssik"
    task = random_pose_task(robot, 1)
    result = sweep(task, n=300)
    check_points(task, result)
    assert result.params["plugin"] == "ssik" and result.info["swept_joints"] == ["panda_joint7"]


def test_panda_axis_components_match_ca(panda):
    """The 2-D analytic sweep (spin about the tool axis × q7) at the ready pose."""
    ready = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    tool = panda.frame_placement(ready)
    task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    result = sweep(task, n=150)
    assert result.info["swept_joints"] == ["spin", "panda_joint7"]
    check_points(task, result)
    ca = cellular_automata(task, cell=CA_CELL)
    cover = check_against_ca(task, result, ca)
    assert cover <= 0.1  # N = 150: grid step 0.042 rad in both axes, stretched by the map


def test_panda_axis_links_through_the_limits_are_cut(panda):
    """Near the shoulder singularity q1 and q3 turn by > π per grid step; where that turn
    passes through their limits, neighbouring cells are not one component (CA and the
    atlas agree: the two parts are 4.95 rad apart at this seeded pose)."""
    q = np.random.default_rng(102).uniform(panda.lower, panda.upper)
    tool = panda.frame_placement(q)
    task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    plugin = find_plugin(panda).bind(task)
    result = sweep(task, n=150, plugin=plugin)
    check_points(task, result)
    assert plugin.cut_cells > 0
    ca = cellular_automata(task, cell=CA_CELL)
    assert result.n_components == ca.n_components == 5
    matches, issues = match_components(result, ca, panda.periodic)
    assert issues == [] and len(matches) == 5


def test_panda_axis_points_are_frankiks(panda):
    """At fixed (spin, q7) the 2-D sweep's points are frankik's solutions of the spun pose."""
    frankik = pytest.importorskip("frankik")
    q = np.random.default_rng(5).uniform(panda.lower, panda.upper)
    tool = panda.frame_placement(q)
    task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    plugin = find_plugin(panda).bind(task)
    flange_from_tool = (
        np.linalg.inv(panda.frame_placement(q).homogeneous)
        @ panda.frame_placement(q, "panda_link8").homogeneous
    )  # a fixed transform
    rng = np.random.default_rng(0)
    compared = 0
    for spin, t in zip(rng.uniform(-np.pi, np.pi, 30), rng.uniform(-2.8, 2.8, 30), strict=True):
        sol = plugin.solve(np.zeros(0), np.array([[spin, t]]))
        ours = sol.q[0][sol.valid[0]]
        assert (task.errors(ours) <= TOL).all() if len(ours) else True
        flange = plugin.pose(float(spin)) @ flange_from_tool
        theirs = np.asarray(frankik.ik_full(flange, q7=float(t)))
        theirs = theirs[~np.isnan(theirs).any(axis=1)]
        theirs = np.array([b for b in theirs if task.error(b) <= TOL]).reshape(-1, 7)
        theirs = theirs[panda.within_limits(theirs)]
        assert len(ours) == len(theirs), (spin, t)
        for b in theirs:
            assert np.abs(ours - b).max(axis=1).min() <= 1e-6
        compared += len(ours)
    assert compared > 0


def test_fold_junctions_glue_branches(panda):
    """At a pose with folds inside the limits, the junctions join pairs of branch slots."""
    task = random_pose_task(panda, 3)
    result = sweep(task, n=600, refine=True)
    assert result.info["junctions"] >= 1 and result.info["junction_joins"] >= 1
    assert result.info["sheets"] > result.n_components  # sheets were glued
    check_points(task, result)


def test_without_the_extra_sweep_says_how_to_get_it(monkeypatch, capsys, panda):
    monkeypatch.setattr("smm_pin.sweep.analytic_arms.ssik_available", lambda: False)
    robot = smm_pin.load_robot("panda")  # a new robot object: no cached match
    task = random_pose_task(robot, 1)
    with pytest.raises(smm_pin.NoPluginForRobot, match=r"smm_pin\[analytic\]"):
        sweep(task)
    pose = ["--task", "pose", "--target", "0.3", "0", "0.5", "3", "0", "0"]
    code = main(["sweep", "--robot", "panda", *pose])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "pip install 'smm_pin[analytic]'" in err[0]
    assert "Traceback" not in err[0]


def test_fragments_join_the_nearest_component_within_the_radius():
    """Synthetic labels: a 1-point fragment 0.1 rad from a component joins it; one 1 rad
    from everything stays a component (never noise)."""
    from smm_pin.sweep.fragments import absorb_fragments

    line = np.stack([np.linspace(0, 1, 20), np.zeros(20)], axis=1)
    q = np.vstack([line, line + np.array([0.0, 2.0]), [[0.5, 0.1]], [[0.5, 1.0]]])
    labels = np.array([0] * 20 + [1] * 20 + [2, 3])
    out, joined = absorb_fragments(q, labels, np.zeros(2, bool), max_points=8, radius=0.15)
    assert joined == 1 and out[40] == out[0] and out[41] not in (out[0], out[20])
    assert len(set(out.tolist())) == 3 and (out >= 0).all()


def test_fragments_join_transitively_and_all_components_mode():
    """Pieces of one strip 0.08 apart chain into one component (single linkage); with
    ALL_COMPONENTS two large components 0.08 apart join, and one 0.5 away does not."""
    from smm_pin.sweep.fragments import ALL_COMPONENTS, absorb_fragments

    pieces = [np.stack([np.full(3, 0.08 * k), np.arange(3) * 0.01], axis=1) for k in range(5)]
    q = np.vstack([*pieces, np.stack([np.linspace(3, 4, 30), np.zeros(30)], axis=1)])
    labels = np.repeat(np.arange(6), [3, 3, 3, 3, 3, 30])
    out, joined = absorb_fragments(q, labels, np.zeros(2, bool), max_points=8, radius=0.1)
    assert joined == 4 and len(set(out[:15].tolist())) == 1 and out[15] != out[0]
    big = np.vstack([q[:15] + np.array([0.0, dy]) for dy in (0.0, 0.1, 0.6)])
    labels = np.repeat([0, 1, 2], 15)
    out, joined = absorb_fragments(
        big, labels, np.zeros(2, bool), max_points=ALL_COMPONENTS, radius=0.1
    )
    assert joined == 1 and out[0] == out[15] != out[30]


def test_panda_axis_fragment_joins_its_component(panda):
    """Seed 8: a grid cell on a sliver along a limit was a component of its own
    (4 against CA's 3); it joins its neighbour 0.08 rad away, and nothing is noise."""
    q = np.random.default_rng(8).uniform(panda.lower, panda.upper)
    tool = panda.frame_placement(q)
    task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    result = sweep(task, n=300)
    check_points(task, result)
    assert result.info["fragment_joins"] >= 1 and (result.component >= 0).all()
    assert result.info["complete"] is False  # the ssik plugin is not a proven axis finder
    ca = cellular_automata(task, cell=CA_CELL)
    assert result.n_components == ca.n_components == 3
    matches, issues = match_components(result, ca, panda.periodic)
    assert issues == [] and len(matches) == 3
