"""Collision model: checked against Pinocchio + coal on the full, unpruned geometry model.

The references here never use the model's pruning or pair selection: they build
their own ``GeometryModel`` with Pinocchio's URDF and SRDF readers and call
``computeCollisions`` / ``computeDistances`` (or coal directly) pair by pair.
"""

from __future__ import annotations

import copy

import coal
import numpy as np
import pinocchio as pin
import pytest

import smm_pin
from smm_pin.collision import CollisionModel, Obstacle, Scene, load_scene
from smm_pin.collision.bounds import bounding_capsule, segment_distance
from smm_pin.collision.kinematics import JointPlacements
from smm_pin.exceptions import InvalidParameter, SceneError

SCENE = """
obstacles:
  - name: table
    shape: box
    size: [1.2, 1.0, 0.04]
    pose: [0.3, 0.0, 0.05, 0.0, 0.0, 0.0]
  - name: ball
    shape: sphere
    radius: 0.08
    xyz: [0.45, 0.1, 0.5]
  - name: post
    shape: cylinder
    radius: 0.04
    length: 0.6
    xyz: [0.0, -0.45, 0.3]
  - name: bar
    shape: capsule
    radius: 0.03
    length: 0.5
    pose: [0.4, 0.3, 0.7, 1.5707963, 0.0, 0.3]
"""


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "scene.yaml"
    path.write_text(SCENE)
    return path


def _coal_of(ob: Obstacle):
    """The obstacle as a coal geometry, built here independently of the model."""
    if ob.shape == "box":
        return coal.Box(*ob.dimensions)
    if ob.shape == "sphere":
        return coal.Sphere(ob.dimensions[0])
    if ob.shape == "cylinder":
        return coal.Cylinder(*ob.dimensions)
    return coal.Capsule(*ob.dimensions)


def _reference(robot, scene: Scene | None, srdf: str | None, *, self_collision: bool = True):
    """Pinocchio's full geometry model: every pair on different joints, SRDF removed."""
    gm = pin.buildGeomFromUrdfString(
        robot.model, robot.urdf, pin.COLLISION, package_dirs=robot.package_dirs
    )
    n_robot = gm.ngeoms
    for ob in scene.obstacles if scene else ():
        se3 = pin.SE3(pin.rpy.rpyToMatrix(*ob.xyz_rpy[3:]), np.array(ob.xyz_rpy[:3]))
        gm.addGeometryObject(pin.GeometryObject(ob.name, 0, 0, se3, _coal_of(ob)))
    gm.addAllCollisionPairs()  # skips pairs on the same joint
    if srdf is not None:
        pin.removeCollisionPairs(robot.model, gm, srdf)
    for k in reversed(range(len(gm.collisionPairs))):
        p = gm.collisionPairs[k]
        obstacles = (p.first >= n_robot) + (p.second >= n_robot)
        if obstacles == 2 or (obstacles == 0 and not self_collision):
            gm.removeCollisionPair(p)
    return gm


def _reference_verdicts(robot, gm, qs, clearance=0.0):
    """Free flags and smallest distances by Pinocchio + coal, pair by pair, unpruned.

    A configuration is free when computeCollisions finds no pair within the margin
    and computeDistances finds every pair farther than the clearance: coal's
    collision and distance queries disagree on rare grazing cylinder pairs (a dense
    point sample confirmed the overlap in the case met), so both must say free.
    """
    free, dist = [], []
    for q in qs:
        # fresh data per configuration: coal warm-starts GJK from the previous query
        # stored in it, and then misses some deep overlaps of near-parallel cylinders
        gd = gm.createData()
        for req in gd.collisionRequests:
            req.security_margin = clearance
        hit = pin.computeCollisions(robot.model, robot.data, gm, gd, q, False)
        pin.computeDistances(robot.model, robot.data, gm, gd, q)
        dist.append(min(r.min_distance for r in gd.distanceResults))
        free.append(not hit and dist[-1] > clearance)
    return np.array(free), np.array(dist)


def _assert_distances(got, ref):
    """Separations to 1e-6 m (coal's GJK tolerance; measured errors ~1e-15 with fresh data),
    penetrations to 1e-5 m (EPA depths, iterative: our placements differ in the last bits)."""
    got, ref = np.asarray(got), np.asarray(ref)
    np.testing.assert_array_equal(got > 0, ref > 0)
    sep = ref > 0
    np.testing.assert_allclose(got[sep], ref[sep], atol=1e-6)
    np.testing.assert_allclose(got[~sep], ref[~sep], atol=1e-5)


