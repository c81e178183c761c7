"""Issue 19: every method that says ``complete`` gives the true count on four 7-DOF families.

The KUKA iiwa 14, UFACTORY xArm7, Kinova Gen3 and Flexiv Rizon 4, each written as a
URDF from the closed-form library ssik's kinematics
(:func:`smm_pin.sweep.ssik.urdf.ssik_arm_urdf`), saved and loaded from the file as a
user would. Pose task (r = 1) at the tool pose of a seeded random in-limit
configuration (``random_reachable``). The truth is brute-force projection
(:func:`reference.brute_force_reference`: Pinocchio-only projection of a stratified
sample, flooded, joined at 0.1 rad, two floods with different seeds that must agree,
arcs shorter than a voxel between two limit faces counted): no method of ours.

Seed rule (fixed before the test was written): seeds 0, 1, 2, … in order; the first
seed where the reference vouches for itself is the one tested. A seed where it does
not vouch checks nothing; if none of the first ``MAX_SEEDS`` vouches the test fails,
naming each seed and why.

At that target: the CA's, the hybrid's and the atlas's (``--all-components``) counts
equal the reference's whenever they say ``complete: true`` (a result that does not
claim it is skipped, visibly); the hybrid's and the atlas's counts equal their
finder's when the finder is complete; each result component lies on one reference
component and every reference component is hit; every returned configuration
satisfies the task to 1e-9 and lies inside the limits.

On the iiwa, whose ssik class has closed-form charts, the analytic sweep (complete
there) equals a second reference, ssik's charts cut to the box
(:func:`reference.ssik_pose_reference`), which equals the brute force (the first
seed where both vouch). The survey behind this selection (8+ poses per family, 4+
axis targets, and the Panda) is ``benchmarks/bench_seven_dof_families.py``.
"""

from __future__ import annotations

import pytest
from reference import brute_force_reference, random_reachable, ssik_pose_reference

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.ca import cellular_automata
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.hybrid import hybrid
from smm_pin.sweep import find_plugin, sweep

pytest.importorskip("ssik")

#: family → ssik prebuilt arm
FAMILIES = {
    "iiwa14": "iiwa14_ik",
    "xarm7": "xarm7_ik",
    "gen3": "gen3_ik",
    "rizon4": "rizon4_ik",
}
#: seeds tried in order for a vouching reference
MAX_SEEDS = 3
#: task tolerance of every returned configuration [m, rad]
TOL = 1e-9


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    """family → (robot loaded from the written URDF file, ssik's Manipulator)."""
    from smm_pin.sweep.ssik.urdf import ssik_arm_urdf

    folder = tmp_path_factory.mktemp("families")
    out = {}
    for family, name in FAMILIES.items():
        urdf, manipulator = ssik_arm_urdf(name)
        path = folder / f"{family}.urdf"
        path.write_text(urdf)
        out[family] = (smm_pin.load_robot(str(path), frame="tool"), manipulator)
    return out


@pytest.fixture(scope="module", params=list(FAMILIES))
def target(request, arms):
    """(family, seed, task, reference) at the first seed whose reference vouches."""
    family = request.param
    robot, _ = arms[family]
    notes = []
    for seed in range(MAX_SEEDS):
        task = smm_pin.PoseTask(robot, robot.frame_placement(random_reachable(robot, seed)))
        ref = brute_force_reference(task, samples=4000, radius=0.1, confirm=True, limit_arcs=True)
        if ref.valid:
            return family, seed, task, ref
        notes.append(f"seed {seed}: {ref.note}")
    pytest.fail(f"{family}: no vouching reference in seeds 0..{MAX_SEEDS - 1}: {notes}")


def check_points(task: smm_pin.Task, result: smm_pin.ManifoldSet) -> None:
    """Every configuration on the task (≤ TOL) and inside the limits."""
    assert result.points > 0
    assert task.errors(result.q).max() <= TOL
    assert task.robot.within_limits(result.q, tol=1e-12).all()


def check_on_reference(task: smm_pin.Task, result: smm_pin.ManifoldSet, ref) -> None:
    """Each result component on one reference component (nearest point), every one hit."""
    dist, nn = WrappedKDTree(ref.points, task.robot.periodic).query(result.q)
    assert float(max(dist)) < 0.1  # every result point near the reference's curves
    pairs = set(zip(result.component.tolist(), ref.labels[nn].tolist(), strict=True))
    assert len({a for a, _ in pairs}) == len({b for _, b in pairs}) == len(pairs) == ref.count, (
        sorted(pairs)
    )


