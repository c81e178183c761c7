"""Self-motion paths: every frame on the manifold, consecutive frames close."""

from __future__ import annotations

import numpy as np
import pytest
from test_viz_data import dh5_set, panda_curve

from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.exceptions import InvalidParameter, PathNotFound
from smm_pin.manifold import ManifoldSet
from smm_pin.motion.graph import PathGraph, densify
from smm_pin.motion.path import DEFAULT_STEP, self_motion_path

from helpers import assert_finite

RESIDUAL_TOL = 1e-8  # [m]: every frame keeps the end effector on the target


def check_path(path: ManifoldSet, step: float) -> None:
    task = path.load_task()
    robot = task.robot
    q = assert_finite(path.q, "path frames")
    assert path.method == "path" and len(q) >= 2
    errors = task.errors(q)
    assert errors.max() <= RESIDUAL_TOL
    assert path.max_residual == pytest.approx(errors.max())
    # the end effector itself stays on the target, measured by Pinocchio directly
    if task.kind == "position":
        tips = np.array([robot.frame_position(x, task.frame) for x in q[:: max(1, len(q) // 50)]])
        assert np.abs(tips - np.asarray(path.target)).max() <= RESIDUAL_TOL
    gaps = robot.distance(q[1:], q[:-1])
    assert gaps.max() <= step * (1 + 1e-9)
    assert np.all(robot.within_limits(q))
    assert np.allclose(path.arrays["arc_length"][1:] - path.arrays["arc_length"][:-1], gaps)


@pytest.fixture(scope="module")
def dh5():
    return dh5_set()


@pytest.fixture(scope="module")
def dh5_loop(dh5):
    return self_motion_path(dh5)


def test_loop_on_dh5_stays_on_target_and_is_continuous(dh5_loop):
    check_path(dh5_loop, DEFAULT_STEP)
    robot = dh5_loop.load_robot()
    assert dh5_loop.info["closed"]
    assert robot.distance(dh5_loop.q[0], dh5_loop.q[-1]) <= DEFAULT_STEP
    assert dh5_loop.info["kind"] == "loop (cycle)"  # a real cycle, not out-and-back
    assert dh5_loop.info["length_rad"] > 3.0


def test_loop_is_on_the_requested_component(dh5):
    path = self_motion_path(dh5, component=1, step=0.08)
    check_path(path, 0.08)
    assert set(path.component) == {1}
    # every frame is near the points of component 1, farther from component 0
    robot = path.load_robot()
    d1, _ = WrappedKDTree(dh5.component_points(1), robot.periodic).query(path.q)
    d0, _ = WrappedKDTree(dh5.component_points(0), robot.periodic).query(path.q)
    assert np.all(d1 < d0)


def test_path_between_two_configurations(dh5):
    comp = dh5.component_points(0)
    start, goal = comp[3], comp[len(comp) // 2]
    path = self_motion_path(dh5, start=start, goal=goal, step=0.03)
    check_path(path, 0.03)
    robot = path.load_robot()
    assert robot.distance(path.q[0], start) < 1e-9 and robot.distance(path.q[-1], goal) < 1e-9
    assert not path.info["closed"] and path.info["kind"] == "between"
    # shortest in joint space: not much longer than the straight wrapped distance
    assert path.info["length_rad"] >= float(robot.distance(start, goal)) - 1e-9


def test_start_is_projected_onto_the_manifold(dh5):
    robot = dh5.load_robot()
    start = dh5.component_points(0)[10] + 0.01  # slightly off the manifold
    path = self_motion_path(dh5, start=start)
    check_path(path, DEFAULT_STEP)
    assert robot.distance(path.q[0], path.q[-1]) < 1e-12  # loop back to the start
    assert 0 < robot.distance(path.q[0], start) < 0.05


def test_start_and_goal_on_different_components_is_refused(dh5):
    with pytest.raises(InvalidParameter, match="component"):
        self_motion_path(dh5, start=dh5.component_points(0)[0], goal=dh5.component_points(1)[0])


def test_bad_inputs_are_refused(dh5):
    q = dh5.component_points(0)[0]
    with pytest.raises(InvalidParameter, match="component"):
        self_motion_path(dh5, component=42)
    with pytest.raises(InvalidParameter, match="step"):
        self_motion_path(dh5, step=0.0)
    with pytest.raises(InvalidParameter, match="5 finite joint values"):
        self_motion_path(dh5, start=[0.0, 1.0])
    with pytest.raises(InvalidParameter, match="together with a start"):
        self_motion_path(dh5, goal=q)
    with pytest.raises(InvalidParameter, match="within 0.5 rad of the manifold"):
        self_motion_path(dh5, start=np.zeros(5))  # stretched arm: singular, far off


def test_merged_components_cannot_be_bridged(dh5):
    """Labels that wrongly merge two sheets: no path may jump between them."""
    merged = ManifoldSet(
        q=dh5.q[dh5.component >= 0],
        component=np.zeros(int(np.sum(dh5.component >= 0)), dtype=np.int64),
        method="merged",
        robot="dh5",
        task=dh5.task,
        joint_names=dh5.joint_names,
    )
    with pytest.raises(PathNotFound):
        self_motion_path(
            merged,
            start=dh5.component_points(0)[0],
            goal=dh5.component_points(1)[0],
            neighbors=30,
            max_repairs=3000,
        )


def test_densify_rejects_a_jump_between_components(dh5):
    task = dh5.load_task()
    a, b = dh5.component_points(0)[0], dh5.component_points(1)[0]
    assert densify(task, a, b) is None
    near = dh5.component_points(0)
    tree = WrappedKDTree(near, task.robot.periodic)
    _, j = tree.query(near[:1], k=2)
    seg = densify(task, near[0], near[int(j[0, 1])], step=0.01)
    assert seg is not None and task.errors(seg).max() <= 1e-11


def test_graph_from_the_result_is_used(dh5):
    """A result that stores neighbour edges (as the atlas does) is followed on them."""
    robot = dh5.load_robot()
    tree = WrappedKDTree(dh5.q, robot.periodic)
    _, idx = tree.query(dh5.q, k=7)
    edges = np.array([(i, j) for i, row in enumerate(idx) for j in row[1:] if j < len(dh5.q)])
    with_edges = ManifoldSet(
        q=dh5.q,
        component=dh5.component,
        method="with-edges",
        robot="dh5",
        task=dh5.task,
        joint_names=dh5.joint_names,
        arrays={"edges": edges.astype(np.int64)},
    )
    path = self_motion_path(with_edges, component=0)
    check_path(path, DEFAULT_STEP)
    assert path.info["graph"].startswith("result")


def test_subsampled_graph_for_large_components(dh5):
    path = self_motion_path(dh5, component=0, max_points=800)
    check_path(path, DEFAULT_STEP)
    assert path.info["subsampled"] and path.info["graph_nodes"] == 800


def test_panda_pose_curve_path():
    curve = panda_curve()
    path = self_motion_path(curve)
    check_path(path, DEFAULT_STEP)
    task = path.load_task()
    assert task.kind == "pose"
    # the open arc is travelled out and back, reaching (close to) both ends
    robot = task.robot
    ends = curve.q[[0, -1]]
    d = robot.distance(path.q[:, None, :], ends[None, :, :]).min(axis=0)
    assert np.all(d < 0.1)


def test_path_file_roundtrip(tmp_path, dh5_loop):
    out = dh5_loop.save(tmp_path / "p.npz")
    back = ManifoldSet.load(out)
    assert back.method == "path" and np.array_equal(back.q, dh5_loop.q)
    assert back.info["frames"] == len(back.q) and back.params["step"] == DEFAULT_STEP
    with np.load(out, allow_pickle=False) as npz:
        assert {"q", "component", "meta", "arc_length"} <= set(npz.files)


def test_path_graph_validates():
    with pytest.raises(InvalidParameter):
        PathGraph(np.zeros((0, 3)), [True] * 3)
    with pytest.raises(InvalidParameter):
        PathGraph(np.zeros((4, 3)), [True] * 3, neighbors=0)
    with pytest.raises(InvalidParameter):
        PathGraph(np.zeros((4, 3)), [True] * 3, edges=[[0, 9]])
    g = PathGraph(np.array([[3.1, 0, 0], [-3.1, 0, 0], [0, 0, 0]]), [True] * 3, neighbors=1)
    # the two points across ±π are neighbours (wrap-around), 0.083 rad apart
    assert g.matrix[0, 1] == pytest.approx(2 * np.pi - 6.2)


# -- results of the methods themselves -------------------------------------------------------


def test_path_on_a_sweep_result():
    sweep = pytest.importorskip("smm_pin.sweep").sweep
    task = dh5_set().load_task()
    result = sweep(task, n=60)
    loop = self_motion_path(result)
    check_path(loop, DEFAULT_STEP)
    assert loop.info["graph"] == "knn" and loop.params["source_method"] == "sweep"
    comp = result.component_points(loop.params["component"])
    between = self_motion_path(result, start=comp[0], goal=comp[len(comp) // 3])
    check_path(between, DEFAULT_STEP)


def test_path_follows_the_atlas_chart_graph():
    build_atlas = pytest.importorskip("smm_pin.atlas").build_atlas
    task = dh5_set().load_task()
    atlas = build_atlas(task, max_charts=400, rng=1)
    assert "chart_edges" in atlas.arrays
    loop = self_motion_path(atlas)
    check_path(loop, DEFAULT_STEP)
    assert loop.info["graph"].startswith("result")


def test_path_on_an_atlas_curve_of_the_panda():
    build_atlas = pytest.importorskip("smm_pin.atlas").build_atlas
    curve = panda_curve()
    task = curve.load_task()
    result = build_atlas(task, curve.q[len(curve.q) // 2])
    loop = self_motion_path(result)
    check_path(loop, DEFAULT_STEP)
    assert loop.info["graph"].startswith("result")


def test_reversed_segments_are_reused_correctly(dh5):
    from smm_pin.motion.path import _Builder

    task = dh5.load_task()
    pts = dh5.component_points(0)
    graph = PathGraph(pts, task.robot.periodic)
    a = 0
    b = int(graph.matrix[a].indices[np.argmax(graph.matrix[a].data)])  # its longest edge
    builder = _Builder(task, graph, 0.02, 1e-12, 10)
    forward = builder.segment(a, b)
    backward = builder.segment(b, a)  # from the cache, reversed
    assert forward is not None and backward is not None and len(forward) > 1
    assert np.allclose(backward[-1], builder.nodes[a]) and np.allclose(
        forward[-1], builder.nodes[b]
    )
    chain = np.vstack([builder.nodes[b][None], backward])
    assert task.robot.distance(chain[1:], chain[:-1]).max() <= 0.02 * (1 + 1e-9)