def _pair_set(names):
    return {tuple(sorted(p)) for p in names}


@pytest.mark.parametrize("clearance", [0.0, 0.02])
def test_panda_scene_matches_pinocchio_on_the_full_model(panda, scene_file, clearance):
    robot = smm_pin.load_robot("panda", scene=scene_file, clearance=clearance)
    cm = robot.collisions
    gm = _reference(robot, cm.scene, robot.srdf)
    ref_pairs = {
        tuple(sorted((gm.geometryObjects[p.first].name, gm.geometryObjects[p.second].name)))
        for p in gm.collisionPairs
    }
    assert _pair_set(cm.pair_names) == ref_pairs
    qs = robot.random_configurations(150, np.random.default_rng(7))
    free, dist = _reference_verdicts(robot, gm, qs, clearance)
    assert 0.2 < free.mean() < 0.95, "the scene should cut the sample, not all or nothing"
    np.testing.assert_array_equal(cm.is_free(qs), free)
    d, k = cm.distance(qs)
    _assert_distances(d, dist)
    assert np.all((k >= 0) & (k < len(cm.pair_names)))
    # one configuration at a time gives the same answers
    assert cm.is_free(qs[0]) is bool(free[0])
    assert float(cm.distance(qs[0])[0]) == pytest.approx(dist[0], abs=1e-5)


def test_self_collision_only_matches_pinocchio(panda):
    robot = smm_pin.load_robot("panda", collisions=True)
    gm = _reference(robot, None, robot.srdf)
    qs = robot.random_configurations(300, np.random.default_rng(3))
    free, dist = _reference_verdicts(robot, gm, qs)
    assert 0 < np.count_nonzero(~free), "random Panda samples include self-collisions"
    np.testing.assert_array_equal(robot.collisions.is_free(qs), free)
    _assert_distances(robot.collisions.distance(qs)[0], dist)


def test_capsule_bounds_never_exceed_the_true_distance(panda, scene_file):
    """Outer capsules bound coal's distance from below, inner capsules from above."""
    robot = smm_pin.load_robot("panda", scene=scene_file)
    cm = robot.collisions
    gm = cm.geometry_model
    gd = gm.createData()
    qs = robot.random_configurations(40, np.random.default_rng(11))
    lb, ub = cm.bounds(qs)
    assert np.any(np.isfinite(ub))  # boxes, cylinders and spheres have inner capsules
    for row, q in enumerate(qs):
        pin.computeDistances(robot.model, robot.data, gm, gd, q)
        true = np.array([r.min_distance for r in gd.distanceResults])
        assert np.all(lb[row] <= true + 1e-9)
        sep = true > 0  # inner capsules: an upper bound of the separation
        assert np.all(ub[row, sep] >= true[sep] - 1e-6)


def test_mesh_capsule_contains_every_vertex(panda):
    gm = pin.buildGeomFromUrdfString(
        panda.model, panda.urdf, pin.COLLISION, package_dirs=panda.package_dirs
    )
    meshes = [o.geometry for o in gm.geometryObjects if hasattr(o.geometry, "vertices")]
    assert len(meshes) >= 8
    for g in meshes:
        cap = bounding_capsule(g)
        v = np.asarray(g.vertices())
        d = segment_distance(v.T, v.T, cap.a[:, None], cap.b[:, None])
        assert np.all(d <= cap.radius)


def test_segment_distance_against_dense_sampling():
    rng = np.random.default_rng(5)
    p1, q1, p2, q2 = rng.normal(size=(4, 60, 3))
    q2[:20] = p2[:20]  # point–segment
    q1[20:30] = p1[20:30] + 1e-3 * (q2[20:30] - p2[20:30])  # nearly parallel
    q1[30:40] = p1[30:40]
    q2[30:40] = p2[30:40]  # point–point
    got = segment_distance(p1.T, q1.T, p2.T, q2.T)
    t = np.linspace(0, 1, 201)
    a = p1[:, None] + t[None, :, None] * (q1 - p1)[:, None]
    b = p2[:, None] + t[None, :, None] * (q2 - p2)[:, None]
    brute = np.linalg.norm(a[:, :, None] - b[:, None, :], axis=-1).min(axis=(1, 2))
    assert np.all(got <= brute + 1e-12)
    seg_len = np.linalg.norm(q1 - p1, axis=1) + np.linalg.norm(q2 - p2, axis=1)
    assert np.all(brute - got <= seg_len / 200 + 1e-12)


