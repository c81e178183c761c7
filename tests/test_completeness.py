"""Completeness against independent references: CA counts, stopping rule, singular and empty
sets, near-axis sweep criterion, DBSCAN after refinement, completeness fields in compare."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from reference import (
    ARM4_URDF,
    brute_force_reference,
    dh5_axis_reference,
    panda_pose_reference,
    random_reachable,
)

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.cli.main import main
from smm_pin.compare import compare_results
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.exceptions import InvalidTarget
from smm_pin.sweep import sweep
from smm_pin.sweep.dh5 import NEAR_AXIS_FACTOR


def _one_to_one(result, ref, periodic) -> bool:
    """Every result component sits on one reference component, and all are hit."""
    _, nn = WrappedKDTree(ref.points, periodic).query(result.q)
    pairs = set(zip(result.component.tolist(), ref.labels[nn].tolist(), strict=True))
    return len(pairs) == ref.count == result.n_components


def _check_fields(result, task):
    info = result.info
    assert len(info["component_hits"]) == result.n_components
    assert len(info["component_singular"]) == result.n_components
    assert info["samples"] == sum(info["component_hits"])
    assert 0.0 <= info["unseen_mass"] <= 1.0 and info["unseen_bound"] == 0.01
    assert task.errors(result.q).max() <= 1e-9


def _axis_task(robot, q):
    p = robot.frame_placement(q)
    return smm_pin.AxisTask(robot, np.concatenate([p.translation, p.rotation[:, 2]]))


# -- CA against the closed form and brute force -----------------------------------------------
@pytest.mark.parametrize("seed", [0, 2, 7])
def test_ca_panda_pose_count_matches_frankik(panda, seed):
    target = panda.frame_placement(random_reachable(panda, seed))
    ref = panda_pose_reference(panda, target)
    assert ref.valid, ref.note
    task = smm_pin.PoseTask(panda, target)
    ca = cellular_automata(task, cell=0.1)
    assert ca.info["complete"] is True
    assert ca.n_components == ref.count
    assert _one_to_one(ca, ref, panda.periodic)
    _check_fields(ca, task)


def test_ca_panda_axis_matches_brute_force(panda):
    # a random reachable target; more targets (and the issue's, 8 components) are in
    # benchmarks/bench_completeness.py
    task = _axis_task(panda, random_reachable(panda, 0))
    ref = brute_force_reference(task, samples=3000, radius=0.3)
    assert ref.valid, ref.note
    ca = cellular_automata(task, cell=0.4)
    assert ca.info["complete"] is True and ca.n_components == ref.count == 4
    assert _one_to_one(ca, ref, panda.periodic)
    _check_fields(ca, task)


@pytest.mark.parametrize("seed", [0, 1])
def test_ca_ur5_axis_matches_brute_force(ur5, seed):
    task = _axis_task(ur5, random_reachable(ur5, seed))
    ref = brute_force_reference(task, samples=6000, radius=0.3)
    assert ref.valid
    ca = cellular_automata(task, cell=0.2)
    assert ca.info["complete"] is True and ca.n_components == ref.count
    assert _one_to_one(ca, ref, ur5.periodic)
    _check_fields(ca, task)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ca_urdf_arm_matches_brute_force(seed):
    arm = smm_pin.Robot.from_urdf_string(ARM4_URDF, frame="tool")
    task = smm_pin.PositionTask(arm, arm.frame_position(random_reachable(arm, seed)))
    ref = brute_force_reference(task, samples=4000, radius=0.3)
    assert ref.valid
    ca = cellular_automata(task, cell=0.1)
    assert ca.info["complete"] is True and ca.n_components == ref.count
    assert _one_to_one(ca, ref, arm.periodic)
    _check_fields(ca, task)


def test_ca_dh5_base_axis_finds_and_flags_the_singular_circle(dh5):
    ref = dh5_axis_reference()
    assert ref.valid and ref.count == 2
    task = smm_pin.PositionTask(dh5, [0.0, 0.0, 0.5])
    ca = cellular_automata(task, cell=0.1)
    assert ca.n_components == 2 and ca.info["complete"] is True
    assert _one_to_one(ca, ref, dh5.periodic)
    assert ca.info["component_singular"].count(True) == 1
    k = ca.info["component_singular"].index(True)
    assert ca.info["component_rank"][k] == 2
    (msg,) = ca.info["singular_components"]
    assert "rank 2 < 3" in msg and "0.0001" in msg
    # the flagged component is the analytic circle (q2, q3, q4, q5) = (π/2, π, π, 0)
    pts = ca.q[ca.component == k]
    target = np.array([math.pi / 2, math.pi, math.pi, 0.0])
    d = np.abs(np.angle(np.exp(1j * (pts[:, 1:] - target))))
    assert d.max() < 0.01
    _check_fields(ca, task)


# -- the stopping rule ---------------------------------------------------------------------------
def test_ca_tiny_seed_budget_is_not_complete(panda):
    target = panda.frame_placement(random_reachable(panda, 2))
    ref = panda_pose_reference(panda, target)
    ca = cellular_automata(smm_pin.PoseTask(panda, target), cell=0.1, seeds=16, max_rounds=2)
    assert ca.info["seed_rounds"] == 2
    # the box stratum is short of its m hits (the limit faces draw m samples each whatever
    # the seed budget, issue 19, so hits in all may exceed m: no longer a test of samples)
    assert ca.info["strata"]["box"]["hits"] < ca.info["min_hits"]
    assert ca.info["complete"] is False
    assert ca.n_components <= ref.count


def test_ca_top_up_round_size():
    """A short round only when the bound holds and just hits are short (the rule by hand)."""
    from smm_pin.ca.stopping import MIN_TOP_UP, top_up_size

    met = {"unseen_mass": 0.0, "unseen_bound": 0.01}
    # 18 hits missing at 282 hits per 1088 samples: 2 · 18 · 1088 / 282 = 138.9
    assert top_up_size(met, 300, 282, 1088, 1024) == 139
    assert top_up_size(met, 300, 299, 1088, 1024) == MIN_TOP_UP
    assert top_up_size(met, 300, 10, 1088, 1024) == 1024  # never above a full round
    assert top_up_size(met, 300, 0, 1088, 1024) == 1024  # no hit rate yet
    not_met = {"unseen_mass": 0.02, "unseen_bound": 0.01}
    assert top_up_size(not_met, 300, 282, 1088, 1024) == 1024


def test_ca_top_up_round_still_meets_the_rule():
    """Panda axis task (the atlas bench): the second round tops up the box only (the limit
    faces and face pairs met their part of the rule in the first), the rule still holds."""
    from smm_pin.bench.atlas import panda_axis_task
    from smm_pin.ca.seeding import stratified_sample

    ca = cellular_automata(panda_axis_task(), cell=0.2, seeds=1024)
    info = ca.info
    assert info["seed_rounds"] == 2 and info["complete"] is True
    assert info["strata"]["box"]["hits"] >= info["min_hits"] == 300
    assert info["unseen_mass"] <= info["unseen_bound"]
    # a full second round would have doubled the first round's box samples
    robot, rng = panda_axis_task().robot, np.random.default_rng(0)
    first = stratified_sample(robot, 1024, rng).shape[0]
    assert first < info["seed_samples_box"] < 1.5 * first
    # one round of faces (m = 300 each) and of pairs (≈ m in all)
    assert info["seed_samples_limit_faces"] == 14 * 300
    assert 300 <= info["seed_samples_face_pairs"] < 2 * 300


def test_ca_max_cells_cap_is_not_complete(paper_task):
    ca = cellular_automata(paper_task, cell=0.1, max_cells=500)
    assert ca.info["max_cells_hit"] is True and ca.info["complete"] is False


def test_ca_unreachable_sets_empty_reason(capsys):
    assert main(["ca", "dh5", "--target", "5", "5", "5", "--cell", "0.2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["points"] == 0 and out["components"] == 0
    assert "out of reach" in out["empty_reason"]


# -- the sweep near the base axis ------------------------------------------------------------
@pytest.mark.parametrize(("n", "rho"), [(300, 0.005), (300, 1e-5), (1000, 0.002)])
def test_sweep_refuses_below_the_near_axis_bound(dh5, n, rho):
    assert rho < NEAR_AXIS_FACTOR * 2 * math.pi / (n - 1)
    with pytest.raises(InvalidTarget, match="smm ca dh5"):
        sweep(smm_pin.PositionTask(dh5, [rho, 0.0, 0.3]), n=n)


@pytest.mark.parametrize(("n", "rho"), [(300, 0.012), (1000, 0.004)])
def test_sweep_is_right_just_above_the_near_axis_bound(dh5, n, rho):
    assert rho >= NEAR_AXIS_FACTOR * 2 * math.pi / (n - 1)
    task = smm_pin.PositionTask(dh5, [rho, 0.0, 0.3])
    ref = brute_force_reference(task, samples=2000, radius=0.5)
    assert ref.valid and ref.count == 2
    result = sweep(task, n=n)
    assert result.n_components == 2 and result.info["complete"] is True
    assert _one_to_one(result, ref, dh5.periodic)


def test_sweep_cli_near_axis_one_line(capsys):
    assert main(["sweep", "--target", "1e-3", "0", "0.3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "smm ca dh5" in err and "0.0117" in err


@pytest.mark.slow
def test_sweep_dbscan_refines_first_and_is_right(paper_task):
    result = sweep(paper_task, n=300, cluster="dbscan")
    assert result.params["refine"] is True and result.n_components == 2
    assert result.info["complete"] is True
    raw = sweep(paper_task, n=60, cluster="dbscan", refine=False)
    assert any("unreliable" in w for w in raw.info["warnings"])
    assert raw.info["complete"] is False


# -- the fields in compare ---------------------------------------------------------------------
def test_compare_rows_show_hits_and_unseen_mass(paper_task, dh5):
    ca = cellular_automata(paper_task, cell=0.2)
    sw = sweep(paper_task, n=100)
    comp = compare_results({"sweep": sw, "ca": ca}, dh5.periodic, reference="sweep")
    row = next(r for r in comp.rows() if r["method"] == "ca")
    assert row["component_hits"] == ca.info["component_hits"] and row["unseen_mass"] == 0.0
    assert "hits [" in comp.table() and "U = 0" in comp.table()
