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
from reference import ISSUE_POSE, brute_force_reference, panda_pose_reference, random_reachable

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.cli.main import main
from smm_pin.components.matching import match_components
from smm_pin.components.neighbors import coverage_distance
from smm_pin.finder import find_components
from smm_pin.kinematics.angles import wrap_to_pi as wrap
from smm_pin.sweep import find_plugin, sweep
from smm_pin.sweep.ssik.spin import spins_tool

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


def axis_task(panda, seed: int, tool_axis: str = "z") -> smm_pin.AxisTask:
    """The axis task at the tool of a seeded random in-limit configuration."""
    tool = panda.frame_placement(random_reachable(panda, seed))
    k = "xyz".index(tool_axis)
    return smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, k]], tool_axis=tool_axis)


def test_panda_tool_axis_is_joint_7s():
    """The Panda's flange z is joint 7's axis: the z axis task does not move with q7."""
    panda = smm_pin.load_robot("panda")
    assert spins_tool(axis_task(panda, 0))
    assert not spins_tool(axis_task(panda, 0, tool_axis="x"))
    # and it is a fact of the kinematics, not of the check: q7 moves the x axis task only
    q = random_reachable(panda, 1)
    for axis, moves in (("z", False), ("x", True)):
        task = axis_task(panda, 2, tool_axis=axis)
        turned = q.copy()
        turned[6] += 0.7
        assert (abs(task.error(turned) - task.error(q)) > 1e-3) is moves


def test_panda_axis_components_match_ca(panda):
    """The spin-free axis sweep (t over its circle × q7) at the ready pose: complete."""
    ready = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    tool = panda.frame_placement(ready)
    task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    result = sweep(task, n=150)
    assert result.info["swept_joints"] == ["panda_joint7 at spin 0", "panda_joint7"]
    check_points(task, result)
    assert result.info["complete"] and "last joint's axis" in result.info["complete_bound"]
    assert result.info["grid"][1] == 150 and result.info["grid"][0] > 150  # the exact t axis
    q7 = np.unique(result.q[:, 6])
    assert (
        q7.size == 150 and np.isclose(q7[0], panda.lower[6]) and np.isclose(q7[-1], panda.upper[6])
    )
    ca = cellular_automata(task, cell=CA_CELL)
    assert check_against_ca(task, result, ca) <= 0.06  # CA reps within grid resolution


@pytest.mark.parametrize("seed", [4, 8])
def test_panda_axis_near_the_shoulder_singularity_matches_ca(panda, seed):
    """Seeds where the (spin, q7) grid failed: seed 4 has a component with q2 in
    [0.04, 0.05] (27 pieces at N = 300, missed at N = 150); seed 8 a sliver along a
    limit. The exact t axis resolves q1 and q3 turning by π near q2 = 0."""
    task = axis_task(panda, seed)
    result = sweep(task, n=150)
    check_points(task, result)
    assert result.info["complete"]
    ca = cellular_automata(task, cell=CA_CELL)
    assert check_against_ca(task, result, ca) <= 0.06


def test_panda_axis_components_close_together_match_brute_force(panda):
    """Seed 11: six components, three of them within 0.2 rad of each other near q2 = 0
    (one with |q2| < 0.005 throughout). CA and brute-force projection (joined at 0.15
    rad, below that gap) agree with the sweep; the (spin, q7) grid found 5."""
    task = axis_task(panda, 11)
    result = sweep(task, n=150)
    check_points(task, result)
    assert result.info["complete"]
    ref = brute_force_reference(task, radius=0.15)
    assert ref.valid and ref.count == result.n_components == 6
    assert coverage_distance(ref.points, result.q, panda.periodic).max() <= 0.06
    ref_set = smm_pin.ManifoldSet(
        q=ref.points,
        component=ref.labels,
        method="brute force",
        robot=panda.source,
        task=task.to_dict(),
        joint_names=list(panda.joint_names),
    )
    matched, issues = match_components(result, ref_set, panda.periodic)
    assert issues == [] and len(matched) == 6


def test_panda_axis_with_another_tool_axis_is_not_complete(panda):
    """Tool axis x: q7 moves it, so the (spin, q7) grid runs; it is not a complete
    finder (the fragment rule joins pieces), and says so; its points are still exact.
    Grid links along which q1 or q3 turns through its limits are cut."""
    task = axis_task(panda, 3, tool_axis="x")
    plugin = find_plugin(panda).bind(task)
    assert not plugin.spin_free and not plugin.is_complete_finder("axis")
    result = sweep(task, n=60, plugin=plugin)
    check_points(task, result)
    assert result.info["swept_joints"] == ["spin", "panda_joint7"]
    assert result.info["complete"] is False and "incomplete_reason" in result.info
    assert plugin.cut_cells > 0