def test_joint_placements_equal_pinocchio(panda, ur5):
    for robot in (panda, ur5):
        qs = robot.random_configurations(20, np.random.default_rng(2))
        rot, pos = JointPlacements(robot.model)(qs)
        data = robot.model.createData()
        for b, q in enumerate(qs):
            pin.forwardKinematics(robot.model, data, q)
            for k in range(robot.model.njoints):
                np.testing.assert_allclose(rot[b, k], data.oMi[k].rotation, atol=1e-12)
                np.testing.assert_allclose(pos[b, k], data.oMi[k].translation, atol=1e-12)


def _sphere_beside_link3(robot, q, gap: float, radius: float = 0.03) -> Scene:
    """A sphere ``gap`` [m] from the side of dh5's link-3 cylinder (radius 0.02) at q."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    a, b = data.oMi[3].translation, data.oMi[4].translation
    axis = (b - a) / np.linalg.norm(b - a)
    side = np.cross(axis, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(axis, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    centre = (a + b) / 2 + side * (0.02 + radius + gap)
    return Scene((Obstacle("ball", "sphere", (radius,), (*centre, 0.0, 0.0, 0.0)),))


def test_sphere_at_a_link_collides_and_moved_away_does_not(dh5):
    q = np.array([0.3, 0.7, -1.1, 0.4, 0.9])
    touching = smm_pin.load_robot("dh5", scene=_sphere_beside_link3(dh5, q, -0.01))
    assert touching.collisions.is_free(q) is False
    assert float(touching.collisions.distance(q)[0]) < 0
    far = smm_pin.load_robot("dh5", scene=_sphere_beside_link3(dh5, q, 0.5))
    near_pairs = far.collisions.pair_names
    d, k = far.collisions.distance(q)
    assert far.collisions.is_free(q) is True
    assert "ball" not in near_pairs[int(k)] or float(d) == pytest.approx(0.5, abs=1e-9)


def test_clearance_margin_treats_near_contact_as_contact(dh5):
    q = np.array([0.3, 0.7, -1.1, 0.4, 0.9])
    scene = _sphere_beside_link3(dh5, q, 0.01)
    for clearance, free in ((0.0, True), (0.005, True), (0.015, False)):
        r = smm_pin.load_robot("dh5", scene=scene, self_collision=False, clearance=clearance)
        assert r.collisions.is_free(q) is free, clearance
        # the independent check: coal's distance on the full model
        gm = _reference(r, scene, None, self_collision=False)
        _, dist = _reference_verdicts(r, gm, [q])
        assert bool(dist[0] > clearance) is free
    d, k = r.collisions.distance(q)
    assert float(d) == pytest.approx(0.01, abs=1e-9)
    assert r.collisions.pair_names[int(k)] == ("link3_0", "ball")


def test_srdf_pairs_are_disabled(panda, tmp_path):
    cm = smm_pin.load_robot("panda", collisions=True).collisions
    checked = _pair_set(cm.pair_names)
    links = {
        o.name: panda.model.frames[o.parentFrame].name for o in cm.geometry_model.geometryObjects
    }
    from smm_pin.collision.pairs import read_srdf

    srdf = read_srdf(panda.srdf)
    for a, b in checked:
        assert frozenset((links[a], links[b])) not in srdf
    assert any(r.startswith("srdf: ") for *_, r in cm.disabled_pairs)
    # a user SRDF that disables every pair colliding at some configurations frees them
    qs = panda.random_configurations(400, np.random.default_rng(4))
    bad = qs[~cm.is_free(qs)][:3]
    assert len(bad)
    gm = cm.geometry_model  # checked pairs only: what the robot's SRDF leaves
    gd = gm.createData()
    hits = set()
    for q in bad:
        pin.computeCollisions(panda.model, panda.data, gm, gd, q, False)
        for k, res in enumerate(gd.collisionResults):
            if res.isCollision():
                p = gm.collisionPairs[k]
                hits.add(
                    (
                        links[gm.geometryObjects[p.first].name],
                        links[gm.geometryObjects[p.second].name],
                    )
                )
    # the user's SRDF replaces the robot's: keep its pairs, add the colliding ones
    own = "".join(
        f'<disable_collisions link1="{a}" link2="{b}" reason="{r}"/>'
        for (a, b), r in ((tuple(sorted(k)), v) for k, v in srdf.items())
    )
    text = "".join(f'<disable_collisions link1="{a}" link2="{b}" reason="Test"/>' for a, b in hits)
    path = tmp_path / "mine.srdf"
    path.write_text(f'<robot name="panda">{own}{text}</robot>')
    mine = smm_pin.load_robot("panda", srdf=path).collisions
    assert mine.srdf == str(path.resolve())
    assert np.all(mine.is_free(bad))
    assert "srdf: Test" in {r for *_, r in mine.disabled_pairs}


def test_adjacent_links_excluded_without_srdf(dh5, panda):
    cm = smm_pin.load_robot("dh5", collisions=True).collisions
    assert _pair_set(cm.pair_names) == {
        ("link2_0", "link4_0"),
        ("link2_0", "link5_0"),
        ("link3_0", "link5_0"),
    }
    assert {(a, b) for a, b, r in cm.disabled_pairs if r == "adjacent"} == {
        ("link2_0", "link3_0"),
        ("link3_0", "link4_0"),
        ("link4_0", "link5_0"),
    }
    # why: adjacent dh5 links share their joint, so they touch at every configuration
    gm = pin.buildGeomFromUrdfString(
        dh5.model, dh5.urdf, pin.COLLISION, package_dirs=dh5.package_dirs
    )
    gm.addCollisionPair(pin.CollisionPair(0, 1))
    gd = gm.createData()
    for q in dh5.random_configurations(5, np.random.default_rng(1)):
        assert pin.computeCollisions(dh5.model, dh5.data, gm, gd, q, False)
    # the Panda without its SRDF: parent–child links excluded, the rest checked
    bare = copy.copy(panda)
    bare.srdf = None
    cm = CollisionModel.from_robot(bare)
    disabled = {(a, b): r for a, b, r in cm.disabled_pairs}
    assert disabled[("panda_link1_0", "panda_link2_0")] == "adjacent"
    assert disabled[("panda_link7_0", "panda_hand_0")] == "fixed"
    assert ("panda_link1_0", "panda_link3_0") in cm.pair_names


def test_no_self_collision_checks_obstacles_only(scene_file):
    cm = smm_pin.load_robot("panda", scene=scene_file, self_collision=False).collisions
    obstacles = {"table", "ball", "post", "bar"}
    assert cm.pair_names and all(len(obstacles & set(p)) == 1 for p in cm.pair_names)
    # the base sits on the universe like the obstacles: never checked against them
    assert all("panda_link0_0" not in p for p in cm.pair_names)


def test_feasible_is_limits_and_collisions(panda, scene_file):
    robot = smm_pin.load_robot("panda", scene=scene_file)
    rng = np.random.default_rng(9)
    qs = rng.uniform(robot.lower - 0.3, robot.upper + 0.3, size=(200, robot.nq))
    expect = robot.within_limits(qs) & robot.collisions.is_free(qs)
    np.testing.assert_array_equal(robot.feasible(qs), expect)
    np.testing.assert_array_equal(panda.feasible(qs), panda.within_limits(qs))
    assert panda.collisions is None


def test_to_dict_rebuilds_the_same_model(panda, scene_file):
    robot = smm_pin.load_robot("panda", scene=scene_file, clearance=0.01, self_collision=False)
    d = robot.collisions.to_dict()
    import json

    again = CollisionModel.from_dict(panda, json.loads(json.dumps(d)))
    assert again.pair_names == robot.collisions.pair_names
    assert again.clearance == 0.01 and again.self_collision is False
    qs = panda.random_configurations(50, np.random.default_rng(0))
    np.testing.assert_array_equal(again.is_free(qs), robot.collisions.is_free(qs))


def test_mesh_obstacle_and_describe(panda, tmp_path):
    stl = next(o.meshPath for o in robot_geometry(panda) if o.meshPath.endswith("link5.stl"))
    (tmp_path / "s.yaml").write_text(
        f"obstacles:\n  - name: block\n    shape: mesh\n    file: {stl}\n    xyz: [0.5, 0, 0.3]\n"
    )
    cm = smm_pin.load_robot("panda", scene=tmp_path / "s.yaml").collisions
    info = cm.describe()
    shapes = {g["name"]: g["shape"] for g in info["geometries"]}
    assert shapes["block"] == "mesh" and shapes["panda_leftfinger_0"] == "box"
    assert len(info["pairs_checked"]) == len(cm.pair_names)
    assert all(len(p) == 3 for p in info["pairs_disabled"])
    gm = _reference_mesh(panda, cm)
    qs = panda.random_configurations(60, np.random.default_rng(8))
    free, _ = _reference_verdicts(panda, gm, qs)
    np.testing.assert_array_equal(cm.is_free(qs), free)


def robot_geometry(robot):
    gm = pin.buildGeomFromUrdfString(
        robot.model, robot.urdf, pin.COLLISION, package_dirs=robot.package_dirs
    )
    return list(gm.geometryObjects)


def _reference_mesh(robot, cm):
    gm = pin.buildGeomFromUrdfString(
        robot.model, robot.urdf, pin.COLLISION, package_dirs=robot.package_dirs
    )
    ob = cm.scene.obstacles[0]
    mesh = coal.MeshLoader().load(ob.file, np.ones(3))
    se3 = pin.SE3(np.eye(3), np.array(ob.xyz_rpy[:3]))
    gm.addGeometryObject(pin.GeometryObject(ob.name, 0, 0, se3, mesh))
    gm.addAllCollisionPairs()
    pin.removeCollisionPairs(robot.model, gm, robot.srdf)
    return gm


BAD_SCENES = {
    "unknown shape": ("obstacles:\n  - shape: cone\n    radius: 1\n", "shape 'cone'"),
    "missing size": ("obstacles:\n  - shape: box\n    pose: [0, 0, 0, 0, 0, 0]\n", "size"),
    "missing radius": ("obstacles:\n  - shape: capsule\n    radius: 0.1\n", "length"),
    "bad pose": ("obstacles:\n  - shape: sphere\n    radius: 0.1\n    pose: [1, 2]\n", "pose"),
    "bad pose value": (
        "obstacles:\n  - shape: sphere\n    radius: 0.1\n    xyz: [0, a, 0]\n",
        "xyz",
    ),
    "negative size": ("obstacles:\n  - shape: box\n    size: [1, -1, 1]\n", "> 0"),
    "missing mesh": ("obstacles:\n  - shape: mesh\n    file: nowhere.stl\n", "nowhere.stl"),
    "not YAML": ("obstacles: [\n  - {shape: box\n", "YAML"),
    "not a mapping": ("- shape: box\n", "mapping"),
    "unknown key": ("obstacles:\n  - shape: sphere\n    radius: 1\n    colour: red\n", "colour"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
def test_bad_scene_files_name_the_bad_value(tmp_path, case):
    text, needle = BAD_SCENES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(SceneError) as err:
        load_scene(path)
    msg = str(err.value)
    assert needle in msg and "valid" in msg and "\n" not in msg


def test_missing_scene_file_and_bad_options(tmp_path, dh5):
    with pytest.raises(SceneError, match="existing YAML file"):
        load_scene(tmp_path / "none.yaml")
    with pytest.raises(InvalidParameter, match="clearance"):
        smm_pin.load_robot("dh5", collisions=True, clearance=-0.1)
    with pytest.raises(InvalidParameter, match="srdf"):
        smm_pin.load_robot("dh5", srdf=tmp_path / "none.srdf")
    cm = smm_pin.load_robot("dh5", collisions=True).collisions
    with pytest.raises(InvalidParameter, match="configuration shape"):
        cm.is_free(np.zeros(4))
    with pytest.raises(InvalidParameter, match="finite"):
        cm.distance(np.full(5, np.nan))


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
@pytest.mark.parametrize("command", [["info", "dh5"], ["sweep", "dh5", "--n", "20"]])
def test_cli_bad_scene_exit_2_one_line(tmp_path, capsys, case, command):
    from smm_pin.cli.main import main

    text, needle = BAD_SCENES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    code = main([*command, "--scene", str(path)])
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and "bad scene" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_cli_info_collisions(capsys, scene_file):
    import json

    from smm_pin.cli.main import main

    assert main(["info", "panda", "--collisions"]) == 0
    out = capsys.readouterr().out
    assert "pairs checked (44):" in out and "(srdf: Adjacent)" in out and "(fixed)" in out
    code = main(["info", "panda", "--scene", str(scene_file), "--clearance", "0.01", "--json"])
    d = json.loads(capsys.readouterr().out)["collisions"]
    assert code == 0 and d["clearance"] == 0.01
    assert {"table", "ball", "post", "bar"} <= {g["name"] for g in d["geometries"]}
    code = main(["info", "dh5", "--scene", str(scene_file), "--no-self-collision", "--json"])
    d = json.loads(capsys.readouterr().out)["collisions"]
    assert code == 0 and not d["self_collision"]
    assert all("ball" in p or "table" in p or "post" in p or "bar" in p for p in d["pairs_checked"])
    assert main(["info", "dh5", "--no-self-collision"]) == 2
    assert "--scene" in capsys.readouterr().err


def _random_scene(rng, count: int) -> Scene:
    """Obstacles of every primitive shape, scattered within the dh5 arm's reach."""
    obstacles = []
    for i in range(count):
        shape = ("box", "sphere", "cylinder", "capsule")[i % 4]
        xyz = rng.uniform(-0.6, 0.6, 3)
        rpy = rng.uniform(-np.pi, np.pi, 3)
        dims = {
            "box": tuple(rng.uniform(0.02, 0.4, 3)),
            "sphere": (float(rng.uniform(0.02, 0.15)),),
            "cylinder": (float(rng.uniform(0.01, 0.08)), float(rng.uniform(0.05, 0.5))),
            "capsule": (float(rng.uniform(0.01, 0.08)), float(rng.uniform(0.05, 0.5))),
        }[shape]
        obstacles.append(Obstacle(f"{shape}{i}", shape, dims, (*xyz, *rpy)))
    return Scene(tuple(obstacles))


