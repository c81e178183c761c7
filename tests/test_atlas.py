"""Continuation on dh5 at the paper's target: chart count, residuals, coverage, components."""

from __future__ import annotations

import math

import numpy as np
import pytest

import smm_pin
from smm_pin.atlas import all_components, build_atlas, tangent_space
from smm_pin.bench.atlas import DH5_LARGEST_SEED
from smm_pin.components.neighbors import coverage_distance
from smm_pin.exceptions import InvalidParameter, SingularConfiguration
from smm_pin.manifold import ManifoldSet

from helpers import PAPER_TARGET, assert_finite

PAPER_CHARTS = 2227
SIGMA = 0.3


@pytest.fixture(scope="module")
def atlas(paper_task) -> ManifoldSet:
    return build_atlas(paper_task, np.array(DH5_LARGEST_SEED))


@pytest.fixture(scope="module")
def swept(paper_task) -> ManifoldSet:
    sweep = pytest.importorskip("smm_pin.sweep")
    return sweep.sweep(paper_task, n=300, cluster="grid")


@pytest.fixture(scope="module")
def every(paper_task) -> ManifoldSet:
    return all_components(paper_task)


def test_chart_count_of_the_order_of_the_paper(atlas):
    k = atlas.info["charts"]
    assert abs(k - PAPER_CHARTS) <= 0.3 * PAPER_CHARTS, k
    assert atlas.info["complete"] and atlas.info["unbounded_charts"] == 0
    assert atlas.n_components == 1 and atlas.points == k
    assert atlas.method == "atlas" and atlas.info["dimension"] == 2


def test_every_centre_on_the_manifold(atlas, paper_task):
    err = paper_task.errors(atlas.q)
    assert err.max() <= 1e-10
    assert atlas.max_residual <= 1e-10
    np.testing.assert_allclose(atlas.arrays["chart_residual"], err, atol=1e-12)


def test_chart_arrays(atlas, paper_task, dh5):
    a = atlas.arrays
    k, n = atlas.q.shape
    for name in ("chart_centres", "chart_bases", "chart_vertices", "chart_residual"):
        assert_finite(a[name], name)
    np.testing.assert_array_equal(a["chart_centres"], atlas.q)
    assert a["chart_bases"].shape == (k, n, 2)
    off = a["chart_vertex_offsets"]
    assert off.shape == (k + 1,) and off[0] == 0 and off[-1] == len(a["chart_vertices"])
    assert np.all(np.diff(off) >= 3)  # every domain is a polygon
    e = a["chart_edges"]
    assert e.ndim == 2 and e.shape[1] == 2 and np.all(e[:, 0] < e[:, 1]) and e.max() < k
    np.testing.assert_array_equal(a["chart_component"], atlas.component)
    # domains: counter-clockwise polygons inside the initial square, containing the centre
    for c in range(0, k, 97):
        v = a["chart_vertices"][off[c] : off[c + 1]]
        x, y = v[:, 0], v[:, 1]
        assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0
        assert np.all(np.abs(v) <= SIGMA + 1e-12)
        assert np.all(np.linalg.norm(v, axis=1) <= SIGMA * (1 + 1e-9))  # bounded
    # tangent bases: orthonormal and in the null space of J
    for c in range(0, k, 97):
        phi = a["chart_bases"][c]
        np.testing.assert_allclose(phi.T @ phi, np.eye(2), atol=1e-12)
        assert np.abs(paper_task.jacobian(atlas.q[c]) @ phi).max() < 1e-10
    # adjacent charts are close (walking the edges moves along the manifold)
    d = dh5.distance(atlas.q[e[:, 0]], atlas.q[e[:, 1]])
    assert d.max() < 2 * SIGMA


def test_seed_on_the_largest_swept_manifold(swept, dh5):
    sizes = swept.component_sizes
    big = swept.component_points(swept.labels[int(np.argmax(sizes))])
    d = coverage_distance(np.array([DH5_LARGEST_SEED]), big, dh5.periodic)
    assert d[0] < 0.05


def test_coverage_of_the_swept_manifold(atlas, swept, dh5):
    """Every sweep point (N = 300) of that manifold lies within about σ of a chart centre."""
    big = swept.component_points(swept.labels[int(np.argmax(swept.component_sizes))])
    d = coverage_distance(big, atlas.q, dh5.periodic)
    assert d.max() <= 1.05 * SIGMA, d.max()
    # and the atlas does not leak onto the other manifold
    small = swept.component_points(swept.labels[int(np.argmin(swept.component_sizes))])
    assert coverage_distance(small, atlas.q, dh5.periodic).min() > 2 * SIGMA