@pytest.mark.parametrize("method", ["ca", "hybrid", "atlas"])
def test_complete_count_is_the_true_count(target, method):
    family, seed, task, ref = target
    run = {"ca": cellular_automata, "hybrid": hybrid, "atlas": all_components}[method]
    result = run(task)
    check_points(task, result)
    where = f"{family} seed {seed} pose {method}"
    if method != "ca" and result.info["finder_complete"]:
        assert result.n_components == result.info["finder_components"], (
            where,
            result.info["disagreements"],
        )
    if not result.info["complete"]:
        pytest.skip(f"{where}: not complete ({result.n_components} components), no claim")
    assert result.n_components == ref.count, (where, ref.note)
    check_on_reference(task, result, ref)


def test_iiwa_sweep_and_closed_form_agree_with_brute_force(arms):
    """The iiwa: the complete sweep = ssik's closed form = brute force (first vouching seed)."""
    robot, manipulator = arms["iiwa14"]
    for seed in range(MAX_SEEDS):
        task = smm_pin.PoseTask(robot, robot.frame_placement(random_reachable(robot, seed)))
        closed = ssik_pose_reference(robot, manipulator, task.placement)
        bf = brute_force_reference(task, samples=4000, radius=0.1, confirm=True, limit_arcs=True)
        if closed.valid and bf.valid:
            break
    else:
        pytest.fail(f"no seed in 0..{MAX_SEEDS - 1} where both references vouch")
    assert closed.count == bf.count, (seed, closed.note, bf.note)
    assert task.errors(closed.points).max() <= TOL  # the closed form's points are on the task
    result = sweep(task, n=find_plugin(robot).finder_n)
    check_points(task, result)
    assert result.info["complete"] is True
    assert result.n_components == closed.count, seed
    check_on_reference(task, result, closed)


def test_iiwa_axis_thin_strips_are_covered(arms):
    """The iiwa axis task at seed 0: strips about 0.003 rad wide between the q3 and q6 limits.

    The survey (``bench_seven_dof_families.py``) found the hybrid and the atlas saying
    ``complete: false`` there with the right count: 9–12 CA points of each of the four
    strips farther than σ from every chart (up to 0.84 rad), because a reseeding round
    spent its whole pool of candidates when only the first became a seed. Every finder
    point is now covered by charts of its own component, so the claim is made.
    """
    robot, _ = arms["iiwa14"]
    placement = robot.frame_placement(random_reachable(robot, 0))
    task = smm_pin.AxisTask(robot, [*placement.translation, *placement.rotation[:, 2]])
    result = hybrid(task)
    info = result.info
    assert info["finder"] == "ca" and info["finder_complete"] is True
    assert info["finder_points_covered"] == info["finder_points_checked"] > 0
    assert info["disagreements"] == [] and info["complete"] is True
    assert result.n_components == info["finder_components"]
    assert sum(v > 1 for v in info["atlas_pieces"].values()) >= 4  # the strips, in pieces
    check_points(task, result)


def test_panda_pose_ca_keeps_a_curve_whole_at_a_sharp_bend():
    """The Panda pose target of seed 14: the CA cut one curve in two near the elbow bend.

    The survey found ``smm ca`` at 9 components with ``complete: true`` where the
    brute force (bridged, two floods agreeing) and the complete sweep say 8: the link
    check's walk from one cell stalled at a sharp bend of the curve (conditioning ≈ 5e-4)
    while the walk from the other end arrives. A stalled link is now walked back before
    it is cut (:mod:`smm_pin.ca.links`).
    """
    panda = smm_pin.load_robot("panda")
    task = smm_pin.PoseTask(panda, panda.frame_placement(random_reachable(panda, 14)))
    ref = brute_force_reference(
        task, samples=4000, radius=0.1, confirm=True, limit_arcs=True, bridge=0.5
    )
    assert ref.valid, ref.note
    ca = cellular_automata(task)
    check_points(task, ca)
    assert ca.info["complete"] is True and ca.info["links"]["undecided"] == 0
    assert ca.n_components == ref.count
    check_on_reference(task, ca, ref)
