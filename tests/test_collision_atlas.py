"""Collision-aware continuation, hybrid and paths (issue 12), checked independently.

Every configuration a method returns with collisions on is checked here, point by
point, by Pinocchio + coal on a geometry model the test builds itself from the
URDF and SRDF files (all robot pairs on different joints minus the SRDF's
disabled pairs, plus the test's obstacles built directly as coal shapes), never
through :class:`smm_pin.collision.CollisionModel`. References for the component
counts are independent of the atlas: frankik's closed form (Panda pose task) and
brute-force projection + clustering (dh5), both filtered by that checker.
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest
from reference import (
    _components,
    brute_force_reference,
    panda_pose_reference,
    random_reachable,
)

import smm_pin
from smm_pin.atlas import all_components, build_atlas
from smm_pin.atlas.collide import COLLISION_RESOLUTION
from smm_pin.atlas.seeds import first_good_seed, project_seed, random_seeds
from smm_pin.bench.atlas import PANDA_READY
from smm_pin.collision import scene_from_dict
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.exceptions import InvalidParameter, PathNotFound
from smm_pin.hybrid import hybrid
from smm_pin.kinematics.catalog import ROBOTS_DIR, _erd_share
from smm_pin.motion.path import self_motion_path

#: Task tolerance every returned configuration meets [m / rad].
TOL = 1e-9
#: The table of the Panda tests: a box in front of the robot, top 0.3 m above its base.
TABLE = {"name": "table", "shape": "box", "size": [0.8, 1.2, 0.6], "pose": [0.6, 0, 0, 0, 0, 0]}
#: Seed of ``random_reachable(panda, ·)`` whose pose task has 6 self-motion curves
#: (frankik), one of which self-collides over a quarter of its length.
SELF_COLLISION_SEED = 10
#: dh5 target near full reach (small manifolds: the brute force takes ~2 s) and two
#: balls mirrored in y that cut each of its two manifolds in two.
DH5_TARGET = (0.85, 0.0, 0.3)
DH5_BALLS = [
    {"name": f"ball{i}", "shape": "sphere", "radius": 0.061, "pose": [0.126, y, 0.033, 0, 0, 0]}
    for i, y in enumerate((0.067, -0.067))
]


class ReferenceChecker:
    """Pinocchio + coal, built by the test: True where a configuration collides.

    Pinocchio reads the geometry and places it; coal decides each pair.

    Args:
        robot: the smm_pin robot (for its locked joints).
        urdf: the URDF text (continuous joints as revolute: the robot's ``urdf``).
        package_dir: folder that resolves ``package://`` meshes.
        srdf: SRDF whose disabled pairs are removed; None: no self-collision pairs.
        obstacles: scene entries (box / sphere, ``pose`` x y z with zero angles).
    """

    def __init__(self, robot, urdf, package_dir, srdf, obstacles=()):
        full = pin.buildModelFromXML(urdf)
        geom = pin.buildGeomFromUrdfString(full, urdf, pin.COLLISION, package_dirs=[package_dir])
        ids = [full.getJointId(n) for n in robot.locked_joints]
        q_ref = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
        self.model, self.geom = pin.buildReducedModel(full, geom, ids, q_ref)
        own = self.geom.ngeoms
        if srdf is not None:
            self.geom.addAllCollisionPairs()  # every pair on different joints
            pin.removeCollisionPairs(self.model, self.geom, str(srdf))
        for ob in obstacles:
            assert ob["pose"][3:] == [0, 0, 0]
            shape = coal.Box(*ob["size"]) if ob["shape"] == "box" else coal.Sphere(ob["radius"])
            placement = pin.SE3(np.eye(3), np.array(ob["pose"][:3], dtype=float))
            k = self.geom.addGeometryObject(pin.GeometryObject(ob["name"], 0, 0, placement, shape))
            for g in range(own):  # every robot geometry, the base's included
                self.geom.addCollisionPair(pin.CollisionPair(g, k))
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)
        self.pairs = [(int(p.first), int(p.second)) for p in self.geom.collisionPairs]
        assert self.pairs
        objs = self.geom.geometryObjects
        for o in objs:
            o.geometry.computeLocalAABB()
        # each geometry lies in the sphere of its local bounding box: pairs whose spheres
        # are apart are free; every other pair is asked of coal
        self.centre = np.array([np.array(o.geometry.aabb_center) for o in objs])
        self.radius = np.array([float(o.geometry.aabb_radius) for o in objs])

    def collides(self, q) -> np.ndarray:
        """Per row of q (M, n): True when some pair is in contact.

        ``coal.collide`` pair by pair with a fresh request and result each time
        (``pin.computeCollisions`` on a reused ``GeometryData`` can answer "free" for
        a configuration in contact after other configurations: order-dependent).
        """
        objs = self.geom.geometryObjects
        out = []
        for row in np.atleast_2d(q):
            pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata, row)
            placed = [(np.array(m.rotation), np.array(m.translation)) for m in self.gdata.oMg]
            world = np.array([r @ c + t for (r, t), c in zip(placed, self.centre, strict=True)])
            hit = False
            for a, b in self.pairs:
                if np.linalg.norm(world[a] - world[b]) > self.radius[a] + self.radius[b]:
                    continue
                result = coal.CollisionResult()
                coal.collide(
                    objs[a].geometry,
                    coal.Transform3s(*placed[a]),
                    objs[b].geometry,
                    coal.Transform3s(*placed[b]),
                    coal.CollisionRequest(),
                    result,
                )
                if result.isCollision():
                    hit = True
                    break
            out.append(hit)
        return np.array(out, dtype=bool)


def panda_checker(robot, obstacles=()):
    share = _erd_share()
    base = share / "example-robot-data" / "robots" / "panda_description"
    urdf = (base / "urdf" / "panda.urdf").read_text()
    return ReferenceChecker(robot, urdf, str(share), base / "srdf" / "panda.srdf", obstacles)


def dh5_checker(robot, obstacles):
    # dh5's joints are continuous: Pinocchio needs the revolute rewrite (robot.urdf)
    return ReferenceChecker(robot, robot.urdf, str(ROBOTS_DIR), None, obstacles)


def scene(*obstacles):
    return scene_from_dict({"obstacles": list(obstacles)})


def check_free(result, task, checker):
    """Every configuration satisfies the task and the limits and is collision-free."""
    assert result.points > 0
    assert task.errors(result.q).max() <= TOL
    assert task.robot.within_limits(result.q, tol=0.0).all()
    assert not checker.collides(result.q).any()
    # the recorded clearance [m] and closest pair, one per point
    clearance = result.arrays["clearance"]
    assert clearance.shape == (result.points,) and np.all(clearance > 0.0)
    pairs = result.info["collision_pairs"]
    assert np.all(
        (result.arrays["closest_pair"] >= 0) & (result.arrays["closest_pair"] < len(pairs))
    )


def check_collision_cuts(result, checker, model, resolution=COLLISION_RESOLUTION):
    """Collision cuts: the free side is free, the colliding side collides, within resolution.

    ``model`` is the robot's CollisionModel (its distance is the verdict's number).
    """
    cuts = result.info["collision_cuts"]
    assert result.info["cuts_at_collision"] >= len(cuts) > 0
    free = np.array([c["free"] for c in cuts])
    hit = np.array([c["colliding"] for c in cuts])
    assert checker.collides(hit).all()
    # the free side is free by the model's one rule (distance > clearance = 0), and by the
    # reference wherever it is farther from contact than coal's collision test resolves
    # (coal reports contact up to ~1e-6 m apart)
    clear, _ = model.distance(free)
    assert (clear > 0).all(), clear.min()
    assert not checker.collides(free[clear > 1e-5]).any()
    # along the manifold the boundary is bracketed to the resolution (tangent length;
    # the arc is longer by at most 1/cos θ, and the projections add second order)
    assert np.linalg.norm(free - hit, axis=1).max() <= 2.0 * resolution
    assert all(c["distance"] <= 0.0 for c in cuts)


@pytest.fixture(scope="module")
def panda_table():
    robot = smm_pin.load_robot("panda", scene=scene(TABLE))
    tool = robot.frame_placement(np.array(PANDA_READY))
    task = smm_pin.AxisTask(robot, np.concatenate([tool.translation, tool.rotation[:, 2]]))
    return task, panda_checker(robot, [TABLE])


def test_panda_atlas_with_table_is_collision_free(panda_table, panda):
    task, checker = panda_table
    free_task = smm_pin.AxisTask(panda, task.target_numbers())
    # without collisions the same atlas runs through the table (the test means something)
    plain = build_atlas(free_task, np.array(PANDA_READY), sigma=0.5)
    assert checker.collides(plain.q).mean() > 0.1
    res = build_atlas(task, np.array(PANDA_READY), sigma=0.5)
    check_free(res, task, checker)
    check_collision_cuts(res, checker, task.robot.collisions)
    assert set(res.info["collision_cut_pairs"]) <= {
        "–".join(p) for p in task.robot.collisions.pair_names
    }
    assert res.info["boundary_charts"] > 0


def test_panda_hybrid_with_table_is_collision_free(panda_table):
    task, checker = panda_table
    res = hybrid(task, finder="ca", ca_cell=0.4, sigma=0.5)
    check_free(res, task, checker)
    check_collision_cuts(res, checker, task.robot.collisions)
    assert res.n_components == 3
    # the cover was checked over free finder points only, and every one is covered
    assert res.info["finder_points_covered"] == res.info["finder_points_checked"] > 0
    assert res.info["disagreements"] == [] and res.info["complete"]


def test_panda_self_collision_splits_a_pose_curve(panda):
    """Self-collision only: one of 6 curves self-collides in its middle; 7 free arcs remain."""
    q = random_reachable(panda, SELF_COLLISION_SEED)
    ref = panda_pose_reference(panda, panda.frame_placement(q), n_q7=1501)
    assert ref.valid, ref.note
    robot = smm_pin.load_robot("panda", collisions=True)  # the SRDF's pairs, no obstacle
    checker = panda_checker(robot)
    colliding = checker.collides(ref.points)
    assert 0 < colliding.sum() < 0.1 * len(colliding)
    # free components of the reference: its nodes joined within 0.15 rad (this join
    # reproduces the reference's own count on all nodes), the colliding ones removed
    pairs = WrappedKDTree(ref.points, robot.periodic).query_pairs(0.15)
    assert _components(len(ref.points), pairs)[0] == ref.count == 6
    free_pts = ref.points[~colliding]
    n_free, free_labels = _components(
        len(free_pts), WrappedKDTree(free_pts, robot.periodic).query_pairs(0.15)
    )
    assert n_free == 7

    task = smm_pin.PoseTask(robot, panda.frame_placement(q))
    res = all_components(task)
    assert res.n_components == n_free
    # the finder (CA, colliding cells empty) and the atlas agree on the split
    assert res.info["complete"] and res.info["disagreements"] == [], res.info["disagreements"]
    assert res.info["open_curves"] >= 2 and res.info["cuts_at_collision"] >= 2
    check_free(res, task, checker)
    check_collision_cuts(res, checker, task.robot.collisions)
    # every free reference point lies near the result (nothing is missing) …
    d, nearest = WrappedKDTree(res.q, robot.periodic).query(free_pts)
    assert d.max() <= 0.3
    # … each free reference component maps to one result component, and back
    match = {(int(a), int(b)) for a, b in zip(free_labels, res.component[nearest], strict=True)}
    assert len(match) == n_free == len({a for a, _ in match}) == len({b for _, b in match})
    # … and the colliding part is absent: no result point near a deeply colliding one
    deep = ref.points[colliding]
    far, _ = WrappedKDTree(res.q, robot.periodic).query(deep)
    assert np.median(far) > 0.05


def test_dh5_obstacle_splits_both_manifolds():
    """Two balls cut each of dh5's two manifolds at DH5_TARGET in two: 2 → 4 components."""
    plain = smm_pin.load_robot("dh5")
    ref = brute_force_reference(smm_pin.PositionTask(plain, DH5_TARGET), samples=2000)
    assert ref.valid and ref.count == 2, ref.note
    robot = smm_pin.load_robot("dh5", scene=scene(*DH5_BALLS), self_collision=False)
    checker = dh5_checker(robot, DH5_BALLS)
    free_pts = ref.points[~checker.collides(ref.points)]
    counts = {
        radius: _components(
            len(free_pts), WrappedKDTree(free_pts, robot.periodic).query_pairs(radius)
        )[0]
        for radius in (0.3, 0.45)
    }
    assert counts == {0.3: 4, 0.45: 4}  # the count does not hang on the join radius

    task = smm_pin.PositionTask(robot, DH5_TARGET)
    res = all_components(task, sweep_n=100)
    assert res.n_components == 4
    # the finder (sweep, colliding solutions dropped) and the atlas agree
    assert res.info["complete"] and res.info["disagreements"] == [], res.info["disagreements"]
    assert res.info["finder_components"] == 4
    check_free(res, task, checker)
    check_collision_cuts(res, checker, task.robot.collisions)
    d, _ = WrappedKDTree(res.q, robot.periodic).query(free_pts)
    assert d.max() <= 2 * 0.3  # every free reference point within 2σ of a chart
    # the hybrid with the CA as its finder (no sweep involved) reports the same count
    hyb = hybrid(task, finder="ca", ca_cell=0.2)
    assert hyb.n_components == 4 and hyb.info["complete"], hyb.info.get("disagreements")
    check_free(hyb, task, checker)


