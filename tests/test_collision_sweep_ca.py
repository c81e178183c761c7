"""Sweep and CA with collisions, against Pinocchio + coal on the full geometry model.

The reference checker here never uses :class:`smm_pin.collision.CollisionModel`: it
builds its own ``GeometryModel`` with Pinocchio's URDF (and SRDF) readers, adds the
obstacle as a coal shape, keeps every pair except those fixed to one joint and (no
SRDF) parent–child links, places the geometries with ``pin.updateGeometryPlacements`` and
calls ``coal.collide`` pair by pair, point by point.

dh5 case: a sphere of radius 0.05 m at (0, 0, 0.2) m above the base, obstacles only,
at the paper's target [0.2, 0, 0.3]. Link 2 sweeps through it, and the reference
(a dense sweep without collisions, filtered point by point, then the connected
components of the grid and, separately, of a wrap-around radius graph) says the
obstacle cuts the smaller of the two manifolds in two: 2 components become 3.

Panda case: self-collision only (the Panda's SRDF), pose target from FK of the seeded
random configuration 10. frankik's closed form (tests/reference.py) gives 6 arcs; one
of them self-collides over q7 ∈ [2.43, 2.57] rad, inside the arc, so the free set has 7.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
from reference import _components, panda_pose_reference, random_reachable

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.collision import scene_from_dict
from smm_pin.compare import colliding_points, compare_methods
from smm_pin.components.grid_graph import grid_components
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.manifold import ManifoldSet
from smm_pin.sweep import find_plugin, sweep
from smm_pin.sweep.collisions import junction_collisions
from smm_pin.sweep.grid import run_grid
from smm_pin.sweep.refine import rib_keep

TARGET = (0.2, 0.0, 0.3)
BALL_CENTRE = (0.0, 0.0, 0.2)  # [m]
BALL_RADIUS = 0.05  # [m]
N_REF = 150  # reference grid, per swept joint
DH5_CELL = 0.2  # CA cell side [rad]
PANDA_SEED = 10
PANDA_CELL = 0.1


def reference_checker(robot, obstacles=(), *, srdf=None, self_collision=True):
    """A point-by-point collision test by Pinocchio + coal, independent of CollisionModel.

    Pairs: all pairs of the URDF's collision geometries and the obstacles, minus the
    SRDF's disabled pairs (when given, by ``pin.removeCollisionPairs``), minus pairs
    fixed to one joint, minus (without SRDF) parent–child links; ``self_collision``
    False keeps only robot–obstacle pairs.

    Returns:
        ``free(q)``: q (M, n) → (M,) bool, True where ``coal.collide`` finds no contact
        for any kept pair (geometries placed by ``pin.updateGeometryPlacements``).
    """
    gm = pin.buildGeomFromUrdfString(
        robot.model, robot.urdf, pin.COLLISION, package_dirs=list(robot.package_dirs)
    )
    n_robot = gm.ngeoms
    for name, geometry, placement in obstacles:
        gm.addGeometryObject(pin.GeometryObject(name, 0, 0, placement, geometry))
    gm.addAllCollisionPairs()
    if srdf is not None:
        pin.removeCollisionPairs(robot.model, gm, srdf)
    parents = robot.model.parents
    keep = []
    for cp in gm.collisionPairs:
        a, b = cp.first, cp.second
        ja = gm.geometryObjects[a].parentJoint
        jb = gm.geometryObjects[b].parentJoint
        robot_pair = a < n_robot and b < n_robot
        if ja == jb or (robot_pair and not self_collision):
            continue
        if robot_pair and srdf is None and (parents[ja] == jb or parents[jb] == ja):
            continue
        keep.append((a, b))
    data, gdata = robot.model.createData(), pin.GeometryData(gm)
    objs = gm.geometryObjects
    # each geometry lies in the sphere of its local AABB (coal's centre and radius):
    # a pair whose spheres are apart is free, the only pairs coal is not asked about
    for o in objs:
        o.geometry.computeLocalAABB()
    centre = np.array([np.array(o.geometry.aabb_center) for o in objs])
    radius = np.array([float(o.geometry.aabb_radius) for o in objs])

    def free(q):
        # coal.collide pair by pair, a fresh request and result each time: Pinocchio's
        # computeCollisions on a reused GeometryData answered "free" for configurations
        # in deep contact after other configurations (order-dependent), so it is not used
        q = np.atleast_2d(q)
        rot = np.empty((q.shape[0], len(objs), 3, 3))
        pos = np.empty((q.shape[0], len(objs), 3))
        for i, qi in enumerate(q):
            pin.updateGeometryPlacements(robot.model, data, gm, gdata, qi)
            for k, placement in enumerate(gdata.oMg):
                rot[i, k], pos[i, k] = placement.rotation, placement.translation
        world = np.einsum("mkij,kj->mki", rot, centre) + pos
        out = np.ones(q.shape[0], dtype=bool)
        for a, b in keep:
            apart = np.linalg.norm(world[:, a] - world[:, b], axis=1) > radius[a] + radius[b]
            for i in np.flatnonzero(out & ~apart):
                result = coal.CollisionResult()
                coal.collide(
                    objs[a].geometry,
                    coal.Transform3s(rot[i, a], pos[i, a]),
                    objs[b].geometry,
                    coal.Transform3s(rot[i, b], pos[i, b]),
                    coal.CollisionRequest(),
                    result,
                )
                out[i] = not result.isCollision()
        return out

    free.pairs = {
        frozenset((gm.geometryObjects[a].name, gm.geometryObjects[b].name)) for a, b in keep
    }
    return free


@pytest.fixture(scope="module")
def dh5_plain():
    return smm_pin.load_robot("dh5")


@pytest.fixture(scope="module")
def dh5_ball():
    scene = scene_from_dict(
        {
            "obstacles": [
                {"name": "ball", "shape": "sphere", "radius": BALL_RADIUS, "xyz": list(BALL_CENTRE)}
            ]
        }
    )
    return smm_pin.load_robot("dh5", scene=scene, self_collision=False)


@pytest.fixture(scope="module")
def dh5_free(dh5_plain):
    ball = (("ball", coal.Sphere(BALL_RADIUS), pin.SE3(np.eye(3), np.array(BALL_CENTRE))),)
    return reference_checker(dh5_plain, ball, self_collision=False)


@pytest.fixture(scope="module")
def dh5_reference(dh5_plain, dh5_free):
    """Dense sweep without collisions, filtered by coal point by point, components of the grid."""
    plugin = find_plugin(dh5_plain)
    grid = run_grid(plugin, dh5_plain, np.array(TARGET), N_REF)
    free = dh5_free(grid.q)
    valid = np.array(grid.valid).reshape(-1, plugin.n_branches)
    cells, branches = np.nonzero(valid)  # the sweep's point order
    cut = valid.copy()
    cut[cells[~free], branches[~free]] = False

    def count(mask):
        comps = grid_components(
            mask.reshape(grid.valid.shape),
            grid.fold_ok,
            plugin.folds,
            grid.closed,
            junctions=[(grid.index_of(p), g) for p, g in plugin.junctions(np.array(TARGET))],
            min_points=max(1, int(1e-3 * mask.sum())),
        )
        return comps.n_components

    return {"grid": grid, "free": free, "before": count(valid), "after": count(cut)}


def radius_components(points, radius, periodic):
    """Components of the radius graph of configurations (wrap-aware), and the labels.

    Components with fewer than 0.1 % of the points are left out of the count.
    """
    tree = WrappedKDTree(points, periodic)
    edges = np.asarray(tree.query_pairs(radius), dtype=np.int64).reshape(-1, 2)
    count, labels = _components(points.shape[0], edges)
    sizes = np.bincount(labels, minlength=count)
    return int(np.sum(sizes >= 1e-3 * points.shape[0])), labels


def test_dh5_reference_obstacle_cuts_a_manifold(dh5_plain, dh5_free, dh5_reference):
    """The independent reference: 2 components without the ball, 3 with it, two ways."""
    assert dh5_reference["before"] == 2
    assert dh5_reference["after"] == dh5_reference["before"] + 1
    # the same count from a wrap-around radius graph of a refined sweep (no grid links)
    refined = sweep(smm_pin.PositionTask(dh5_plain, TARGET), n=N_REF, refine=True, cluster="none")
    keep = dh5_free(refined.q)
    assert radius_components(refined.q, 0.15, dh5_plain.periodic)[0] == dh5_reference["before"]
    assert radius_components(refined.q[keep], 0.15, dh5_plain.periodic)[0] == dh5_reference["after"]


def test_dh5_sweep_with_obstacle(dh5_ball, dh5_free, dh5_reference):
    """The sweep keeps exactly the coal-free grid points and reports the reference count."""
    task = smm_pin.PositionTask(dh5_ball, TARGET)
    res = sweep(task, n=N_REF)
    grid = dh5_reference["grid"]
    assert np.array_equal(
        res.q, grid.q[dh5_reference["free"]]
    )  # the same points, verdict by verdict
    assert res.info["colliding_points"] == int(np.sum(~dh5_reference["free"]))
    assert res.n_components == dh5_reference["after"]
    assert res.info["complete"] is True
    assert "collision-free set" in res.info["complete_bound"]
    assert np.all(dh5_free(res.q))
    assert np.all(res.arrays["clearance"] > 0.0)


def test_dh5_refinement_adds_no_colliding_point(dh5_ball, dh5_free, dh5_plain, dh5_reference):
    """Refinement with collisions: a subset of the collision-free refinement points."""
    target = np.array(TARGET)
    plain = sweep(smm_pin.PositionTask(dh5_plain, TARGET), n=N_REF, refine=True)
    res = sweep(smm_pin.PositionTask(dh5_ball, TARGET), n=N_REF, refine=True)
    added = res.q[res.info["grid_points"] :]
    assert added.shape[0] > 0 and np.all(dh5_free(added))
    assert added.shape[0] <= plain.points - plain.info["grid_points"]
    # each added point carries the component of the nearest grid point (wrap-aware)
    p_grid = res.info["grid_points"]
    tree = WrappedKDTree(res.q[:p_grid], dh5_plain.periodic)
    _, nearest = tree.query(added)
    assert np.array_equal(res.component[p_grid:], res.component[np.ravel(nearest)])
    assert np.abs(find_plugin(dh5_plain).forward(added) - target).max() <= 1e-9
    assert res.n_components == dh5_reference["after"] and res.info["complete"] is True
    assert np.all(res.arrays["clearance"] > 0.0)


def test_dh5_ca_with_obstacle(dh5_ball, dh5_free, dh5_reference):
    """CA: collision-free representatives only, the reference's count, seeds dropped."""
    task = smm_pin.PositionTask(dh5_ball, TARGET)
    res = cellular_automata(task, cell=DH5_CELL)
    assert np.all(dh5_free(res.q))
    assert res.n_components == dh5_reference["after"]
    assert res.info["complete"] is True
    assert res.info["seeds_colliding"] > 0 and res.info["face_points_colliding"] > 0
    assert res.max_residual <= 1e-9


