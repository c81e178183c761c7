"""Comparing self-motion paths of two results of one task (analytic against numeric)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.cli.main import main
from smm_pin.components.neighbors import coverage_distance
from smm_pin.hybrid import hybrid
from smm_pin.kinematics.angles import wrapped_distance
from smm_pin.motion.path_compare import compare_paths, frechet_distance, hausdorff_distance
from smm_pin.sweep import sweep
from smm_pin.viz.compare_html import comparison_html, resample_indices

PAPER_TARGET = (0.2, 0.0, 0.3)


def brute_frechet(a, b, periodic) -> float:
    """The recursive definition, memoised (small inputs only)."""
    import functools

    d = wrapped_distance(a[:, None, :], b[None, :, :], periodic)

    @functools.cache
    def c(i: int, j: int) -> float:
        if i == 0 and j == 0:
            return d[0, 0]
        options = []
        if i > 0:
            options.append(c(i - 1, j))
        if j > 0:
            options.append(c(i, j - 1))
        if i > 0 and j > 0:
            options.append(c(i - 1, j - 1))
        return max(d[i, j], min(options))

    return float(c(len(a) - 1, len(b) - 1))


def test_frechet_matches_the_recursive_definition_and_wraps():
    rng = np.random.default_rng(0)
    periodic = np.array([True, False, True])
    for _ in range(5):
        a = rng.uniform(-np.pi, np.pi, size=(rng.integers(1, 9), 3))
        b = rng.uniform(-np.pi, np.pi, size=(rng.integers(1, 9), 3))
        assert frechet_distance(a, b, periodic) == pytest.approx(brute_frechet(a, b, periodic))
        assert hausdorff_distance(a, b, periodic) <= frechet_distance(a, b, periodic) + 1e-12
    # a path crossing ±π equals the same path written on the other side of the seam
    a = np.array([[3.1, 0.0], [-3.1, 0.0]])
    b = np.array([[3.1 - 2 * np.pi, 0.0], [-3.1 + 2 * np.pi, 0.0]])
    assert frechet_distance(a, b, np.array([True, False])) == pytest.approx(0.0, abs=1e-12)
    # order matters for Fréchet, not for Hausdorff
    c = np.array([[0.0], [1.0], [2.0]])
    assert frechet_distance(c, c[::-1], [False]) == pytest.approx(2.0)
    assert hausdorff_distance(c, c[::-1], [False]) == pytest.approx(0.0)


@pytest.fixture(scope="module")
def dh5_results():
    task = smm_pin.PositionTask(smm_pin.load_robot("dh5"), PAPER_TARGET)
    return task, sweep(task, n=200), all_components(task, rng=0)


def check_path(task, figures, path, step) -> None:
    assert task.errors(path.q).max() <= 1e-9  # every frame on the manifold
    assert figures["max_task_error"] <= 1e-9
    assert figures["max_step_rad"] <= step * (1 + 1e-9)
    assert figures["length_rad"] == pytest.approx(
        float(task.robot.distance(path.q[1:], path.q[:-1]).sum())
    )


def test_dh5_sweep_and_atlas_paths_agree(dh5_results):
    task, sw, at = dh5_results
    comp = sw.component_points(0)
    # a goal ≈ 2 rad away: the short way round the loop is unambiguous (a goal near the
    # antipode lets the two methods go opposite ways round, equally short)
    start = comp[100]
    goal = comp[int(np.argmin(np.abs(task.robot.distance(comp, start) - 2.0)))]
    cmp = compare_paths(sw, at, start=start, goal=goal, step=0.05)
    assert cmp.kind == "between" and cmp.names == ("sweep", "atlas")
    for f, p in zip(cmp.figures, cmp.paths, strict=True):
        check_path(task, f, p, 0.05)
        assert np.allclose(p.q[0], cmp.paths[0].q[0], atol=1e-6)  # same start, same goal
        assert np.allclose(p.q[-1], cmp.paths[0].q[-1], atol=1e-6)
    la, lb = (f["length_rad"] for f in cmp.figures)
    assert abs(la - lb) <= 0.1 * max(la, lb)  # both approximate the same short route
    assert cmp.hausdorff_rad <= cmp.frechet_rad <= 0.5
    both = cmp.to_manifold_set()
    assert both.method == "path-compare" and both.points == sum(p.points for p in cmp.paths)


def test_dh5_path_between_components_fails(dh5_results):
    _, sw, at = dh5_results
    with pytest.raises(smm_pin.PathNotFound, match="different components"):
        compare_paths(sw, at, start=sw.component_points(0)[0], goal=sw.component_points(1)[0])


def test_compare_needs_the_same_task(dh5_results):
    task, sw, _ = dh5_results
    other = sweep(smm_pin.PositionTask(task.robot, (0.25, 0.0, 0.3)), n=100)
    with pytest.raises(smm_pin.InvalidParameter, match="same robot and task"):
        compare_paths(sw, other)


def test_panda_pose_sweep_and_hybrid_paths_agree(panda):
    pytest.importorskip("ssik")
    q = np.random.default_rng(3).uniform(panda.lower, panda.upper)
    task = smm_pin.PoseTask(panda, panda.frame_placement(q))
    sw = sweep(task, n=300, refine=True)
    hy = hybrid(task, finder="sweep", sweep_n=300)
    assert hy.params["finder"] == "sweep" and hy.n_components == sw.n_components
    label = sw.labels[0]
    pts = sw.component_points(label)
    start, goal = pts[len(pts) // 4], pts[len(pts) // 2]
    cmp = compare_paths(sw, hy, start=start, goal=goal, step=0.05, names=("sweep", "hybrid"))
    for f, p in zip(cmp.figures, cmp.paths, strict=True):
        check_path(task, f, p, 0.05)
        assert task.robot.within_limits(p.q).all()
    # on a 1-D manifold the route is the arc between the two points: the hybrid path
    # covers the sweep's within a step; it is longer because a path first walks to the
    # graph node nearest its start and from the one nearest its goal (atlas chart
    # centres are up to σ = 0.3 apart), so Fréchet stays within σ / 2 + step
    sweep_path, hybrid_path = cmp.paths
    assert coverage_distance(sweep_path.q, hybrid_path.q, panda.periodic).max() <= 0.05
    assert cmp.frechet_rad <= 0.15 + 0.05
    other = next(k for k in sw.labels if k != label)
    with pytest.raises(smm_pin.PathNotFound):
        compare_paths(sw, hy, start=start, goal=sw.component_points(other)[0])


def nums(q) -> list[str]:
    return [f"{v:.9f}" for v in q]


def test_cli_path_compare_json_out_and_animate(tmp_path, capsys, dh5_results):
    _, sw, at = dh5_results
    a, b = sw.save(tmp_path / "sw.npz"), at.save(tmp_path / "at.npz")
    comp = sw.component_points(0)
    argv = ["path", str(a), "--compare", str(b), "--from", *nums(comp[100])]
    argv += ["--to", *nums(comp[len(comp) // 2]), "--json", "--out", str(tmp_path / "b.npz")]
    assert main(argv) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["method"] == "path-compare" and len(s["paths"]) == 2
    assert {"length_rad", "max_step_rad", "max_task_error", "seconds"} <= set(s["paths"][0])
    assert s["frechet_rad"] >= s["hausdorff_rad"] >= 0
    both = smm_pin.ManifoldSet.load(tmp_path / "b.npz")
    assert both.arrays["frames_a"].shape[1] == 5
    assert main(["animate", str(tmp_path / "b.npz"), "--html", str(tmp_path / "b.html")]) == 0
    page = (tmp_path / "b.html").read_text()
    assert "smm-counter" in page and f"{s['paths'][0]['length_rad']:.3f} rad" in page
    # different components: exit 2, one line
    capsys.readouterr()
    bad = ["path", str(a), "--compare", str(b), "--from", *nums(comp[0])]
    bad += ["--to", *nums(sw.component_points(1)[0])]
    assert main(bad) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "different components" in err[0]


def test_side_by_side_page_resamples_both_paths(dh5_results):
    _, sw, at = dh5_results
    comp = sw.component_points(0)
    cmp = compare_paths(sw, at, start=comp[100], goal=comp[400], step=0.1)
    page = comparison_html(cmp.to_manifold_set())
    n = max(p.points for p in cmp.paths)
    assert f'"frames": {n}' in page and "green ghost" in page
    idx = resample_indices(7, 12)
    assert idx[0] == 0 and idx[-1] == 6 and np.all(np.diff(idx) >= 0)
    with pytest.raises(smm_pin.InvalidParameter, match="path comparison"):
        comparison_html(sw)
