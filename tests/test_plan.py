"""The tool-path planner against an independent optimum (tests/plan_reference.py).

Every plan is checked here without the planner's own checks: task error by
Pinocchio FK ≤ 1e-9, every step (wrap-aware, largest joint change) ≤ max_step,
joint limits, the fixed start, the cyclic return; its cost is compared with a
brute-force optimum on a fine closed-form grid refined by SLSQP (within 2 %).
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import plan_reference as ref
import pytest

from smm_pin import InvalidParameter, Robot, SmmError, plan
from smm_pin.motion.plan.dp import cyclic_route, open_route
from smm_pin.motion.plan.graph import Edges, layer_edges
from smm_pin.motion.plan.samples import thin
from smm_pin.sweep import register_plugin, unregister_plugin

MAX_STEP = 0.1
#: φ grid of the reference (the refinement makes the result independent of it: 360 and
#: 720 give the same refined cost to 1e-9 on the open line)
REF_M = 240


@pytest.fixture(scope="module", autouse=True)
def yaw3r_plugin():
    register_plugin(ref.Yaw3RPlugin())
    yield
    unregister_plugin(ref.Yaw3RPlugin.name)


@pytest.fixture(scope="module")
def arm() -> Robot:
    return Robot.from_urdf_string(ref.arm_urdf(), frame="ee")


@pytest.fixture(scope="module")
def limited_arm() -> Robot:
    # upper limits of j3 and j4 that the free optimum of LINE crosses (they bind)
    return Robot.from_urdf_string(
        ref.arm_urdf(limits=(2.8, 1.0, 0.5), lower=(-2.8, -2.8, -2.8)), frame="ee"
    )


def line(a, b, k):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a + np.linspace(0.0, 1.0, k)[:, None] * (b - a)


LINE = line([0.75, -0.2, 0.7], [0.55, 0.25, 0.9], 13)


def assert_valid(robot, result, waypoints, *, max_step=MAX_STEP, cyclic=False, start=None):
    """The plan keeps every bound, checked with Pinocchio and plain NumPy."""
    assert result.feasible, result.infeasible_reason
    q = result.q
    assert q.shape == (len(waypoints), robot.nq)
    fk = np.array([robot.frame_position(qk, "ee") for qk in q])
    assert np.abs(fk - waypoints).max() <= 1e-9
    assert np.all(q >= robot.lower - 1e-12) and np.all(q <= robot.upper + 1e-12)
    nxt = np.roll(q, -1, axis=0) if cyclic else q[1:]
    steps = ref.wrap(nxt - (q if cyclic else q[:-1]))
    steps[:, ~robot.periodic] = (nxt - (q if cyclic else q[:-1]))[:, ~robot.periodic]
    assert np.abs(steps).max() <= max_step + 1e-9
    cost = float(np.linalg.norm(steps, axis=1).sum())
    assert cost == pytest.approx(result.cost, rel=1e-9, abs=1e-12)
    assert result.cost <= result.grid_cost + 1e-12
    if start is not None:
        assert np.array_equal(q[0], start)
    assert result.max_residual <= 1e-9
    json.dumps(result.to_dict())  # JSON-ready
    return cost


def reference_open(robot, waypoints, start_index=None):
    lay = ref.layers(waypoints, REF_M, robot.lower, robot.upper)
    grid, nodes = ref.dp_open(lay, MAX_STEP, start_index)
    assert np.isfinite(grid)
    cost, _ = ref.refine(
        waypoints,
        lay,
        nodes,
        MAX_STEP,
        robot.lower,
        robot.upper,
        fixed_first=start_index is not None,
    )
    return cost, lay


def test_open_line_matches_the_reference(arm):
    result = plan(arm, "position", LINE, max_step=MAX_STEP)
    cost = assert_valid(arm, result, LINE)
    best, _ = reference_open(arm, LINE)
    assert abs(cost - best) <= 0.02 * best, (cost, best)
    assert result.info["finder"] == ["sweep"]
    assert result.optimality.startswith("grid cost exact over the sample graph")
    assert result.resolution == MAX_STEP / 2  # the default for a one-dimensional self-motion
    # between waypoints: the joint midpoint's tool error, measured here, is the reported one
    mids = []
    for k in range(len(LINE) - 1):
        qm = result.q[k] + ref.wrap(result.q[k + 1] - result.q[k]) / 2
        mids.append(np.linalg.norm(arm.frame_position(qm, "ee") - (LINE[k] + LINE[k + 1]) / 2))
    assert result.midpoint_error == pytest.approx(max(mids), rel=1e-6)
    assert result.midpoint_error < 2e-3  # m, with 2.4 cm between waypoints


def test_fixed_start_on_another_branch(arm):
    lay = ref.layers(LINE, REF_M, arm.lower, arm.upper)
    _, free_nodes = ref.dp_open(lay, MAX_STEP)
    # a start on the yaw branch the free optimum does not use, half a turn of φ away
    used = lay[0][2][free_nodes[0]]
    other = np.flatnonzero(lay[0][2] == (used + 2) % 4)
    start_index = int(other[len(other) // 2])
    start = lay[0][0][start_index]
    best, _ = reference_open(arm, LINE, start_index)
    result = plan(arm, "position", LINE, max_step=MAX_STEP, start=start)
    cost = assert_valid(arm, result, LINE, start=arm.wrap(start))
    assert abs(cost - best) <= 0.02 * best, (cost, best)
    assert result.start == arm.wrap(start).tolist()


def test_joint_limits_are_kept(limited_arm):
    result = plan(limited_arm, "position", LINE, max_step=MAX_STEP)
    cost = assert_valid(limited_arm, result, LINE)
    best, _ = reference_open(limited_arm, LINE)
    assert abs(cost - best) <= 0.02 * best, (cost, best)
    free = plan(
        Robot.from_urdf_string(ref.arm_urdf(), frame="ee"), "position", LINE, max_step=MAX_STEP
    )
    assert result.cost > 1.02 * free.cost  # the limits bind: the detour costs more than 2 %


def circle(k):
    t = np.linspace(0.0, 2 * np.pi, k, endpoint=False)
    return np.column_stack(
        [0.65 + 0.12 * np.cos(t), 0.1 + 0.06 * np.sin(t), 0.8 + 0.12 * np.sin(t)]
    )


def test_cyclic_circle_returns_to_its_start(arm):
    wp = circle(20)
    result = plan(arm, "position", wp, max_step=MAX_STEP, cyclic=True)
    cost = assert_valid(arm, result, wp, cyclic=True)
    lay = ref.layers(wp, REF_M, arm.lower, arm.upper)
    _, nodes = ref.dp_cyclic(lay, MAX_STEP)
    best, _ = ref.refine(wp, lay, nodes, MAX_STEP, arm.lower, arm.upper, cyclic=True)
    assert abs(cost - best) <= 0.02 * best, (cost, best)
    assert "branch and bound" in result.optimality


def test_cyclic_from_a_fixed_start(arm):
    wp = circle(20)
    lay = ref.layers(wp, REF_M, arm.lower, arm.upper)
    start = lay[0][0][0]
    fixed = [(lay[0][0][:1], lay[0][1][:1], lay[0][2][:1]), *lay[1:]]
    _, nodes = ref.dp_cyclic(fixed, MAX_STEP)
    best, _ = ref.refine(
        wp, fixed, nodes, MAX_STEP, arm.lower, arm.upper, cyclic=True, fixed_first=True
    )
    result = plan(arm, "position", wp, max_step=MAX_STEP, cyclic=True, start=start)
    cost = assert_valid(arm, result, wp, cyclic=True, start=arm.wrap(start))
    assert abs(cost - best) <= 0.02 * best, (cost, best)


def test_ca_finder_matches_the_reference(arm):
    wp = LINE[:5]
    result = plan(arm, "position", wp, max_step=MAX_STEP, finder="ca")
    cost = assert_valid(arm, result, wp)
    assert result.info["finder"] == ["ca"]
    best, _ = reference_open(arm, wp)
    assert abs(cost - best) <= 0.02 * best, (cost, best)


def test_unreachable_waypoint_is_named(arm):
    # reach from the shoulder (0, 0, H) is L2 + L3 + L4 = 1.2 m; the path leaves it in one
    # step (approached gradually, routes end earlier, by a needed jump near the boundary)
    wp = np.vstack([LINE[:8], line([1.4, 0.1, 0.6], [1.5, 0.1, 0.6], 5)])
    reach = np.hypot(np.hypot(wp[:, 0], wp[:, 1]), wp[:, 2] - ref.H)
    first_out = int(np.argmax(reach > 1.2))
    assert first_out == 8
    result = plan(arm, "position", wp, max_step=MAX_STEP)
    assert not result.feasible
    assert result.q.shape == (0, arm.nq)
    assert result.info["infeasible_waypoint"] == first_out
    assert result.info["infeasible_kind"] == "unreachable"
    assert f"waypoint {first_out} " in result.infeasible_reason
    json.dumps(result.to_dict())


def test_needed_jump_near_the_base_axis(arm):
    # passing 3 mm from the yaw axis, the yaw must turn half a turn within a few cm
    wp = line([0.12, 0.003, 0.9], [-0.12, 0.003, 0.9], 13)
    lay = ref.layers(wp, REF_M, arm.lower, arm.upper)  # the same dead layer at M = 120 … 1440
    grid, dead = ref.dp_open(lay, MAX_STEP)
    assert not np.isfinite(grid)
    result = plan(arm, "position", wp, max_step=MAX_STEP)
    assert not result.feasible
    assert result.info["infeasible_kind"] == "jump"
    assert result.info["infeasible_waypoint"] == dead
    assert result.info["needed_step"] > MAX_STEP


def test_joint_limit_that_ends_every_route_is_named():
    # the shoulder held within ±0.3 rad: rising, the tool leaves what the limits allow
    arm = Robot.from_urdf_string(
        ref.arm_urdf(limits=(0.3, 2.8, 2.8), lower=(-0.3, -2.8, -2.8)), frame="ee"
    )
    wp = line([0.7, 0.1, 0.5], [0.7, 0.1, 1.3], 41)
    lay = ref.layers(wp, 720, arm.lower, arm.upper)
    first_empty = next(k for k, layer in enumerate(lay) if len(layer[0]) == 0)
    grid, dead = ref.dp_open(lay, MAX_STEP)
    assert not np.isfinite(grid) and dead == first_empty
    result = plan(arm, "position", wp, max_step=MAX_STEP)
    assert not result.feasible
    assert result.info["infeasible_waypoint"] == first_empty
    assert result.info["infeasible_kind"] == "limit"
    assert "outside the joint limits" in result.infeasible_reason


def test_obstacle_is_avoided_on_and_between_waypoints():
    from smm_pin.collision import scene_from_dict

    wp = LINE[3:10]
    arm = Robot.from_urdf_string(ref.arm_urdf(geometry=True), frame="ee")
    free = plan(arm, "position", wp, max_step=MAX_STEP)
    assert free.feasible
    # a ball on the free plan's elbow (joint 4's origin) at the middle waypoint
    k = len(wp) // 2
    elbow = arm.frame_placement(free.q[k], "l4").translation
    scene = scene_from_dict(
        {
            "obstacles": [
                {"name": "ball", "shape": "sphere", "radius": 0.05, "pose": [*elbow, 0, 0, 0]}
            ]
        }
    )
    result = plan(arm, "position", wp, max_step=MAX_STEP, scene=scene)
    cost = assert_valid(arm, result, wp)
    collided = smm_pin_load(arm, scene)
    assert not collided.feasible(free.q[k])  # the free plan hits the ball
    # every configuration and 20 points along every step are free
    for qa, qb in zip(result.q[:-1], result.q[1:], strict=True):
        t = np.linspace(0.0, 1.0, 21)[:, None]
        assert np.all(collided.feasible(collided.wrap(qa + t * ref.wrap(qb - qa))))
    assert cost >= free.cost - 1e-9
    assert result.info["finder"] == ["sweep"]


def test_waypoint_blocked_by_an_obstacle_is_named():
    from smm_pin.collision import scene_from_dict

    arm = Robot.from_urdf_string(ref.arm_urdf(geometry=True), frame="ee")
    centre, radius = LINE[6], 0.05
    # the tool tip ends the last link's cylinder: a target inside the ball collides always
    inside = np.linalg.norm(LINE - centre, axis=1) < radius
    first = int(np.argmax(inside))
    scene = scene_from_dict(
        {
            "obstacles": [
                {"name": "ball", "shape": "sphere", "radius": radius, "pose": [*centre, 0, 0, 0]}
            ]
        }
    )
    result = plan(arm, "position", LINE, max_step=MAX_STEP, scene=scene)
    assert not result.feasible
    assert result.info["infeasible_waypoint"] == first
    assert result.info["infeasible_kind"] == "collision"


def smm_pin_load(arm, scene):
    from smm_pin import load_robot

    return load_robot(arm, scene=scene)


def test_bad_input_is_refused(arm):
    with pytest.raises(InvalidParameter, match="length"):
        plan(arm, "position", LINE, cost="time")
    with pytest.raises(InvalidParameter, match="task error"):
        plan(arm, "position", LINE, start=[0.0, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidParameter, match="waypoint 3"):
        bad = LINE.copy()
        bad[3, 1] = np.nan
        plan(arm, "position", bad)
    with pytest.raises(InvalidParameter, match="K ≥ 2"):
        plan(arm, "position", LINE[:1])
    with pytest.raises(InvalidParameter, match="max_step"):
        plan(arm, "position", LINE, max_step=0.0)
    with pytest.raises(SmmError, match="weights"):
        plan(arm, "position", LINE, weights=[1.0, -1.0, 1.0, 1.0])


def test_weights_change_the_cost_they_measure(arm):
    w = np.array([3.0, 1.0, 1.0, 1.0])
    result = plan(arm, "position", LINE, max_step=MAX_STEP, weights=w)
    assert result.feasible
    steps = ref.wrap(np.diff(result.q, axis=0))
    assert result.cost == pytest.approx(np.linalg.norm(steps * w, axis=1).sum(), rel=1e-9)


# -- the pieces, against brute force -----------------------------------------------------


def random_layers(rng, k_layers, size):
    return [rng.integers(1, size + 1) for _ in range(k_layers)]


def random_edges(rng, sizes, cyclic, density=0.5):
    out = []
    pairs = len(sizes) if cyclic else len(sizes) - 1
    for k in range(pairs):
        a, b = sizes[k], sizes[(k + 1) % len(sizes)]
        keep = rng.random((a, b)) < density
        i, j = np.nonzero(keep)
        order = np.argsort(j, kind="stable")
        w = rng.uniform(0.1, 1.0, size=i.size)
        out.append(Edges(i[order], j[order], w[order], a, b))
    return out


def brute(sizes, edges, cyclic):
    weight = [
        dict(zip(zip(e.src.tolist(), e.dst.tolist(), strict=True), e.w.tolist(), strict=True))
        for e in edges
    ]
    best = np.inf
    for route in itertools.product(*[range(s) for s in sizes]):
        ends = (*route[1:], route[0]) if cyclic else route[1:]
        hops = list(zip(route[: len(ends)], ends, strict=True))
        total = 0.0
        for k, hop in enumerate(hops):
            if hop not in weight[k]:
                total = np.inf
                break
            total += weight[k][hop]
        best = min(best, total)
    return best


@pytest.mark.parametrize("cyclic", [False, True])
def test_dynamic_program_is_exact_on_random_graphs(cyclic):
    rng = np.random.default_rng(7)
    for _ in range(40):
        sizes = [int(s) for s in random_layers(rng, 5, 4)]
        edges = random_edges(rng, sizes, cyclic)
        truth = brute(sizes, edges, cyclic)
        if cyclic:
            got = cyclic_route(sizes, edges)
        else:
            got = open_route(np.zeros(sizes[0]), edges)
        if not np.isfinite(truth):
            assert got.nodes is None
            continue
        assert got.exact and got.cost == pytest.approx(truth, rel=1e-12)
        hops = list(zip(got.nodes[:-1], got.nodes[1:], strict=True))
        if cyclic:
            hops.append((got.nodes[-1], got.nodes[0]))
        total = 0.0
        for e, (i, j) in zip(edges, hops, strict=True):
            hit = np.flatnonzero((e.src == i) & (e.dst == j))
            assert hit.size == 1
            total += e.w[hit[0]]
        assert total == pytest.approx(truth, rel=1e-12)


def test_cyclic_budget_reports_a_bound():
    rng = np.random.default_rng(3)
    sizes = [6] * 5
    edges = random_edges(rng, sizes, True, density=0.9)
    truth = brute(sizes, edges, True)
    got = cyclic_route(sizes, edges, max_starts=1)
    assert got.cost >= truth - 1e-12
    if not got.exact:
        assert got.lower_bound <= truth + 1e-12


def test_thinning_is_a_resolution_net_on_the_circle():
    rng = np.random.default_rng(5)
    periodic = np.array([True, False, True])
    lower = np.array([-np.pi, -1.0, -np.pi])
    n = 1500
    q = np.column_stack(
        [rng.uniform(-np.pi, np.pi, n), rng.uniform(-1, 1, n), rng.uniform(-np.pi, np.pi, n)]
    )
    labels = rng.integers(0, 2, n)
    res = 0.3
    keep = thin(q, labels, res, periodic, lower)
    assert keep.size < q.shape[0]
    for c in (0, 1):
        kept = q[keep][labels[keep] == c]
        pts = q[labels == c]
        d = np.abs(pts[:, None, :] - kept[None, :, :])
        d[..., periodic] = np.minimum(d[..., periodic], 2 * np.pi - d[..., periodic])
        assert d.max(axis=2).min(axis=1).max() <= res + 1e-12


def test_edges_wrap_around_pi():
    periodic = np.array([True, False])
    lower, upper = np.array([-np.pi, -1.0]), np.array([np.pi, 1.0])
    a = np.array([[np.pi - 0.02, 0.0]])
    b = np.array([[-np.pi + 0.03, 0.04], [0.0, 0.0], [-np.pi + 0.2, 0.0]])
    e = layer_edges(a, b, periodic, lower, upper, 0.1, np.ones(2))
    assert e.dst.tolist() == [0]
    assert e.w[0] == pytest.approx(np.hypot(0.05, 0.04))


def test_component_change_is_reported_where_the_plan_leaves_its_continuation():
    from smm_pin.motion.plan.graph import component_changes

    labels = [np.array([0, 0, 1, 1]), np.array([0, 0, 1, 1]), np.array([0, 1])]
    # layer 0 → 1: component 0 continues as 0, component 1 as 1, one cross edge 1 → 0;
    # layer 1 → 2: both components flow into layer 2's component 0, except one edge
    e01 = Edges(np.array([0, 1, 2, 0, 2, 3]), np.array([0, 1, 1, 2, 3, 3]), np.ones(6), 4, 4)
    order = np.argsort(e01.dst, kind="stable")
    e01 = Edges(e01.src[order], e01.dst[order], e01.w[order], 4, 4)
    e12 = Edges(np.array([0, 1, 2, 3, 3]), np.array([0, 0, 0, 0, 1]), np.ones(5), 4, 2)
    assert component_changes(labels, [e01, e12], np.array([0, 0, 0])) == []
    assert component_changes(labels, [e01, e12], np.array([2, 1, 0])) == [1]
    assert component_changes(labels, [e01, e12], np.array([3, 3, 1])) == [2]


def test_a_graph_over_the_memory_budget_is_refused(arm, monkeypatch):
    from smm_pin.exceptions import MemoryBudgetExceeded

    monkeypatch.setenv("SMM_MEMORY_BUDGET", "1M")
    with pytest.raises(MemoryBudgetExceeded, match="coarser resolution"):
        plan(arm, "position", LINE, max_step=MAX_STEP, resolution=0.01)


def test_panda_pose_path_keeps_every_bound(panda):
    import pinocchio as pin

    ready = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    placement = panda.frame_placement(ready)
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    xyz = placement.translation + np.linspace(0.0, 0.04, 6)[:, None] * np.array([0, 1.0, 0])
    wp = np.column_stack([xyz, np.tile(rpy, (6, 1))])
    result = plan(panda, "pose", wp, max_step=MAX_STEP)
    assert result.feasible, result.infeasible_reason
    for q, target in zip(result.q, wp, strict=True):
        got = panda.frame_placement(q)
        want = pin.SE3(pin.rpy.rpyToMatrix(*target[3:]), target[:3])
        assert np.linalg.norm(pin.log6(want.actInv(got)).vector) <= 1e-9
    assert np.all(result.q >= panda.lower) and np.all(result.q <= panda.upper)
    assert np.abs(np.diff(result.q, axis=0)).max() <= MAX_STEP + 1e-9
    assert result.info["finder"] == ["sweep"]
    assert result.midpoint_error < 1e-4  # 8 mm between waypoints, orientation fixed
    grid = plan(panda, "pose", wp, max_step=MAX_STEP, refine=False)
    assert grid.cost == pytest.approx(grid.grid_cost, rel=1e-12)
    assert grid.grid_cost == pytest.approx(result.grid_cost, rel=1e-12)
    assert result.cost <= grid.cost + 1e-12


def test_neighbour_pairs_equal_brute_force():
    from smm_pin.motion.plan.graph import cross_pairs

    rng = np.random.default_rng(11)
    periodic = np.array([True, False, True, False])
    lower = np.array([-np.pi, -1.0, -np.pi, 0.0])
    upper = np.array([np.pi, 1.0, np.pi, 0.5])
    # clustered points: many neighbours per point, so the k-nearest rounds are exercised
    centres = rng.uniform(lower, upper, size=(5, 4))
    a = np.clip(centres[rng.integers(0, 5, 600)] + rng.normal(0, 0.1, (600, 4)), lower, upper)
    b = np.clip(centres[rng.integers(0, 5, 500)] + rng.normal(0, 0.1, (500, 4)), lower, upper)
    a[:, periodic] = ref.wrap(a[:, periodic])
    b[:, periodic] = ref.wrap(b[:, periodic])
    r = 0.15
    i, j, delta = cross_pairs(a, b, periodic, lower, upper, r)
    d = b[None, :, :] - a[:, None, :]
    d[..., periodic] = ref.wrap(d[..., periodic])
    truth = np.argwhere(np.abs(d).max(axis=2) <= r)
    got = np.column_stack([i, j])
    assert sorted(map(tuple, got.tolist())) == sorted(map(tuple, truth.tolist()))
    assert np.all(np.diff(j) >= 0)
    assert np.allclose(np.abs(delta), np.abs(d[i, j]), atol=1e-12)
    assert np.bincount(j).max() > 16  # some rows needed a second round


def test_sparse_whole_path_step_matches_the_dense_one(arm, monkeypatch):
    import smm_pin.motion.plan.refine as refine_module

    dense = plan(arm, "position", LINE, max_step=MAX_STEP)
    monkeypatch.setattr(refine_module, "DENSE_UNKNOWNS", 0)  # as a long path would
    sparse = plan(arm, "position", LINE, max_step=MAX_STEP)
    assert_valid(arm, sparse, LINE)
    assert sparse.cost == pytest.approx(dense.cost, rel=1e-6)