@pytest.mark.parametrize("clearance", [0.0, 0.01])
def test_dh5_random_scenes_match_pinocchio(dh5, clearance):
    """Every NumPy bracket (sphere, capsule, box, cylinder ends) against coal on the full model."""
    rng = np.random.default_rng(21)
    scene = _random_scene(rng, 8)
    robot = smm_pin.load_robot("dh5", scene=scene, clearance=clearance)
    gm = _reference(robot, scene, None)
    gm_pairs = {
        tuple(sorted((gm.geometryObjects[p.first].name, gm.geometryObjects[p.second].name)))
        for p in gm.collisionPairs
    }
    # the reference has every pair on different joints; ours leaves out adjacent links
    adjacent = {tuple(sorted((a, b))) for a, b, r in robot.collisions.disabled_pairs}
    assert _pair_set(robot.collisions.pair_names) == gm_pairs - adjacent
    for a, b in adjacent:
        gm.removeCollisionPair(pin.CollisionPair(gm.getGeometryId(a), gm.getGeometryId(b)))
    qs = robot.random_configurations(400, rng)
    free, dist = _reference_verdicts(robot, gm, qs, clearance)
    assert 0.1 < free.mean() < 0.9
    np.testing.assert_array_equal(robot.collisions.is_free(qs), free)
    _assert_distances(robot.collisions.distance(qs)[0], dist)