def test_all_components_matches_the_sweep(every, swept, dh5):
    assert every.n_components == swept.n_components == 2
    assert every.info["finder"] == "sweep" and every.info["seeding"] == "finder"
    assert every.info["finder_components"] == swept.n_components
    assert every.info["finder_points_covered"] == every.info["finder_points_checked"] > 0
    assert every.info["disagreements"] == [] and every.info["complete"]
    assert every.info["component_singular"] == [False, False]
    assert every.max_residual <= 1e-10
    # each swept manifold is covered by exactly one labelled atlas
    for label in swept.labels:
        pts = swept.component_points(label)
        near = [
            coverage_distance(pts, every.component_points(k), dh5.periodic) for k in every.labels
        ]
        best = [float(np.max(d)) for d in near]
        assert min(best) <= 1.05 * SIGMA
        assert sorted(best)[1] > 2 * SIGMA


def test_all_components_from_random_starts_only(paper_task, every):
    random_only = all_components(paper_task, seeding="random", starts=60, rng=3)
    info = random_only.info
    assert random_only.n_components == every.n_components
    assert "finder" not in info and info["seeding"] == "random"
    # per-component hits; the Good–Turing stopping rule met; never "complete"
    assert len(info["component_hits"]) == random_only.n_components
    assert sum(info["component_hits"]) == info["samples"] <= info["starts_tried"]
    assert info["starts_tried"] % 60 == 0
    assert info["unseen_mass"] <= info["unseen_bound"] and info["unseen_bound_met"]
    assert info["samples"] >= info["min_hits"] == 300
    assert info["complete"] is False


def test_result_file_round_trip(atlas, tmp_path):
    path = atlas.save(tmp_path / "atlas.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert {"q", "component", "meta", "chart_bases", "chart_edges"} <= set(npz.files)
    back = ManifoldSet.load(path)
    for name, arr in atlas.arrays.items():
        np.testing.assert_array_equal(back.arrays[name], arr)
    assert back.summary()["charts"] == atlas.info["charts"]


def test_random_seed_and_reproducible(paper_task):
    a = build_atlas(paper_task, sigma=0.6, epsilon=0.2, rng=5)
    b = build_atlas(paper_task, sigma=0.6, epsilon=0.2, rng=5)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.max_residual <= 1e-10 and a.info["complete"]


def test_seed_is_projected(paper_task):
    off = np.array(DH5_LARGEST_SEED) + 0.05
    res = build_atlas(paper_task, off, sigma=0.6, epsilon=0.2, max_charts=5)
    assert paper_task.error(res.q[0]) <= 1e-10
    assert res.info["charts"] == 5 and not res.info["complete"]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"sigma": -1.0},
        {"sigma": float("nan")},
        {"epsilon": 0.0},
        {"theta": 2.0},
        {"beta": 1.5},
        {"alpha_min": 0.0},
        {"max_charts": 0},
        {"max_charts": 2.5},
    ],
)
def test_bad_parameters(paper_task, kwargs):
    with pytest.raises(InvalidParameter):
        build_atlas(paper_task, np.array(DH5_LARGEST_SEED), **kwargs)


def test_bad_seed(paper_task):
    with pytest.raises(InvalidParameter):
        build_atlas(paper_task, [0.0, 1.0])
    with pytest.raises(InvalidParameter):
        build_atlas(paper_task, [0.0, math.nan, 0.0, 0.0, 0.0])


def test_singular_seed_detected(dh5):
    # fully stretched arm: the only configurations reaching (1, 0, 0) are singular
    task = smm_pin.PositionTask(dh5, (1.0, 0.0, 0.0))
    assert tangent_space(task, np.zeros(5)).singular
    with pytest.raises(SingularConfiguration):
        build_atlas(task, np.zeros(5))


def test_unreachable_target(dh5):
    task = smm_pin.PositionTask(dh5, (2.0, 0.0, 0.0))
    for r in (build_atlas(task, starts=5), all_components(task)):
        assert r.points == 0 and r.n_components == 0
        assert "unreachable" in r.info["empty_reason"]
    assert not build_atlas(task, starts=5).info["complete"]
    # the sweep proves the set empty (beyond reach): complete as the finder says
    every = all_components(task)
    assert every.info["complete"] == every.info["finder_complete"]
    r = all_components(task, seeding="random", starts=5, max_starts=10)
    assert r.points == 0 and r.info["starts_tried"] == 10 and not r.info["complete"]
    assert "no random start converged" in r.info["empty_reason"]


def test_paper_target_constant():
    assert PAPER_TARGET == (0.2, 0.0, 0.3)
