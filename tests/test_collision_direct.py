"""The checker's direct path for a few configurations, and finders that record no clearance.

Verdicts of the direct path (up to ``DIRECT_MAX`` configurations, Pinocchio placements
then coal) are checked against the batched NumPy path of the same model and against an
independent Pinocchio + coal checker; distances against the batched path. Seeded random
in-limit configurations of the Panda with self-collision and a table box.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_collision_atlas import DH5_BALLS, DH5_TARGET, TABLE, panda_checker, scene

import smm_pin
from smm_pin.atlas.collide import CollisionGuard
from smm_pin.atlas.cover import free_points
from smm_pin.ca import cellular_automata
from smm_pin.collision.direct import DIRECT_MAX
from smm_pin.exceptions import InvalidParameter
from smm_pin.finder import find_components

GRAZE = 1e-4  # [m] coal's collision and distance queries may disagree closer than this


@pytest.fixture(scope="module")
def panda_table_robot():
    robot = smm_pin.load_robot("panda", scene=scene(TABLE))
    rng = np.random.default_rng(7)
    q = robot.lower + (robot.upper - robot.lower) * rng.random((160, robot.nq))
    return robot, q


def test_direct_verdicts_match_batched_and_reference(panda_table_robot):
    robot, q = panda_table_robot
    model = robot.collisions
    batched = model.is_free(q)  # 160 > DIRECT_MAX: the NumPy pass
    assert len(q) > DIRECT_MAX
    single = np.array([model.is_free(c) for c in q])  # one at a time: direct
    small = np.concatenate([model.is_free(q[i : i + 5]) for i in range(0, len(q), 5)])
    assert 0.2 < batched.mean() < 0.95  # both verdicts occur: the comparison means something
    np.testing.assert_array_equal(single, batched)
    np.testing.assert_array_equal(small, batched)
    dist, _ = model.distance(q)
    clear = np.abs(dist) > GRAZE
    reference = ~panda_checker(robot, [TABLE]).collides(q[clear])
    np.testing.assert_array_equal(single[clear], reference)


def test_direct_distance_matches_batched(panda_table_robot):
    robot, q = panda_table_robot
    model = robot.collisions
    dist, pair = model.distance(q[:40])  # batched
    one = [model.distance(c) for c in q[:40]]  # direct, one at a time
    np.testing.assert_allclose([float(d) for d, _ in one], dist, atol=1e-9)
    # the same closest pair, but where two pairs tie (the symmetric fingers)
    assert np.mean([int(k) == p for (_, k), p in zip(one, pair, strict=True)]) >= 0.9
    few, _ = model.distance(q[:3])
    np.testing.assert_allclose(few, dist[:3], atol=1e-9)


def test_finder_records_points_free_not_clearance():
    robot = smm_pin.load_robot("dh5", scene=scene(*DH5_BALLS))
    task = smm_pin.PositionTask(robot, DH5_TARGET)
    found = find_components(task, "ca")
    assert found.info["points_free"] is True
    assert "clearance" not in found.arrays
    assert found.info["collisions"] == robot.collisions.to_dict()
    # the recorded verdict is what the checker says of every point
    assert np.all(robot.collisions.is_free(found.q))
    guard = CollisionGuard(robot)
    assert free_points(guard, found).all() and guard.checks == 0  # reused, not rechecked
    standalone = cellular_automata(task, cell=0.1)  # standalone CA records clearance
    assert "points_free" not in standalone.info
    assert np.all(standalone.arrays["clearance"] > robot.collisions.clearance)
    kept = find_components(task, "ca", record_clearance=True)
    assert kept.arrays["clearance"].shape == (kept.points,)


@pytest.mark.parametrize("value", ["yes", 1, None])
def test_record_clearance_must_be_bool(value):
    robot = smm_pin.load_robot("dh5")
    task = smm_pin.PositionTask(robot, (0.2, 0.0, 0.3))
    with pytest.raises(InvalidParameter, match="record_clearance"):
        find_components(task, "ca", record_clearance=value)
    with pytest.raises(InvalidParameter, match="record_clearance"):
        cellular_automata(task, record_clearance=value)