def test_path_refused_across_an_obstacle():
    """A path the balls cut is refused; one inside a free piece avoids them frame by frame."""
    plain = smm_pin.load_robot("dh5")
    free_result = all_components(smm_pin.PositionTask(plain, DH5_TARGET), sweep_n=100)
    robot = smm_pin.load_robot("dh5", scene=scene(*DH5_BALLS), self_collision=False)
    checker = dh5_checker(robot, DH5_BALLS)
    task = smm_pin.PositionTask(robot, DH5_TARGET)
    pieces = all_components(task, sweep_n=100)
    # two free pieces of one collision-free manifold: far apart on it, the balls between
    charts = free_result.component_points(0)
    on = charts[~checker.collides(charts)]
    _, piece = WrappedKDTree(pieces.q, robot.periodic).query(on)
    piece = pieces.component[piece]
    a, b = sorted(set(piece.tolist()))[:2]
    start, goal = on[piece == a][0], on[piece == b][0]
    assert not checker.collides(np.array([start, goal])).any()
    path = self_motion_path(free_result, start=start, goal=goal, component=0)  # no balls
    assert checker.collides(path.q).any()
    with pytest.raises(PathNotFound, match="collision"):
        self_motion_path(free_result, start=start, goal=goal, component=0, task=task)
    # within one piece: found, every frame free, steps ≤ the path step
    other = on[piece == a][-1]
    ok = self_motion_path(free_result, start=start, goal=other, component=0, task=task)
    assert not checker.collides(ok.q).any()
    assert ok.info["max_step_rad"] <= 0.05 * (1 + 1e-9)
    assert np.all(ok.arrays["clearance"] > 0) and "collision_pairs" in ok.info
    # a start in collision is refused, naming the closest pair
    inside = charts[checker.collides(charts)][0]
    with pytest.raises(InvalidParameter, match="collision-free.*ball"):
        self_motion_path(free_result, start=inside, goal=goal, component=0, task=task)


