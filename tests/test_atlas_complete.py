"""Every component, checked: atlas and hybrid against independent references (issue 10).

References (``tests/reference.py``, never used by the package): frankik's closed
form for the Panda pose task, brute-force projection + clustering for the
others, the analytic singular circle of dh5 on its base axis. Targets are
FK of seeded random in-limit configurations. Every configuration returned is
checked against its task (‖f‖ ≤ 1e-9) and the joint limits.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from reference import (
    ARM4_URDF,
    ISSUE_POSE,
    brute_force_reference,
    dh5_axis_reference,
    panda_pose_reference,
    random_reachable,
)

import smm_pin
from smm_pin.atlas import all_components, build_atlas
from smm_pin.atlas.seeds import CLAMPED_TOL, LIMIT_CLAMP, first_good_seed, project_seed
from smm_pin.cli.main import main
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.exceptions import InvalidParameter, InvalidTarget, SingularConfiguration
from smm_pin.finder import find_components
from smm_pin.hybrid import hybrid
from smm_pin.kinematics.angles import wrap_to_pi
from smm_pin.manifold import ManifoldSet

#: Task tolerance every returned configuration meets [m / rad].
TOL = 1e-9
#: Seed of ``random_reachable(panda, ·)`` whose pose has the hairpin of issue 10:
#: σ_min(J) ≈ 0.002 and a 132° turn of the tangent within ±0.1 rad of arc.
HAIRPIN_SEED = 214


def pose_task(robot, q):
    return smm_pin.PoseTask(robot, robot.frame_placement(q))


def axis_task(robot, q):
    m = robot.frame_placement(q)
    return smm_pin.AxisTask(robot, np.concatenate([m.translation, m.rotation[:, 2]]))


def check_points(result, task):
    """Every configuration satisfies the task and the joint limits."""
    assert result.points > 0
    assert np.all(np.isfinite(result.q))
    assert task.errors(result.q).max() <= TOL
    assert task.robot.within_limits(result.q, tol=0.0).all()


@pytest.fixture(scope="module")
def arm4():
    return smm_pin.Robot.from_urdf_string(ARM4_URDF, frame="tool")


def _reference(kind, robot):
    if kind == "panda-pose":
        q = random_reachable(robot, 13)
        task = pose_task(robot, q)
        ref = panda_pose_reference(robot, task.placement)
    elif kind == "panda-axis":
        task = axis_task(robot, random_reachable(robot, 3))
        ref = brute_force_reference(task)
    elif kind == "ur5-axis":
        task = axis_task(robot, random_reachable(robot, 1))
        ref = brute_force_reference(task)
    else:  # the 4R arm without a sweep plugin, position task
        task = smm_pin.PositionTask(robot, robot.frame_position(random_reachable(robot, 4)))
        ref = brute_force_reference(task)
    assert ref.valid, ref.note
    return task, ref


@pytest.mark.parametrize("kind", ["panda-pose", "panda-axis", "ur5-axis", "arm4-position"])
def test_true_count_on_random_reachable_targets(kind, panda, ur5, arm4):
    robot = {"panda": panda, "ur5": ur5, "arm4": arm4}[kind.split("-")[0]]
    task, ref = _reference(kind, robot)
    for result in (all_components(task), hybrid(task, ca_cell=0.2)):
        info = result.info
        assert result.n_components == ref.count, (result.method, info["disagreements"])
        assert info["complete"] and info["disagreements"] == []
        assert info["finder_points_covered"] == info["finder_points_checked"] > 0
        check_points(result, task)
        # every reference point lies near the result (nothing is missing)
        d, _ = WrappedKDTree(result.q, robot.periodic).query(ref.points)
        assert np.max(d) <= 2 * 0.3, np.max(d)  # 2σ


def test_random_seeding_reports_hits_and_never_claims_completeness(panda):
    task = pose_task(panda, random_reachable(panda, 13))
    r = all_components(task, seeding="random", starts=100, max_starts=400, rng=1)
    info = r.info
    assert info["complete"] is False and info["seeding"] == "random"
    assert len(info["component_hits"]) == r.n_components
    assert sum(info["component_hits"]) == info["samples"]
    assert info["starts_tried"] in (100, 200, 300, 400)
    # the stopping rule: stopped early only when the estimate met the bound
    met = info["unseen_mass"] <= info["unseen_bound"] and info["samples"] >= info["min_hits"]
    assert info["min_hits"] == 300 and info["unseen_bound_met"] == met
    assert met or info["starts_tried"] == 400
    check_points(r, task)


def test_dh5_base_axis_keeps_the_singular_circle(dh5):
    ref = dh5_axis_reference(samples=4000)  # shared (cached) with test_completeness
    assert ref.valid, ref.note
    task = smm_pin.PositionTask(dh5, [0.0, 0.0, 0.5])
    for r in (
        all_components(task),
        hybrid(task, finder="ca", ca_cell=0.3),
    ):
        assert r.n_components == ref.count == 2
        assert r.info["component_singular"] == [False, True]
        assert r.info["finder"] == "ca"
        circle = r.component_points(1)
        # the isolated circle {(q1, π/2, π, π, 0)} (angles wrap: −π ≡ π)
        want = np.array([np.pi / 2, np.pi, np.pi, 0.0])
        assert np.abs(wrap_to_pi(circle[:, 1:] - want)).max() < 1e-3
        assert task.errors(r.q).max() <= TOL


def test_auto_finder_falls_back_to_ca_on_the_base_axis(dh5):
    task = smm_pin.PositionTask(dh5, [0.0, 0.0, 0.5])
    found = find_components(task, "auto", ca_cell=0.3, ca_seeds=256)
    assert found.method == "ca" and "base axis" in found.info["finder_fallback"]
    with pytest.raises(InvalidTarget):
        find_components(task, "sweep")


def test_hairpin_is_one_arc_without_alpha_min_tweaks(panda):
    q = random_reachable(panda, HAIRPIN_SEED)
    task = pose_task(panda, q)
    arc = build_atlas(task, q)
    check_points(arc, task)
    assert arc.info["cuts_at_floor"] == 0 and arc.info["warnings"] == []
    assert arc.info["cuts_at_limit"] == 2 and arc.info["open_curves"] == 1
    # both ends at a joint limit (within one step of the floor), i.e. the whole arc
    ends = arc.q[[0, -1]]
    gap = np.minimum(ends - panda.lower, panda.upper - ends).min(axis=1)
    assert np.all(gap < 0.3 * 0.05)
    smin = min(np.linalg.svd(task.jacobian(p), compute_uv=False)[-1] for p in arc.q)
    assert smin < 0.01  # it does pass the near-singular bend
    # the old floor (0.1) cuts the arc at the bend: a warning with its configuration
    old = build_atlas(task, q, alpha_min=0.1)
    assert old.info["cuts_at_floor"] >= 1 and not old.info["complete"]
    cut = old.info["floor_cuts"][0]["configuration"]
    assert task.error(cut) <= TOL
    assert "step floor" in old.info["warnings"][0]
    # and the finder-seeded atlas agrees with the closed form
    ref = panda_pose_reference(panda, task.placement)
    res = all_components(task)
    assert res.info["complete"] and res.info["cuts_at_floor"] == 0
    if ref.valid:
        assert res.n_components == ref.count


def test_seed_a_hair_past_a_limit_is_clamped(panda):
    q = random_reachable(panda, 13)
    q[2] = panda.upper[2]  # on the limit
    task = pose_task(panda, q)
    nudged = q.copy()
    nudged[2] += 1e-12
    got, err = project_seed(task, nudged)
    assert panda.within_limits(got, tol=0.0) and err <= CLAMPED_TOL
    assert got[2] <= panda.upper[2]
    far = q.copy()
    far[2] += 100 * LIMIT_CLAMP
    far[0] = panda.upper[0] + 0.5  # Newton cannot bring it back inside
    with pytest.raises(InvalidParameter, match="joint limits"):
        project_seed(task, far)


def test_one_bad_seed_never_fails_a_run(panda):
    task = pose_task(panda, random_reachable(panda, 13))
    found = find_components(task, "ca", ca_cell=0.2)
    q = found.q.copy()
    # every point of component 0 but its last pushed 0.5 rad past joint 1's limit
    idx = np.flatnonzero(found.component == 0)
    q[idx[:-1], 0] = task.robot.upper[0] + 0.5
    bad = ManifoldSet(
        q=q,
        component=found.component,
        method="ca",
        robot=found.robot,
        task=found.task,
        joint_names=found.joint_names,
        info={k: v for k, v in found.info.items() if k != "component_singular"},
    )
    r = all_components(task, finder_result=bad)
    assert r.n_components == found.n_components
    assert r.info["seed_failures"] >= 1
    check_points(r, task)
    # a bad given seed is skipped and reported, the run goes on
    given = all_components(task, finder_result=found, seeds=[q[idx[0]]])
    assert any("given seed skipped" in w for w in given.info["warnings"])
    assert given.n_components == found.n_components
    # and first_good_seed takes the next candidate
    seed, failures = first_good_seed(task, [q[idx[0]], found.q[idx[-1]]])
    assert seed is not None and len(failures) == 1


def test_issue_pose_hybrid_exits_0(capsys, panda):
    code = main(["hybrid", "panda", "--task", "pose", "--target", *map(str, ISSUE_POSE), "--json"])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["complete"] and s["disagreements"] == []
    ref = panda_pose_reference(panda, smm_pin.PoseTask(panda, ISSUE_POSE).placement)
    if ref.valid:
        assert s["components"] == ref.count
    assert s["max_residual"] <= TOL


def test_hybrid_reports_an_uncovered_region(paper_task):
    r = hybrid(paper_task, max_charts=300)
    info = r.info
    assert info["complete"] is False
    assert info["finder_points_covered"] < info["finder_points_checked"]
    assert 0 < info["finder_coverage"] < 1
    assert info["max_uncovered_distance"] > 0.3  # σ
    assert any("not covered by a chart" in d for d in info["disagreements"])
    assert len(info["uncovered_examples"]) >= 1
    assert paper_task.errors(np.array(info["uncovered_examples"])).max() <= TOL


def test_unreachable_atlas_cli_explains_itself(capsys):
    code = main(["atlas", "dh5", "--target", "5", "5", "5", "--json"])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["points"] == 0 and "unreachable" in s["empty_reason"]
    code = main(["atlas", "dh5", "--target", "5", "5", "5", "--all-components", "--json"])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["points"] == 0 and "reach" in s["empty_reason"]


def test_singular_message_states_rank_and_threshold(dh5):
    task = smm_pin.PositionTask(dh5, (1.0, 0.0, 0.0))
    with pytest.raises(SingularConfiguration, match=r"rank 2 < 3 \(singular values"):
        build_atlas(task, np.zeros(5))


def test_atlas_cli_prints_seeding_figures(capsys):
    code = main(["atlas", "dh5", "--all-components", "--seeding", "random", "--starts", "50"])
    out = capsys.readouterr().out
    assert code == 0
    assert re.search(r"seeding: \d+ random starts, hits per component \[\d+, \d+\]", out)
    assert "complete: False" in out
    code = main(["atlas", "dh5", "--all-components", "--sigma", "0.45"])
    out = capsys.readouterr().out
    assert code == 0 and "seeding: sweep found 2 components (complete: True)" in out
    assert "complete: True" in out
