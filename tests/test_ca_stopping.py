"""Issue 19, part 2: the CA's stopping rule (box, every limit face, face pairs, singletons).

References are brute force (``tests/reference.py``: dense projection + flood +
clustering), never the CA. The arms are random serial arms with tight limits
(:func:`reference.random_arm_urdf`), whose position targets (FK of seeded random
in-limit configurations) have short arcs between two joint limits.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import brute_force_reference, random_arm_urdf

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.ca.stopping import BOX, LOCAL_STARTS, PAIRS, SeedPlan, stopping_verdict
from smm_pin.components.neighbors import WrappedKDTree

#: (arm seed, target seed) of random 4R arms: two of the six targets with more than one
#: component among the first twelve arms × three targets (short arcs of 0.2–1 rad between
#: two limits; the other four agree too, checked when the rule was written).
ARMS_4R = [(1, 1), (7, 2)]


def _arm_task(arm: int, target: int, joints: int = 4, rng_seed: int | None = None):
    robot = smm_pin.Robot.from_urdf_string(random_arm_urdf(arm, joints), frame="tool")
    rng = np.random.default_rng(1000 * arm + target if rng_seed is None else rng_seed)
    q = rng.uniform(robot.lower + 0.02, robot.upper - 0.02)
    return smm_pin.PositionTask(robot, robot.frame_position(q))


def _one_to_one(result, ref, periodic) -> bool:
    _, nn = WrappedKDTree(ref.points, periodic).query(result.q)
    pairs = set(zip(result.component.tolist(), ref.labels[nn].tolist(), strict=True))
    return len(pairs) == ref.count == result.n_components


@pytest.mark.parametrize(("arm", "target"), ARMS_4R)
def test_complete_ca_count_is_true_on_random_arms(arm, target):
    task = _arm_task(arm, target)
    ref = brute_force_reference(task, samples=4000, radius=0.1, confirm=True)
    assert ref.valid, ref.note
    ca = cellular_automata(task, cell=0.05)
    info = ca.info
    assert info["complete"] is True  # the claim ...
    assert ca.n_components == ref.count > 1  # ... holds
    assert _one_to_one(ca, ref, task.robot.periodic)
    assert task.errors(ca.q).max() <= 1e-9
    # the rule's parts, as reported: every face drew ≥ m samples, r = 1 draws no pairs
    m = info["min_hits"]
    assert info["limit_faces"] == 8 and info["faces_short"] == 0
    assert info["seed_samples_limit_faces"] >= 8 * m and info["face_pairs"] == 0
    assert info["strata"]["box"]["hits"] >= m
    assert max(s["unseen_mass"] for s in info["strata"].values()) <= info["unseen_bound"]
    assert "e^-3" in info["complete_bound"] and "limit face" in info["complete_bound"]
    # every arc that ends at a limit is hit from a face, however short it is
    face_hits = info["strata"]["faces"]["component_hits"]
    span = task.robot.upper - task.robot.lower
    for k in range(ca.n_components):
        pts = ca.component_points(k)
        gap = np.minimum(pts - task.robot.lower, task.robot.upper - pts) / span
        if gap.min() < 0.05 * 0.05:  # a cell at a limit: the arc ends there
            assert face_hits[k] > 0, (k, face_hits)


def test_face_quota_does_not_shrink_with_the_seed_budget():
    """A small box budget leaves the face strata as large (m samples each): the short arcs
    are still found; ``complete`` waits for the box's m hits."""
    task = _arm_task(1, 1)
    small = cellular_automata(task, cell=0.05, seeds=256)
    assert small.info["complete"] is True and small.n_components == 2
    assert small.info["seed_samples_limit_faces"] >= 8 * small.info["min_hits"]
    tiny = cellular_automata(task, cell=0.05, seeds=16, max_rounds=3)
    assert tiny.info["complete"] is False  # 3 rounds of 16 box samples: < m box hits
    assert tiny.info["strata"]["box"]["hits"] < tiny.info["min_hits"]


def test_r2_arm_samples_face_pairs_and_is_right():
    task = _arm_task(1, 0, joints=5, rng_seed=8)
    assert task.redundancy == 2
    ref = brute_force_reference(task, samples=4000, radius=0.2)
    assert ref.valid, ref.note
    ca = cellular_automata(task, cell=0.1)
    info = ca.info
    assert info["complete"] is True and ca.n_components == ref.count == 2
    assert info["face_pairs"] == 4 * math.comb(5, 2)
    assert info["seed_samples_face_pairs"] >= info["min_hits"]
    assert info["strata"]["pairs"]["hits"] > 0  # corners of the patches cut by two limits
    assert "pooled pairs" in info["complete_bound"]


def test_the_rule_by_hand(panda):
    """stopping_verdict on synthetic hits: each part of the rule can fail on its own."""
    plan = SeedPlan(panda, 1, 4096, 300)
    assert len(plan.faces) == 14 and plan.pairs == []  # r = 1: no face pairs
    assert len(SeedPlan(panda, 2, 4096, 300).pairs) == 4 * math.comb(7, 2)
    rng = np.random.default_rng(0)
    starts, held, ids = plan.draw(rng, 1024, True, False)
    faces = ids >= 0
    assert held[~faces].sum() == 0 and np.all(held[faces].sum(axis=1) == 1)
    for f, (i, b) in enumerate(plan.faces):  # each face: its coordinate on the limit
        rows = ids == f
        assert np.all(starts[rows, i] == b) and np.all(held[rows, i])
        assert plan.drawn[f] == 300  # exactly m on the first round
    for f in plan.drawn:
        plan.drawn[f] = max(plan.drawn[f], 300)
    comp = np.r_[np.zeros(400, int), np.ones(200, int)]  # 2 components, 400 + 200 hits
    strata = np.r_[np.full(400, BOX), np.full(200, 3)]
    assert stopping_verdict(plan, comp, strata, 2, 0.01)["met"]
    # a face singleton: the faces' estimate is 1/201 ≤ 0.01, still met
    v = stopping_verdict(plan, np.r_[comp, 2], np.r_[strata, 5], 3, 0.01)
    assert v["met"] and v["faces"]["singletons"] == 1
    # a face below its quota
    plan.drawn[7] = 299
    v = stopping_verdict(plan, comp, strata, 2, 0.01)
    assert not v["met"] and v["faces_short"] == 1 and v["box"]["met"]
    plan.drawn[7] = 300
    # too few box hits
    v = stopping_verdict(plan, comp[150:], strata[150:], 2, 0.01)
    assert not v["box"]["met"] and not v["met"]
    # r = 2: the pairs must have drawn m samples
    plan2 = SeedPlan(panda, 2, 4096, 300)
    plan2.drawn = {**plan.drawn, PAIRS: 0}
    assert not stopping_verdict(plan2, comp, strata, 2, 0.01)["pairs"]["met"]
    # re-examination starts keep the held coordinates and stay in the box
    q = np.array([starts[ids == 0][0]])
    local, mask = plan.local_starts(q, held[ids == 0][:1], np.full(7, 0.1), rng)
    assert local.shape == (LOCAL_STARTS, 7) and np.all(local[:, mask[0]] == q[0, mask[0]])
    assert panda.within_limits(local).all()