def test_colliding_seeds_are_skipped_like_bad_seeds(panda):
    robot = smm_pin.load_robot("panda", collisions=True)
    checker = panda_checker(robot)
    rng = np.random.default_rng(0)
    q = robot.random_configurations(400, rng)
    bad = q[checker.collides(q) & robot.within_limits(q)][0]
    task = smm_pin.PoseTask(robot, robot.frame_placement(bad))  # bad is on its manifold
    with pytest.raises(InvalidParameter, match="in collision"):
        project_seed(task, bad)
    _, failures = first_good_seed(task, [bad, bad + 1e-3])
    assert len(failures) >= 1 and "in collision" in failures[0]
    found = random_seeds(task, 50, np.random.default_rng(1))
    assert all(not checker.collides(s)[0] for s, _ in found)
    res = all_components(task, seeds=[bad], finder="ca", ca_cell=0.4)
    assert any("in collision" in w for w in res.info["warnings"])
    assert not checker.collides(res.q).any()


def test_collision_resolution_is_validated_and_reported(panda_table):
    task, _ = panda_table
    for bad in (0, -1e-3, 0.5, math.nan, True):
        with pytest.raises(InvalidParameter, match="collision_resolution"):
            build_atlas(task, np.array(PANDA_READY), collision_resolution=bad)
    res = build_atlas(task, np.array(PANDA_READY), sigma=0.5, max_charts=20)
    assert res.info["collision_resolution"] == COLLISION_RESOLUTION
    assert res.params["collision_resolution"] == COLLISION_RESOLUTION
    from smm_pin.cli import atlas as cli_atlas

    assert cli_atlas.DEFAULT_COLLISION_RESOLUTION == COLLISION_RESOLUTION


