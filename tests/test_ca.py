"""The cellular-automata method: components, residuals, coverage, grid, seeding, CLI."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import smm_pin
from smm_pin.bench.ca import PANDA_READY, panda_axis_task
from smm_pin.ca import CellGrid, cellular_automata, miss_probability, stratified_sample
from smm_pin.ca.keyset import KeyMap
from smm_pin.cli.main import main
from smm_pin.components.neighbors import WrappedKDTree, coverage_distance
from smm_pin.exceptions import InvalidParameter
from smm_pin.kinematics.batch_task import BatchTask, newton_project
from smm_pin.sweep import sweep

DH5_CELL = 0.1
PANDA_CELL = 0.4


@pytest.fixture(scope="module")
def dh5_ca(paper_task):
    return cellular_automata(paper_task, cell=DH5_CELL)


@pytest.fixture(scope="module")
def dh5_sweep(paper_task):
    return sweep(paper_task, n=300, cluster="grid")


@pytest.fixture(scope="module")
def panda_task():
    return panda_axis_task()


@pytest.fixture(scope="module")
def panda_ca(panda_task):
    return cellular_automata(panda_task, cell=PANDA_CELL)


# -- dh5 at the paper's target ---------------------------------------------------------------
def test_dh5_same_components_as_sweep(dh5_ca, dh5_sweep):
    assert dh5_ca.method == "ca"
    assert dh5_ca.n_components == dh5_sweep.n_components == 2
    # the mapping sweep component → component of the nearest representative is one-to-one
    _, nearest = WrappedKDTree(dh5_ca.q, dh5_ca.load_robot().periodic).query(dh5_sweep.q)
    pairs = Counter(
        zip(dh5_sweep.component.tolist(), dh5_ca.component[nearest].tolist(), strict=True)
    )
    assert len(pairs) == 2 and {a for a, _ in pairs} == {b for _, b in pairs} == {0, 1}


def test_dh5_residuals(dh5_ca, paper_task):
    assert dh5_ca.max_residual <= 1e-9
    assert np.all(BatchTask(paper_task).errors(dh5_ca.q) <= 1e-9)
    some = np.random.default_rng(0).choice(dh5_ca.points, 200, replace=False)
    assert max(paper_task.error(q) for q in dh5_ca.q[some]) <= 1e-9  # Pinocchio itself


def test_dh5_covers_the_sweep(dh5_ca, dh5_sweep, dh5):
    grid = CellGrid(dh5, DH5_CELL)
    d = coverage_distance(dh5_sweep.q, dh5_ca.q, dh5.periodic)
    assert d.max() <= grid.diagonal
    occupied = set(grid.key(dh5_ca.arrays["cells"]).tolist())
    keys = grid.key(grid.index(dh5_sweep.q)).tolist()
    assert np.mean([k in occupied for k in keys]) >= 0.999  # the sweep's cells are found


def test_dh5_cells_and_info(dh5_ca, dh5):
    grid = CellGrid(dh5, DH5_CELL)
    cells = dh5_ca.arrays["cells"]
    assert cells.dtype == np.int64 and cells.shape == dh5_ca.q.shape
    assert np.unique(grid.key(cells)).size == dh5_ca.points  # one representative per cell
    assert grid.contains(dh5_ca.q, cells).all()
    info = dh5_ca.summary()
    for key in ("cells", "cells_visited", "cells_occupied", "components", "cells_per_second"):
        assert key in info
    assert info["cells_visited"] > info["cells_occupied"] == dh5_ca.points
    assert info["complete"] and sum(info["seed_hits"]) == info["seeds_converged"]
    assert info["grid_shape"] == [63] * 5


def test_dh5_components_are_face_connected_and_wrap(dh5_ca, dh5):
    grid = CellGrid(dh5, DH5_CELL)
    cells = [tuple(c) for c in dh5_ca.arrays["cells"].tolist()]
    label = dict(zip(cells, dh5_ca.component.tolist(), strict=True))
    shape = grid.shape.tolist()
    seen, wraps = set(), False
    for k in dh5_ca.labels:
        start = next(c for c in cells if label[c] == k)
        stack, comp = [start], {start}
        while stack:  # breadth over face neighbours, wrapping every (periodic) axis
            c = stack.pop()
            for a in range(5):
                for s in (-1, 1):
                    nb = list(c)
                    nb[a] = (nb[a] + s) % shape[a]
                    nb = tuple(nb)
                    if nb in label and nb not in comp:
                        assert label[nb] == k  # adjacent occupied cells share a label
                        wraps |= abs(nb[a] - c[a]) > 1
                        comp.add(nb)
                        stack.append(nb)
        assert len(comp) == dh5_ca.component_sizes[k]
        seen |= comp
    assert len(seen) == dh5_ca.points and wraps  # a component crosses ±π and stays one


def test_dh5_result_file_roundtrip(dh5_ca, tmp_path):
    path = dh5_ca.save(tmp_path / "ca.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert {"q", "component", "meta", "cells"} <= set(npz.files)
        meta = json.loads(str(npz["meta"]))
    assert meta["method"] == "ca" and meta["params"]["cell"] == DH5_CELL
    back = smm_pin.ManifoldSet.load(path)
    assert np.array_equal(back.arrays["cells"], dh5_ca.arrays["cells"])


# -- panda, axis task: 2-D manifolds in 7-D ----------------------------------------------------
def test_panda_axis_components_and_residuals(panda_ca, panda_task, panda):
    assert panda_task.redundancy == 2
    assert panda_ca.n_components == 3
    assert panda_ca.max_residual <= 1e-9
    assert max(panda_task.error(q) for q in panda_ca.q[::7]) <= 1e-9  # axis not reversed
    assert panda.within_limits(panda_ca.q, tol=0.0).all()
    # the ready configuration is on a manifold and its cell was found
    grid = CellGrid(panda, PANDA_CELL)
    ready = grid.key(grid.index(np.array([PANDA_READY])))[0]
    assert ready in set(grid.key(panda_ca.arrays["cells"]).tolist())


def test_panda_axis_independent_points_are_covered(panda_ca, panda_task, panda):
    # points of M found independently (random starts projected) lie in occupied cells,
    # and points close together get the same component
    rng = np.random.default_rng(99)
    pr = newton_project(
        BatchTask(panda_task), panda.random_configurations(3000, rng), max_step=0.5, max_iter=60
    )
    pts = pr.q[pr.converged & panda.within_limits(pr.q)]
    assert pts.shape[0] > 300
    grid = CellGrid(panda, PANDA_CELL)
    occupied = set(grid.key(panda_ca.arrays["cells"]).tolist())
    found = np.mean([k in occupied for k in grid.key(grid.index(pts)).tolist()])
    assert found >= 0.99
    d, nearest = WrappedKDTree(panda_ca.q, panda.periodic).query(pts)
    assert d.max() <= grid.diagonal
    labels = panda_ca.component[nearest]
    assert set(labels.tolist()) == set(panda_ca.labels)
    for a, b in WrappedKDTree(pts, panda.periodic).query_pairs(0.2)[:2000]:
        assert labels[a] == labels[b]


def test_panda_pose_curves(panda):
    # r = 1: the manifolds are closed curves in 7-D; the ready configuration's cell is found
    ready = np.array(PANDA_READY)
    task = smm_pin.PoseTask(panda, panda.frame_placement(ready))
    res = cellular_automata(task, cell=0.2, seeds=2048)
    assert res.n_components == 3 and res.max_residual <= 1e-9
    grid = CellGrid(panda, 0.2)
    assert grid.key(grid.index(ready[None]))[0] in set(grid.key(res.arrays["cells"]).tolist())


# -- grid, keys, seeding -----------------------------------------------------------------------
def test_grid_shape_keys_and_wrap(dh5, panda):
    grid = CellGrid(dh5, 0.05)
    assert grid.shape.tolist() == [126] * 5
    assert np.allclose(grid.side * grid.shape, 2 * np.pi)
    idx = grid.index(np.array([[-np.pi, np.pi - 1e-12, 0.01, 3.2, -3.2]]))
    assert idx.tolist() == [[0, 125, 63, 1, 124]]  # 3.2 wraps to −3.08, −3.2 to 3.08
    rng = np.random.default_rng(1)
    many = rng.integers(0, 126, size=(100, 5))
    assert np.array_equal(grid.unkey(grid.key(many)), many)
    pgrid = CellGrid(panda, 0.3)
    assert np.all(pgrid.side <= 0.3) and np.allclose(
        pgrid.side * pgrid.shape, panda.upper - panda.lower
    )
    assert pgrid.index(np.array([panda.upper + 1.0]))[0].tolist() == (pgrid.shape - 1).tolist()
    ring = np.array([[k, 3, 3, 3, 3] for k in (0, 1, 2, 123, 124, 125)])
    assert grid.face_components(grid.key(ring)).tolist() == [0] * 6  # across the seam
    apart = np.array([[0, 3, 3, 3, 3], [2, 3, 3, 3, 3], [1, 4, 4, 3, 3]])
    assert len(set(grid.face_components(grid.key(apart)).tolist())) == 3  # no diagonal links
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(InvalidParameter):
            CellGrid(dh5, bad)
    with pytest.raises(InvalidParameter):
        CellGrid(panda, 1e-4)  # more than 2^62 cells


@settings(max_examples=25, deadline=None)
@given(st.lists(st.lists(st.integers(0, 300), max_size=60), min_size=1, max_size=8))
def test_keymap_matches_a_set(blocks):
    km, ref = KeyMap(16), set()
    for block in blocks:
        keys = np.array(block, dtype=np.int64)
        inserted = km.add(keys)
        expect, seen = [], set(ref)
        for k in block:
            expect.append(k not in seen)
            seen.add(k)
        assert inserted.tolist() == expect
        ref = seen
        probe = np.arange(0, 320)
        assert km.contains(probe).tolist() == [int(k) in ref for k in probe]
    assert len(km) == len(ref)


def test_stratified_sample_and_miss_probability(panda, dh5):
    rng = np.random.default_rng(3)
    pts = stratified_sample(panda, 2000, rng)
    assert 2000 / 1.5 <= pts.shape[0] <= 2000 * 1.5
    assert panda.within_limits(pts, tol=0.0).all()
    # one point per stratum: on a 2 × 2 × … grid of a smaller count, every orthant once
    few = stratified_sample(dh5, 2**5, rng)
    assert few.shape[0] == 2**5
    assert np.unique(few > 0, axis=0).shape[0] == 2**5
    assert miss_probability(1000, volume_fraction=0.01) == pytest.approx(0.99**1000)
    by_size = miss_probability(3125, area=1.0, radius=0.5, n=5, r=2, box_volume=(2 * np.pi) ** 5)
    assert by_size == pytest.approx((1 - 4 / 3 * np.pi * 0.125 / (2 * np.pi) ** 5) ** 3125)
    with pytest.raises(InvalidParameter):
        miss_probability(10, area=1.0)
    with pytest.raises(InvalidParameter):
        stratified_sample(panda, 0, rng)


def test_bad_parameters_and_truncation(paper_task):
    for kw in ({"seeds": 0}, {"max_cells": 0}, {"margin": -1.0}, {"tol": 1e-3}, {"cell": 0}):
        with pytest.raises(InvalidParameter):
            cellular_automata(paper_task, **kw)
    small = cellular_automata(paper_task, cell=0.3, seeds=64, max_cells=500)
    assert not small.info["complete"] and small.points >= 500
    assert small.max_residual <= 1e-9


# -- command line --------------------------------------------------------------------------------
def test_cli_json_and_errors(capsys, tmp_path):
    out = tmp_path / "ca.npz"
    assert main(["ca", "dh5", "--cell", "0.3", "--seeds", "256", "--json", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    for key in (
        "method",
        "robot",
        "target",
        "points",
        "components",
        "component_sizes",
        "seconds",
        "max_residual",
        "cells",
        "cells_visited",
        "cells_occupied",
    ):
        assert key in summary
    assert summary["method"] == "ca" and summary["target"] == [0.2, 0.0, 0.3]
    assert smm_pin.ManifoldSet.load(out).points == summary["points"]
    assert main(["ca", "dh5", "--margin", "-2"]) == 2
    assert "margin" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["ca", "dh5", "--cell", "0"])
    assert exc.value.code == 2


def test_bench_cases_registered():
    from smm_pin.bench.runner import cases

    names = cases()
    assert {"ca-dh5", "ca-dh5-coarse", "ca-panda-axis"} <= set(names)
    assert names["ca-dh5"].paper_seconds == 11347.0