def test_result_fields_and_reload(dh5_ball, dh5_free, tmp_path):
    """clearance, closest_pair and the pairs are recorded; the file reloads the model."""
    res = sweep(smm_pin.PositionTask(dh5_ball, TARGET), n=60)
    pairs = res.info["collision_pairs"]
    assert {frozenset(p) for p in pairs} == dh5_free.pairs
    clearance, closest = res.arrays["clearance"], res.arrays["closest_pair"]
    assert clearance.shape == closest.shape == (res.points,)
    assert np.all(clearance > 0.0) and np.all((closest >= 0) & (closest < len(pairs)))
    assert res.info["min_clearance"] == pytest.approx(float(clearance.min()))
    # the clearance is the distance to the ball (only ball pairs are checked): coal says so
    model, data = dh5_ball.model, dh5_ball.model.createData()
    gm = dh5_ball.collisions.geometry_model
    gd = pin.GeometryData(gm)
    for i in range(0, res.points, max(1, res.points // 20)):
        pin.computeDistances(model, data, gm, gd, res.q[i])
        d = min(r.min_distance for r in gd.distanceResults)
        assert clearance[i] == pytest.approx(d, abs=1e-6)
    path = res.save(tmp_path / "ball.npz")
    back = ManifoldSet.load(path)
    assert np.array_equal(back.arrays["clearance"], clearance)
    robot = back.load_robot()
    assert robot.collisions is not None
    assert robot.collisions.pair_names == dh5_ball.collisions.pair_names
    plain = sweep(smm_pin.PositionTask(smm_pin.load_robot("dh5"), TARGET), n=60)
    assert np.array_equal(robot.collisions.is_free(plain.q), dh5_free(plain.q))
    assert "clearance" not in plain.arrays and "collisions" not in plain.info


def test_compare_with_collisions(dh5_ball):
    """compare: sweep and CA agree with collisions on; colliding points are flagged."""
    task = smm_pin.PositionTask(dh5_ball, TARGET)
    results = {
        "sweep": sweep(task, n=N_REF),
        "ca": cellular_automata(task, cell=DH5_CELL),
        "plain": sweep(smm_pin.PositionTask(smm_pin.load_robot("dh5"), TARGET), n=60),
    }
    both = {name: (lambda t, r=results[name]: r) for name in ("sweep", "ca")}
    cmp = compare_methods(task, both)
    assert cmp.agree, cmp.disagreements
    assert all(row["min_clearance"] > 0 for row in cmp.rows())
    flagged = colliding_points(results, dh5_ball)
    assert len(flagged) == 1 and flagged[0].startswith("plain: ") and "collide" in flagged[0]
    n_bad = int(np.sum(~dh5_ball.collisions.is_free(results["plain"].q)))
    assert f"{n_bad:,} of {results['plain'].points:,}" in flagged[0]
    cmp = compare_methods(task, {**both, "plain": lambda t: results["plain"]})
    assert flagged[0] in cmp.disagreements and not cmp.agree


@pytest.fixture(scope="module")
def panda_case():
    robot = smm_pin.load_robot("panda")
    colliding = smm_pin.load_robot("panda", collisions=True)
    pose = robot.frame_placement(random_reachable(robot, PANDA_SEED), "panda_hand_tcp")
    free = reference_checker(robot, srdf=colliding.srdf)
    ref = panda_pose_reference(robot, pose, n_q7=1501)
    return robot, colliding, pose, free, ref


def test_panda_self_collision_ca(panda_case):
    """Self-collision only: the free arcs are found, the colliding part of an arc is absent."""
    robot, colliding, pose, free, ref = panda_case
    assert ref.valid, ref.note
    assert {frozenset(p) for p in colliding.collisions.pair_names} == free.pairs
    ok = free(ref.points)
    partly = [
        k for k in range(ref.count) if 0 < ok[ref.labels == k].sum() < (ref.labels == k).sum()
    ]
    assert partly  # some arc self-collides in part
    # the free arcs: components of the free reference nodes (radius graph, the reference's
    # join radius), checked to give the reference's own count on all nodes
    assert radius_components(ref.points, 0.05, robot.periodic)[0] == ref.count
    n_free, labels = radius_components(ref.points[ok], 0.05, robot.periodic)
    assert n_free == ref.count + 1  # the colliding part sits inside an arc: it splits it
    plain = cellular_automata(smm_pin.PoseTask(robot, pose), cell=PANDA_CELL)
    assert plain.n_components == ref.count and not np.all(free(plain.q))
    res = cellular_automata(smm_pin.PoseTask(colliding, pose), cell=PANDA_CELL)
    assert np.all(free(res.q))  # the colliding part is absent, point by point
    assert res.n_components == n_free
    assert res.info["complete"] is True
    assert res.max_residual <= 1e-9
    # every CA component lies on one free reference arc, and each arc is found once
    tree = WrappedKDTree(ref.points[ok], robot.periodic)
    arcs = []
    for k in res.labels:
        _, nearest = tree.query(res.q[res.component == k])
        hit = np.unique(labels[np.ravel(nearest)])
        assert hit.size == 1, (k, hit)
        arcs.append(int(hit[0]))
    assert sorted(arcs) == list(range(n_free))


def test_junction_circle_warning(dh5_plain):
    """A junction circle (dh5: a' = 0) that collides in part is reported, a free one is not."""
    plugin = find_plugin(dh5_plain)
    target = np.array([0.3, 0.0, 0.1])  # 1 ≤ 16‖p‖² ≤ 4, 16 z² < 1: four junctions
    junctions = plugin.junctions(target)
    assert len(junctions) == 4

    def none_free(q):
        return np.zeros(q.shape[:-1], dtype=bool)

    def all_free(q):
        return np.ones(q.shape[:-1], dtype=bool)

    assert len(junction_collisions(plugin, target, junctions, none_free)) == 4
    assert junction_collisions(plugin, target, junctions, all_free) == []


def test_everything_collides_says_so():
    """A ball around the whole arm: no point, and the empty reason names the collisions."""
    scene = scene_from_dict({"obstacles": [{"shape": "sphere", "radius": 2.0}]})
    task = smm_pin.PositionTask(smm_pin.load_robot("dh5", scene=scene), TARGET)
    res = sweep(task, n=40)
    assert res.points == 0 and "collides" in res.info["empty_reason"]
    assert res.info["colliding_points"] > 0 and res.info["min_clearance"] is None
    ca = cellular_automata(task, cell=0.4, seeds=256, max_rounds=1)
    assert ca.points == 0 and "collides" in ca.info["empty_reason"]
    assert ca.info["seeds_colliding"] > 0


def test_rib_stops_at_the_first_collision_from_the_cell():
    """Two ribs (fold at j = 0, grid cell beyond the last j), two branches."""
    j = np.array([0, 1, 2, 3, 4, 0, 1, 2])
    start = np.array([0, 5])
    blocked = np.zeros((8, 2), dtype=bool)
    ok = np.ones((8, 2), dtype=bool)
    blocked[2, 0] = True  # rib 0, branch 0: colliding at j = 2 -> keep j = 3, 4 only
    blocked[6, 1] = True  # rib 1, branch 1: colliding at j = 1 -> keep j = 2 only
    ok[blocked] = False
    ok[3, 1] = False  # no solution (or out of limits) is not a collision: the rib goes on
    keep = rib_keep(blocked, ok, j, start)
    assert keep[:, 0].tolist() == [False, False, False, True, True, True, True, True]
    assert keep[:, 1].tolist() == [True, True, True, False, True, False, False, True]


def test_panda_ssik_sweep_self_collision(panda_case):
    """The ssik sweep plugin passes the same filter: free points, the free arcs' count."""
    pytest.importorskip("ssik")
    robot, colliding, pose, free, ref = panda_case
    ok = free(ref.points)
    n_free = radius_components(ref.points[ok], 0.05, robot.periodic)[0]
    res = sweep(smm_pin.PoseTask(colliding, pose), n=1000)
    assert res.params["plugin"] == "ssik"
    assert res.info["colliding_points"] > 0
    assert np.all(free(res.q))
    assert res.n_components == n_free


def test_dh5_self_collision_sweep_points_are_free(dh5_plain):
    """dh5 self-collision, N = 300: no returned point is in contact (clearance and coal)."""
    robot = smm_pin.load_robot("dh5", collisions=True)
    res = sweep(smm_pin.PositionTask(robot, TARGET), n=300)
    close = res.arrays["clearance"] < 1e-3  # the only points a verdict could get wrong
    assert np.all(reference_checker(dh5_plain)(res.q[close]))
    assert np.all(res.arrays["clearance"] > 0.0)
    # the sweep's one-pass record (CollisionModel.check on the grid) is the model's distance
    d, k = robot.collisions.distance(res.q)
    np.testing.assert_array_equal(res.arrays["clearance"], d)
    np.testing.assert_array_equal(res.arrays["closest_pair"], k)


def test_refined_sweep_records_the_model_distance(dh5_ball):
    """With refinement: grid points (recorded by the one-pass check) and refined points
    (recorded by distance) carry exactly the model's distance and closest pair."""
    res = sweep(smm_pin.PositionTask(dh5_ball, TARGET), n=60, refine=True)
    assert res.info["refined_points"] > 0 and res.info["colliding_points"] > 0
    d, k = dh5_ball.collisions.distance(res.q)
    np.testing.assert_array_equal(res.arrays["clearance"], d)
    np.testing.assert_array_equal(res.arrays["closest_pair"], k)
    assert np.all(d > 0.0)


def test_record_collisions_known_values_are_checked(dh5_ball):
    """Precomputed clearances are used as given for the first points; a mismatched
    pair of arrays or more values than points is an InvalidParameter naming ``known``."""
    from smm_pin.collision.record import record_collisions
    from smm_pin.exceptions import InvalidParameter

    res = sweep(smm_pin.PositionTask(dh5_ball, TARGET), n=30)
    d, k = dh5_ball.collisions.distance(res.q)
    again = record_collisions(res, dh5_ball, known=(d[:5] + 1.0, k[:5]))
    np.testing.assert_array_equal(again.arrays["clearance"][:5], d[:5] + 1.0)  # used as given
    np.testing.assert_array_equal(again.arrays["clearance"][5:], d[5:])  # the rest measured
    for bad in [(d[:5], k[:4]), (np.zeros(res.points + 1), np.zeros(res.points + 1, int))]:
        with pytest.raises(InvalidParameter, match="known"):
            record_collisions(res, dh5_ball, known=bad)