def test_atlas_and_path_cli_with_a_scene(tmp_path, capsys):
    """``smm atlas --scene``: the pieces, cuts and clearance; ``smm path`` refuses a start in
    collision with one line and exit 2 (the result file carries the collision model)."""
    import json

    from smm_pin.cli.main import main

    yaml = tmp_path / "balls.yaml"
    yaml.write_text(
        "obstacles:\n"
        + "".join(
            f"  - {{name: {b['name']}, shape: sphere, radius: {b['radius']}, pose: {b['pose']}}}\n"
            for b in DH5_BALLS
        )
    )
    out = tmp_path / "a.npz"
    target = [str(v) for v in DH5_TARGET]
    args = ["atlas", "dh5", "--target", *target, "--all-components", "--scene", str(yaml)]
    code = main([*args, "--no-self-collision", "--out", str(out), "--json"])
    s = json.loads(capsys.readouterr().out)
    assert code == 0 and s["components"] == 4 and s["complete"]
    assert s["cuts_at_collision"] > 0 and s["min_clearance"] > 0
    assert s["collision_resolution"] == COLLISION_RESOLUTION
    loaded = smm_pin.ManifoldSet.load(out)
    robot = loaded.load_robot()
    assert (
        robot.collisions is not None and not dh5_checker(robot, DH5_BALLS).collides(loaded.q).any()
    )
    # a configuration on the manifold, in collision with a ball
    plain = build_atlas(smm_pin.PositionTask(smm_pin.load_robot("dh5"), DH5_TARGET), rng=0)
    inside = plain.q[dh5_checker(robot, DH5_BALLS).collides(plain.q)][0]
    code = main(["path", str(out), "--from", *[str(v) for v in inside]])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "collision" in err, err