def test_sphere_off_a_cylinder_end(dh5):
    """A sphere facing link 5's flat end: its capsule bound overlaps, the cylinder does not."""
    q = np.array([0.2, 0.4, -0.9, 0.6, 0.8])
    data = dh5.model.createData()
    pin.framesForwardKinematics(dh5.model, data, q)
    a, b = data.oMi[5].translation, data.oMf[dh5.frame_id("ee")].translation
    axis = (b - a) / np.linalg.norm(b - a)
    side = np.cross(axis, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    centre = b + axis * (0.01 + 0.03) + side * 0.015  # 1 cm beyond the end face, inside its rim
    scene = Scene((Obstacle("ball", "sphere", (0.03,), (*centre, 0.0, 0.0, 0.0)),))
    cm = smm_pin.load_robot("dh5", scene=scene, self_collision=False, clearance=0.005).collisions
    lower, _ = cm.bounds(q[None])
    k = cm.pair_names.index(("link5_0", "ball"))
    assert float(lower[0, k]) == pytest.approx(0.01, abs=1e-9)  # exact, not the capsule's
    assert cm.is_free(q) is True
    d, pair = cm.distance(q)
    assert float(d) == pytest.approx(0.01, abs=1e-9) and int(pair) == k


def test_segment_box_bounds_against_dense_sampling():
    from smm_pin.collision.bounds import segment_box_distance
    from smm_pin.collision.prune import _sampled, _separation

    rng = np.random.default_rng(13)
    n = 300
    half = rng.uniform(0.05, 0.5, (3, n))
    a = rng.uniform(-1.0, 1.0, (3, n))
    b = a + rng.normal(scale=0.4, size=(3, n))
    b[:, :20] = a[:, :20]  # points
    b[0, 20:40] = a[0, 20:40]  # segments parallel to a face
    exact = segment_box_distance(a, b, half)
    t = np.linspace(0.0, 1.0, 2001)
    p = a[:, None] + t[None, :, None] * (b - a)[:, None]
    out = np.maximum(np.abs(p) - half[:, None], 0.0)
    brute = np.sqrt((out**2).sum(axis=0)).min(axis=0)
    length = np.linalg.norm(b - a, axis=0)
    assert np.all(exact <= brute + 1e-12)
    assert np.all(brute - exact <= length / 2000 + 1e-12)
    assert np.all(_separation(a, b, half) <= exact + 1e-12)
    assert np.all(_sampled(a, b, half) >= exact - 1e-12)
    assert 0 < np.count_nonzero(exact == 0) < n  # some touch, most do not


def test_viz_obstacles_and_clearance_colours(scene_file):
    from smm_pin.viz.collision import CLEAR_AT, clearance_colors, obstacle_objects

    scene = load_scene(scene_file)
    objs = obstacle_objects(scene)
    names = [n for n, _, _ in objs]
    assert names == ["table", "ball", "post", "bar/body", "bar/end0", "bar/end1"]
    table = objs[0]
    np.testing.assert_allclose(table[2][:3, 3], [0.3, 0.0, 0.05])
    # capsule end spheres sit ± length/2 along the capsule's own z axis
    bar = scene.obstacles[3]
    axis = bar.pose[:3, 2]
    np.testing.assert_allclose(objs[5][2][:3, 3] - objs[4][2][:3, 3], axis * bar.dimensions[1])
    colors = clearance_colors([-0.01, 0.0, CLEAR_AT / 2, CLEAR_AT, np.inf], (0.2, 0.4, 0.6))
    np.testing.assert_allclose(colors[0], [1, 0, 0])
    np.testing.assert_allclose(colors[1], [1, 0, 0])
    np.testing.assert_allclose(colors[2], [0.6, 0.2, 0.3])
    np.testing.assert_allclose(colors[3:], [[0.2, 0.4, 0.6]] * 2)


def test_plot_colours_by_clearance(tmp_path, scene_file):
    from smm_pin.sweep import sweep
    from smm_pin.viz.plot import plot_manifolds, point_clearance

    dh5 = smm_pin.load_robot("dh5")
    result = sweep(smm_pin.PositionTask(dh5, [0.2, 0.0, 0.3]), n=40)
    settings = {"scene": str(scene_file), "self_collision": False, "clearance": 0.0}
    clearance = point_clearance(result, settings)
    robot = smm_pin.load_robot("dh5", scene=scene_file, self_collision=False)
    np.testing.assert_allclose(clearance, robot.collisions.distance(result.q)[0])
    summary = plot_manifolds([result], tmp_path / "c.png", color="free", collisions=settings)
    free = int(np.count_nonzero(clearance > 0))
    assert f"{free:,} free" in summary["panels"][0]["title"]
    with pytest.raises(InvalidParameter, match="collisions"):
        plot_manifolds([result], tmp_path / "d.png", color="clearance")


def test_example_scene_and_script(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples"
    scene = load_scene(examples / "scenes" / "panda_table_shelf.yaml")
    assert [o.shape for o in scene.obstacles] == ["box"] * 4 + ["cylinder"] * 2
    work = tmp_path / "work"
    work.mkdir()
    proc = subprocess.run(
        [sys.executable, str(examples / "08_collisions.py"), str(tmp_path / "out")],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "ready pose free: True" in proc.stdout
    assert "in collision: True" in proc.stdout
    assert (tmp_path / "out" / "panda_shelf.npz").is_file()  # the folder it is given
    assert list(work.iterdir()) == []


def _dense_overlap(robot, gm, q, names, rng, samples=100_000) -> int:
    """Points of cylinder A's volume inside cylinder B (uniform sample): > 0 proves contact."""
    data = robot.model.createData()
    gd = gm.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateGeometryPlacements(robot.model, data, gm, gd)
    (ra, pa, rad_a, half_a), (rb, pb, rad_b, half_b) = [
        (
            gd.oMg[gm.getGeometryId(n)].rotation,
            gd.oMg[gm.getGeometryId(n)].translation,
            gm.geometryObjects[gm.getGeometryId(n)].geometry.radius,
            gm.geometryObjects[gm.getGeometryId(n)].geometry.halfLength,
        )
        for n in names
    ]
    u = rng.uniform(-1.0, 1.0, (samples, 3))
    u = u[np.hypot(u[:, 0], u[:, 1]) <= 1.0]
    pts = np.column_stack([u[:, 0] * rad_a, u[:, 1] * rad_a, u[:, 2] * half_a]) @ ra.T + pa
    local = (pts - pb) @ rb
    inside = (np.hypot(local[:, 0], local[:, 1]) <= rad_b) & (np.abs(local[:, 2]) <= half_b)
    return int(inside.sum())


def test_folded_dh5_self_collision_against_dense_sampling(dh5):
    """Sweep points where dh5 folds link 5 back over link 3: a dense point sample decides."""
    from smm_pin.sweep import sweep

    robot = smm_pin.load_robot("dh5", collisions=True)
    cm = robot.collisions
    q = sweep(smm_pin.PositionTask(dh5, [0.2, 0.0, 0.3]), n=300, cluster="none").q
    rng = np.random.default_rng(0)
    picks = rng.choice(len(q), 3000, replace=False)
    free = cm.is_free(q[picks])
    d, k = cm.distance(q[picks])
    pair = cm.pair_names.index(("link3_0", "link5_0"))
    folded = np.flatnonzero(~free & (k == pair) & (d < -0.005))
    clear = np.flatnonzero(free & (d > 0.005))
    assert len(folded) >= 5 and len(clear) >= 5
    for i in folded[:5]:  # every contact claimed is real: the volumes share points
        assert _dense_overlap(robot, cm.geometry_model, q[picks[i]], cm.pair_names[pair], rng) > 0
    for i in clear[:5]:  # and free ones share none, for the closest pair
        names = cm.pair_names[int(k[i])]
        assert _dense_overlap(robot, cm.geometry_model, q[picks[i]], names, rng) == 0


def _boundary(model, robot, rng, pairs=80, steps=30):
    """Configurations within ~1e-9 rad of the collision boundary, both sides, by bisection
    between seeded random free and colliding in-limit configurations."""
    qs = robot.random_configurations(8 * pairs, rng)
    free = model.is_free(qs)
    k = min(pairs, int(free.sum()), int((~free).sum()))
    a, b = qs[free][:k].copy(), qs[~free][:k].copy()
    for _ in range(steps):
        mid = 0.5 * (a + b)
        ok = model.is_free(mid)
        a[ok], b[~ok] = mid[ok], mid[~ok]
    return np.concatenate([a, b])


@pytest.mark.parametrize(
    "name, clearance, table",
    [("dh5", 0.0, False), ("panda", 0.0, True), ("panda", 0.02, True)],
)
def test_is_free_is_distance_above_clearance_at_the_boundary(name, clearance, table):
    """One verdict rule: is_free ⇔ distance > clearance, where it is hardest (bisected
    boundary points, shallow contact and grazing pairs), and check() gives both at once;
    the stateless Pinocchio + coal reference gives the same distances (1e-5 m) and,
    more than 1e-5 m from the clearance, the same verdicts. dh5: cylinder pairs (coal's
    distance); Panda: meshes (coal screens by its collision test) and a table box."""
    obstacles = [Obstacle("table", "box", (1.2, 1.0, 0.04), (0.3, 0.0, -0.021, 0, 0, 0))]
    scene = Scene(tuple(obstacles)) if table else None
    robot = smm_pin.load_robot(name, collisions=True, scene=scene, clearance=clearance)
    cm = robot.collisions
    q = _boundary(cm, robot, np.random.default_rng(11))
    assert len(q) >= 100
    free = cm.is_free(q)
    d, k = cm.distance(q)
    np.testing.assert_array_equal(free, d > clearance)
    assert np.median(np.abs(d - clearance)) < 1e-5, "the points lie on the boundary"
    got_free, got_d, got_k = cm.check(q)
    np.testing.assert_array_equal(got_free, free)
    np.testing.assert_array_equal(got_d, d[free])
    np.testing.assert_array_equal(got_k, k[free])
    gm = _reference(robot, scene, robot.srdf)
    parents = robot.model.parents
    for i in reversed(range(len(gm.collisionPairs))) if robot.srdf is None else ():
        p = gm.collisionPairs[i]  # no SRDF (dh5): parent–child links are not checked
        ja, jb = (gm.geometryObjects[g].parentJoint for g in (p.first, p.second))
        if parents[ja] == jb or parents[jb] == ja:
            gm.removeCollisionPair(p)
    ref_free, ref_d = _reference_verdicts(robot, gm, q, clearance)
    np.testing.assert_allclose(d, ref_d, atol=1e-5)  # the same distances, independently
    clear = np.abs(ref_d - clearance) > 1e-5  # where coal's two queries cannot disagree
    np.testing.assert_array_equal(free[clear], ref_free[clear])