def test_panda_axis_points_are_frankiks(panda):
    """At the grid's (t, q7), the sweep's joints 1-6 are frankik's solutions of the
    unspun pose with q7 = t (any q7 then: it only spins the tool)."""
    frankik = pytest.importorskip("frankik")
    q = np.random.default_rng(5).uniform(panda.lower, panda.upper)
    tool = panda.frame_placement(q)
    task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    plugin = find_plugin(panda).bind(task)
    assert plugin.spin_free
    flange_from_tool = (
        np.linalg.inv(panda.frame_placement(q).homogeneous)
        @ panda.frame_placement(q, "panda_link8").homogeneous
    )  # a fixed transform
    rng = np.random.default_rng(0)
    compared = 0
    for t, q7 in zip(rng.uniform(-np.pi, np.pi, 30), rng.uniform(-2.8, 2.8, 30), strict=True):
        sol = plugin.solve(np.zeros(0), np.array([[t, q7]]))
        ours = sol.q[0][sol.valid[0]]
        assert (task.errors(ours) <= TOL).all() if len(ours) else True
        flange = plugin.pose(0.0) @ flange_from_tool
        theirs = np.asarray(frankik.ik_full(flange, q7=float(t)))
        theirs = theirs[~np.isnan(theirs).any(axis=1)]
        theirs = np.array([b for b in theirs if task.error(b) <= TOL]).reshape(-1, 7)
        theirs[:, 6] = q7
        theirs = theirs[panda.within_limits(theirs)]
        assert len(ours) == len(theirs), (t, q7)
        for b in theirs:
            assert np.abs(wrap(ours - b)).max(axis=1).min() <= 1e-6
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
    monkeypatch.setattr("smm_pin.sweep.ssik.arms.ssik_available", lambda: False)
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


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_axis_rotation_puts_the_direction_in_its_column(axis):
    """The spun pose of an axis task has the tool axis in the asked column (the x and
    y tool axes used to land in the wrong column, so their sweeps found nothing)."""
    from smm_pin.sweep.ssik.spin import axis_rotation

    d = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    rot = axis_rotation(d, axis)
    assert np.allclose(rot[:, axis], d) and np.isclose(np.linalg.det(rot), 1.0)
    assert np.allclose(rot.T @ rot, np.eye(3))


@pytest.mark.parametrize("kind", ["pose", "axis"])
def test_exact_shoulder_singularity_is_not_called_complete(panda, kind):
    """At the tool of a configuration with q2 = 0 exactly, q1 and q3 jump by π across
    the singular value of t: no refinement resolves it, so the sweep warns and does not
    promise completeness (its branches are not glued there)."""
    q = random_reachable(panda, 2)
    q[1] = 0.0
    tool = panda.frame_placement(q)
    if kind == "pose":
        task = smm_pin.PoseTask(panda, tool)
    else:
        task = smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]])
    plugin = find_plugin(panda).bind(task)
    result = sweep(task, n=150, plugin=plugin)
    check_points(task, result)
    assert plugin.unresolved_jumps > 0 and result.info["complete"] is False
    assert any("no refinement resolves" in w for w in result.info["warnings"])
    assert result.info["grid"][0] < 10 * 150  # steps stop halving at MIN_STEP: no blow-up
    # the auto finder does not take a sweep that withdrew its completeness
    found = find_components(task, "auto", sweep_n=60, ca_cell=0.4)
    assert found.method == "ca" and "not complete at this target" in found.info["finder_fallback"]


@pytest.mark.parametrize("kind", ["pose", "axis"])
def test_sweep_with_folds_on_a_robot_with_collisions(kind):
    """Fold junctions are checked for collisions on their ribs; ribs that failed their
    FK check are NaN and skipped (this raised on non-finite values before). With
    collisions the axis sweep has a junction per fold and q7 column."""
    robot = smm_pin.load_robot("panda", collisions=True)
    q = random_reachable(robot, 7)  # collision-free, with folds in the limits
    assert robot.feasible(q[None])[0]
    tool = robot.frame_placement(q)
    if kind == "pose":
        task = smm_pin.PoseTask(robot, tool)
    else:
        task = smm_pin.AxisTask(robot, [*tool.translation, *tool.rotation[:, 2]])
    result = sweep(task, n=60, record_clearance=False)  # the verdict only: quick
    assert result.info.get("junctions", 0) == (4 if kind == "pose" else 4 * 60)
    check_points(task, result)
    assert robot.feasible(result.q).all()


def test_finder_resolution_and_memory_estimate_follow_the_plugin(panda):
    """As a finder the ssik sweep runs at its finder_n (150: its t axis is exact at any
    N), the hybrid records it; the memory estimate counts the exact t axis, which has
    more values than N."""
    from smm_pin.hybrid import hybrid
    from smm_pin.sweep.grid import sweep_bytes

    task = axis_task(panda, 4)
    plugin = find_plugin(panda)
    assert plugin.finder_n == 150 and find_plugin(smm_pin.load_robot("dh5")).finder_n == 300
    found = find_components(task)
    assert found.method == "sweep" and found.params["n"] == 150 and found.info["complete"]
    result = hybrid(task, sigma=0.5)
    assert result.params["finder"] == "sweep" and result.params["sweep_n"] == 150
    bound = plugin.bind(task)
    t_values = bound.grid_axes(panda, 150)[0][0].size
    assert t_values > 150
    assert sweep_bytes(bound, panda, np.zeros(0), 150) >= t_values * 150 * 8 * (8 * 7 + 8) * 0.1


def test_panda_axis_map_uses_the_sweep(tmp_path, panda):
    """An axis-task map of the Panda picks the exact sweep (auto); its grid measure is
    not defined on the exact t axis, so it is left out rather than wrong."""
    from smm_pin.workspace import compute_map

    pts = np.array([[0.4, 0.0, 0.4], [3.0, 0.0, 0.0]])
    df = compute_map(panda, pts, tmp_path / "m", task="axis", orientation=[0, 0, -1],
                     scheduler="serial")  # fmt: skip
    assert (df["error"].fillna("") == "").all()
    assert bool(df["reachable"].iloc[0]) and not bool(df["reachable"].iloc[1])
    assert df.attrs["smm_map"]["spec"]["method"] == "sweep"
    assert int(df["components"].iloc[0]) > 0 and bool(df["complete"].iloc[0])
    assert df["component_measure"].iloc[0] is None
