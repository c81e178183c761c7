"""Topology of components (smm_pin.topology), against references built here.

Synthetic surfaces in the joint torus with known χ and genus go through the
same complex builders as results (the sweep grid builder, the CA's occupied
cubes); robot cases are checked against analysis (the Panda axis task: curve ×
joint 7's range, the curve's own H_1 by persistent homology) and against a
second, independent computation (the CA's thickening, gudhi persistence).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from reference import random_reachable

import smm_pin
from smm_pin.cli.main import main
from smm_pin.kinematics.angles import wrapped_delta
from smm_pin.topology import component_topology, cube_complex, grid_complex, winding_lattice
from smm_pin.topology.invariants import component_invariants
from smm_pin.topology.turns import hermite_basis

gudhi = pytest.importorskip("gudhi")
PI = math.pi


# ------------------------------------------------------------------ references built here
def grid_surface(axes, closed, branches, *, periodic, lower, upper, margin=None, pairs=()):
    """Points of ``branches`` (callables of the grid coordinates → (…, n)) on a grid."""
    mesh = np.meshgrid(*axes, indexing="ij")
    qs = np.stack([np.asarray(b(*mesh), dtype=float) for b in branches], axis=-2)  # (*S, B, n)
    ok = np.isfinite(qs).all(axis=-1)
    fold_ok = None if margin is None else (margin(*mesh) >= 0)[..., None]
    if margin is not None:
        ok &= fold_ok
    cx = grid_complex(
        qs[ok],
        ok,
        np.zeros(int(ok.sum()), dtype=np.int64),
        closed,
        periodic=periodic,
        lower=lower,
        upper=upper,
        fold_ok=fold_ok,
        fold_pairs=[pairs] if margin is not None else (),
    )
    return cx


def shape_of(cx, k=0):
    inv = component_invariants(cx, k)
    turns, _, _ = winding_lattice(inv.q, inv.edges, cx.periodic)
    return inv, turns


def test_grid_torus_is_closed_genus_one_turning_both_joints():
    t = np.linspace(-PI, PI, 41)
    cx = grid_surface(
        [t, t], [True, True], [lambda a, b: np.stack([a, b, 0 * a], -1)],
        periodic=[True] * 3, lower=[-PI] * 3, upper=[PI] * 3,
    )  # fmt: skip
    inv, turns = shape_of(cx)
    assert inv.euler_characteristic == 0 and inv.boundary == [] and inv.orientable
    assert turns == [[1, 0, 0], [0, 1, 0]] and inv.pieces == 1


def test_grid_sphere_from_two_sheets_glued_at_the_fold():
    """z = ±√(1 − x² − y²) over the disk: two branches meeting on the fold x² + y² = 1."""
    x = np.linspace(-1.3, 1.3, 53)

    def sheet(sign):
        return lambda a, b: np.stack(
            [a, b, sign * np.sqrt(np.clip(1 - a * a - b * b, 0, None))], -1
        )

    cx = grid_surface(
        [x, x], [False, False], [sheet(1), sheet(-1)], periodic=[False] * 3,
        lower=[-2] * 3, upper=[2] * 3, margin=lambda a, b: 1 - a * a - b * b, pairs=((0, 1),),
    )  # fmt: skip
    inv, turns = shape_of(cx)
    assert inv.euler_characteristic == 2 and inv.boundary == [] and inv.orientable is True
    assert turns == [] and inv.singular_cells == 0


def test_grid_disk_and_annulus_cut_by_joint_limits():
    s = np.linspace(-1.0, 1.0, 21)
    disk = grid_surface(
        [s, s], [False, False], [lambda a, b: np.stack([a, b, 0 * a], -1)],
        periodic=[False, False, True], lower=[-1, -1, -PI], upper=[1, 1, PI],
    )  # fmt: skip
    inv, turns = shape_of(disk)
    assert inv.euler_characteristic == 1 and len(inv.boundary) == 1 and turns == []
    assert set(inv.boundary[0]["cut_by"]) == {"joint limit 0", "joint limit 1"}
    t = np.linspace(-PI, PI, 41)
    ann = grid_surface(
        [t, s], [True, False], [lambda a, b: np.stack([a, b, 0.3 * np.sin(a)], -1)],
        periodic=[True, False, True], lower=[-PI, -1, -PI], upper=[PI, 1, PI],
    )  # fmt: skip
    inv, turns = shape_of(ann)
    assert inv.euler_characteristic == 0 and len(inv.boundary) == 2 and turns == [[1, 0, 0]]
    assert all(b["cut_by"] == ["joint limit 1"] for b in inv.boundary)


def occupied(f, k=64):
    """Cells of a periodic k³ grid over [−π, π)³ where f changes sign at the corners."""
    g = np.linspace(-PI, PI, k + 1)
    v = f(*np.meshgrid(g, g, g, indexing="ij"))
    corners = [v[i : k + i, j : k + j, m : k + m] for i in (0, 1) for j in (0, 1) for m in (0, 1)]
    lo, hi = np.minimum.reduce(corners), np.maximum.reduce(corners)
    cells = np.argwhere((lo <= 0) & (hi >= 0))
    h = 2 * PI / k
    cx = cube_complex(
        cells, np.zeros(len(cells), dtype=np.int64), [k] * 3, q=-PI + (cells + 0.5) * h,
        periodic=[True] * 3, lower=[-PI] * 3, upper=[PI] * 3, dimension=2,
    )  # fmt: skip
    return cx


@pytest.mark.parametrize(
    ("name", "f", "chi", "turns"),
    [
        ("sphere", lambda x, y, z: x * x + y * y + z * z - 2.0, 2, []),
        ("genus 2", lambda x, y, z: ((x * x / 4 + y * y / 4) ** 2 - (x * x - y * y) / 4) ** 2
         + z * z / 4 - 0.02, -2, []),  # a thickened figure eight
        ("tube around joint 0", lambda x, y, z: y * y + z * z - 1.0, 0, [[1, 0, 0]]),
    ],
)  # fmt: skip
def test_cubes_of_known_surfaces(name, f, chi, turns):
    cx = occupied(f)
    inv, got = shape_of(cx)
    assert inv.euler_characteristic == chi, name
    assert got == turns and inv.pieces == 1 and inv.boundary == []


def test_turns_of_a_torus_knot_curve_and_hermite_basis():
    t = np.linspace(0, 2 * PI, 200, endpoint=False)
    q = np.stack([np.mod(2 * t + PI, 2 * PI) - PI, np.mod(3 * t + PI, 2 * PI) - PI, 0 * t], 1)
    e = np.stack([np.arange(200), (np.arange(200) + 1) % 200], 1)
    assert winding_lattice(q, e, [True] * 3)[0] == [[2, 3, 0]]
    assert hermite_basis([[2, 4], [4, 2]]) == [[2, 4], [0, 6]]  # det 12, one lattice


# ------------------------------------------------------------------ robots
def persistent_loops(points, periodic, landmarks=600, life=3.0):
    """H_1 classes of a point set living > ``life`` covering radii (gudhi Rips, Z/2)."""
    idx = [0]
    d = np.linalg.norm(wrapped_delta(points, points[0], periodic), axis=1)
    for _ in range(min(landmarks, len(points)) - 1):
        i = int(np.argmax(d))
        idx.append(i)
        d = np.minimum(d, np.linalg.norm(wrapped_delta(points, points[i], periodic), axis=1))
    cov = float(d.max())
    lm = points[idx]
    dist = np.linalg.norm(wrapped_delta(lm[:, None, :], lm[None, :, :], periodic), axis=2)
    st = gudhi.RipsComplex(distance_matrix=dist, max_edge_length=6 * cov).create_simplex_tree(1)
    st.collapse_edges()
    st.expansion(2)
    st.compute_persistence(homology_coeff_field=2)
    bars = st.persistence_intervals_in_dimension(1)
    return int(np.sum(np.minimum(bars[:, 1], 6 * cov) - bars[:, 0] > life * cov))


@pytest.fixture(scope="module")
def paper(paper_task):
    from smm_pin.sweep import sweep

    result = sweep(paper_task, n=300)
    return result, component_topology(result, robot=paper_task.robot, task=paper_task)


def test_paper_case_agrees_across_resolutions_ca_and_persistence(paper, paper_task):
    """dh5 at [0.2, 0, 0.3]: a closed genus-5 surface and a torus, checked three ways."""
    from smm_pin.ca import cellular_automata

    result, rep = paper
    assert [c.confidence for c in rep.components] == ["checked", "checked"]
    assert rep.check_resolution["n"] == 150
    robot = paper_task.robot
    ca = cellular_automata(paper_task, cell=0.15)
    ca_rep = component_topology(ca, robot=robot, task=paper_task)
    assert ca.n_components == result.n_components == 2
    # the CA's own check: its cubes merged twice as coarsely give the same answer
    assert [c.confidence for c in ca_rep.components] == ["checked", "checked"]
    for c in rep.components:
        assert c.closed and c.orientable and c.genus == (2 - c.euler_characteristic) // 2
        # the CA's union of 5-cubes, a different complex, nearest component
        pts = result.component_points(c.component)[::97]
        from smm_pin.components.neighbors import WrappedKDTree

        _, i = WrappedKDTree(ca.q, robot.periodic).query(pts)
        other = ca_rep.components[int(np.bincount(ca.component[i]).argmax())]
        assert other.euler_characteristic == c.euler_characteristic
        assert other.full_turns == c.full_turns and other.closed
        # persistent homology of the points: b1 = 2 − χ for a closed orientable surface
        loops = persistent_loops(result.component_points(c.component)[::5], robot.periodic)
        assert loops == 2 - c.euler_characteristic
    assert [c.genus for c in rep.components] == [5, 1]
    assert rep.components[1].turning_joints == ["joint1"]


@pytest.mark.parametrize("seed", [1, 5])
def test_dh5_random_targets_sweep_and_ca(dh5, seed):
    """Targets from FK of seeded configurations. Without junctions (seed 5) every sweep
    component is checked (N and N/2) and has the χ and full turns of the CA's cubes, an
    independent complex. Through a junction (seed 1: a' = 0, a circle of q3 over one
    grid cell) the sweep's complex has no cells for that circle: the component is
    computed from the CA's cubes instead (the fallback, named in the notes), checked,
    with the answer of the CA run here."""
    from smm_pin.ca import cellular_automata
    from smm_pin.sweep import sweep

    task = smm_pin.PositionTask(dh5, dh5.frame_placement(random_reachable(dh5, seed)).translation)
    result = sweep(task, n=240)
    rep = component_topology(result, robot=dh5, task=task)
    ca = cellular_automata(task, cell=0.15)
    ca_rep = component_topology(ca, robot=dh5, task=task)
    assert len(rep.components) == result.n_components == ca.n_components > 0
    assert all(c.confidence == "checked" and c.closed for c in ca_rep.components)
    junctions = result.info.get("junctions", 0)
    assert junctions == (4 if seed == 1 else 0)
    by_size = sorted(ca_rep.components, key=lambda c: -c.points)
    for c, other in zip(rep.components, by_size, strict=True):
        if junctions:
            assert c.complex == "occupied cells" and any("junction" in n for n in c.notes)
            assert c.confidence == "checked" and c.closed
            assert c.euler_characteristic == other.euler_characteristic
            assert c.full_turns == other.full_turns
        else:
            assert c.confidence == "checked" and c.check["agrees"] and c.closed
            assert c.euler_characteristic == other.euler_characteristic
            assert c.full_turns == other.full_turns
            assert c.genus == (2 - c.euler_characteristic) // 2


def panda_axis(panda, seed):
    tool = panda.frame_placement(random_reachable(panda, seed))
    return smm_pin.AxisTask(panda, [*tool.translation, *tool.rotation[:, 2]], tool_axis="z")


@pytest.mark.parametrize("seed", [4, 14])
def test_panda_axis_components_are_disks_and_annuli(panda, seed):
    """Each component is (curve of joints 1–6) × joint 7's range: an arc gives a disk
    (χ 1, one boundary curve), a loop an annulus (χ 0, two), both cut by joint 7's limits.

    Loop or arc, by analysis of the curve itself: the task map is regular, so the curve
    is a compact 1-manifold whose ends lie on joint limits; it is a loop exactly when
    it reaches no limit of joints 1–6 (the sweep puts an arc's ends on the limit, to 1e-6)."""
    pytest.importorskip("ssik")
    from smm_pin.sweep import sweep

    task = panda_axis(panda, seed)
    result = sweep(task, n=40)
    rep = component_topology(result, robot=panda, task=task)
    kinds = set()
    for c in rep.components:
        pts = result.component_points(c.component)
        q7 = np.unique(pts[:, 6])
        assert q7.size == 40  # the product: every column of joint 7 holds the curve
        curve = pts[pts[:, 6] == q7[20], :6]
        to_limit = np.minimum(curve - panda.lower[:6], panda.upper[:6] - curve).min()
        loop = to_limit > 1e-3  # arcs end within 1e-6 rad of a limit here, loops stay > 0.1
        assert c.confidence == "checked", c.notes
        assert c.euler_characteristic == (0 if loop else 1)
        assert c.boundary_curves == (2 if loop else 1)
        assert all("joint limit panda_joint7" in b["cut_by"] for b in c.boundary)
        if loop:  # the two ends of joint 7's range, nothing else
            assert all(b["cut_by"] == ["joint limit panda_joint7"] for b in c.boundary)
        assert c.full_turns == []  # every Panda joint is bounded
        kinds.add("annulus" if loop else "disk")
    assert "disk" in kinds and (seed != 14 or "annulus" in kinds)


def test_cli_topology_json_and_bad_input(paper, tmp_path, capsys):
    result, _ = paper
    f = tmp_path / "s.npz"
    result.save(f)
    assert main(["topology", str(f), "--json", "--no-check"]) == 0
    out = json.loads(capsys.readouterr().out)
    comps = out["components"]
    assert [c["euler_characteristic"] for c in comps] == [-8, 0]
    for key in ("dimension", "closed", "boundary_curves", "orientable", "genus", "full_turns"):
        assert key in comps[0]
    assert main(["topology", str(tmp_path / "missing.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.npz" in err


def test_path_loop_performs_the_full_turn_the_topology_reports(paper, paper_task):
    """`smm path --loop`: a closed self-motion on the torus component turning joint 1
    (the frames' own winding, summed here), and 'none exists' for a joint it cannot turn."""
    from smm_pin.motion.path import self_motion_path
    from smm_pin.topology import complex_edges

    result, rep = paper
    torus = rep.components[1]
    assert torus.turning_joints == ["joint1"]
    result.arrays["grid_edges"] = complex_edges(result, paper_task.robot, paper_task)
    try:
        path = self_motion_path(result, component=1, turn="any", task=paper_task)
        q = path.q
        periodic = paper_task.robot.periodic
        assert np.abs(wrapped_delta(q[0], q[-1], periodic)).max() <= 1e-9  # closed
        assert paper_task.errors(q).max() <= 1e-9
        assert np.linalg.norm(wrapped_delta(q[1:], q[:-1], periodic), axis=1).max() <= 0.05 + 1e-9
        turns = np.sum(wrapped_delta(q[1:], q[:-1], periodic), axis=0) / (2 * PI)
        assert abs(abs(turns[0]) - 1) < 1e-9 and np.abs(turns[1:]).max() < 1e-9
        assert path.info["turn"]["joint"] == "joint1"
        with pytest.raises(smm_pin.PathNotFound, match="no full turn of joint5"):
            self_motion_path(result, component=1, turn="joint5", task=paper_task)
    finally:
        del result.arrays["grid_edges"]


@pytest.mark.parametrize("seed", [3])
def test_panda_pose_curves_are_arcs_or_loops_with_their_end_points(panda, seed):
    """r = 1: the pose task's curves (the sweep over q7). By the same analysis, a curve
    is a loop exactly when it reaches no joint limit; an arc has two end points there."""
    pytest.importorskip("ssik")
    from smm_pin.sweep import sweep

    task = smm_pin.PoseTask(panda, panda.frame_placement(random_reachable(panda, seed)))
    result = sweep(task, n=200)
    rep = component_topology(result, robot=panda, task=task)
    assert rep.components
    for c in rep.components:
        pts = result.component_points(c.component)
        loop = bool(np.minimum(pts - panda.lower, panda.upper - pts).min() > 1e-3)
        assert c.dimension == 1 and c.confidence == "checked"
        assert c.closed is loop and c.end_points == (0 if loop else 2)
        assert c.euler_characteristic == (0 if loop else 1)
        assert all(cut.startswith("joint limit") for b in c.boundary for cut in b["cut_by"])


def test_compare_column_plot_legend_and_path_cli(paper, tmp_path, capsys):
    """The topology reaches `smm compare` (a phrase per component), `smm plot --topology`
    and `smm path --loop` (the joint it turns, or exit 2 with one line)."""
    from smm_pin.compare import compare_results, result_topology

    result, _ = paper
    phrases = result_topology(result)
    assert phrases == [
        "0: closed, genus 5, turns joint1+joint2+joint3+joint4",
        "1: torus, turns joint1",
    ]
    cmp = compare_results({"sweep": result}, result.load_robot().periodic)
    cmp.topology = {"sweep": phrases}
    assert "| topology |" in cmp.table() and "genus 5" in cmp.table()
    f = tmp_path / "s.npz"
    result.save(f)
    assert main(["plot", str(f), "--topology", "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").stat().st_size > 0
    capsys.readouterr()
    assert main(["path", str(f), "--loop", "--component", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (
        out["turn"]["joint"] == "joint1" and out["closed"] and abs(out["turn"]["winding"][0]) == 1
    )
    assert main(["path", str(f), "--loop", "--turn", "joint5", "--component", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no full turn of joint5" in err


def test_bench_cases_registered_and_report_the_paper_case():
    """The `smm bench` cases exist and their figures are the topology (not a timing test)."""
    from smm_pin.bench.runner import cases

    names = cases()
    wanted = {"topology-paper-sweep", "topology-paper-sweep-nocheck", "topology-paper-hybrid"}
    assert wanted | {"hybrid-dh5-paper"} <= set(names)
    work, report = names["topology-paper-sweep"].setup()
    figures = report(work())
    assert figures["euler_characteristic"] == [-8, 0] and figures["genus"] == [5, 1]
    assert figures["confidence"] == ["checked", "checked"]
