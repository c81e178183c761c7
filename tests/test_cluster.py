"""Clustering: torus DBSCAN (both implementations), the grid graph, the noise rule."""

import math

import numpy as np
import pytest
from sklearn.base import clone

from smm_pin.components.clustering import TorusDBSCAN, grid_components, relabel
from smm_pin.exceptions import InvalidParameter


def test_relabel_orders_by_size_then_first_point_and_applies_noise_rule():
    raw = np.array([7, 7, 3, 3, 3, 9, -1, 5, 5])
    out = relabel(raw)
    assert out.tolist() == [1, 1, 0, 0, 0, 3, -1, 2, 2]  # sizes 3, 2 (first at 0), 2, 1
    assert relabel(raw, min_points=2).tolist() == [1, 1, 0, 0, 0, -1, -1, 2, 2]


def _ring_across_seam(rng, count=400):
    """Points on a small circle centred at angle pi in (q1, q2): it crosses the seam."""
    t = rng.uniform(0, 2 * math.pi, count)
    pts = np.stack([math.pi + 0.3 * np.cos(t), 0.3 * np.sin(t)], axis=1)
    return (pts + math.pi) % (2 * math.pi) - math.pi


def test_dbscan_respects_wrap_around(rng):
    x = _ring_across_seam(rng)
    wrapped = TorusDBSCAN(eps=0.1, min_samples=3).fit(x)
    flat = TorusDBSCAN(eps=0.1, min_samples=3, periodic=[False, False]).fit(x)
    assert wrapped.n_clusters_ == 1
    assert flat.n_clusters_ == 2  # cut at +-pi without wrap-around


def test_dbscan_implementations_agree(rng):
    x = np.concatenate([rng.normal(0, 0.3, (400, 3)), rng.normal(2.5, 0.3, (400, 3))])
    x = np.concatenate([x, rng.uniform(-math.pi, math.pi, (150, 3))])
    x = (x + math.pi) % (2 * math.pi) - math.pi
    a = TorusDBSCAN(eps=0.3, min_samples=5, algorithm="sklearn").fit(x)
    b = TorusDBSCAN(eps=0.3, min_samples=5, algorithm="blocked").fit(x)
    assert a.n_clusters_ == b.n_clusters_ == 2
    assert np.array_equal(a.core_sample_indices_, b.core_sample_indices_)
    core = a.core_sample_indices_
    assert np.array_equal(a.labels_[core], b.labels_[core])
    assert np.array_equal(a.labels_ < 0, b.labels_ < 0)


def test_dbscan_sklearn_contract(rng):
    est = TorusDBSCAN(eps=0.2, min_samples=2, min_points=3)
    assert est.get_params() == {
        "algorithm": "auto",
        "eps": 0.2,
        "min_points": 3,
        "min_samples": 2,
        "periodic": None,
    }
    assert not hasattr(est, "labels_")
    assert clone(est).get_params() == est.get_params()
    x = np.concatenate([rng.normal(0, 0.05, (50, 2)), [[2.0, 2.0]]])
    assert est.fit(x) is est
    assert est.labels_[-1] == -1 and est.n_clusters_ == 1
    assert est.fit_predict(x).shape == (51,)


@pytest.mark.parametrize("params", [{"eps": 0.0}, {"eps": "x"}, {"min_samples": 0}])
def test_dbscan_bad_parameters_raise_at_fit(params):
    est = TorusDBSCAN(**params)  # stored verbatim, checked in fit
    with pytest.raises(InvalidParameter):
        est.fit(np.zeros((3, 2)))


def _band(n=40, rows=(5, 9)):
    """A band of valid cells across a grid, full width along axis 1."""
    valid = np.zeros((n, n), dtype=bool)
    valid[rows[0] : rows[1], :] = True
    return valid


def test_grid_seam_joins_a_band_across_the_closed_axis():
    valid = np.zeros((40, 40), dtype=bool)
    valid[5:9, :10] = True
    valid[5:9, 30:] = True  # reaches index 39 == index 0 on a closed axis
    v = valid[..., None]
    assert grid_components(v, closed=(False, True)).n_components == 1
    assert grid_components(v, closed=(False, False)).n_components == 2


def test_grid_fold_joins_the_paired_branches_only_next_to_a_violation():
    valid = np.repeat(_band()[..., None], 3, axis=2)  # three branches, same cells
    fold_ok = np.ones((40, 40, 1), dtype=bool)
    none = grid_components(valid, fold_ok, [[(0, 1)]], (False, False))
    assert none.n_components == 3  # the fold margin never fails: nothing joins
    fold_ok[9, :, 0] = False  # the margin fails next to the band
    comps = grid_components(valid, fold_ok, [[(0, 1)]], (False, False))
    assert comps.n_components == 2 and comps.fold_joins == 1
    lab = comps.labels.reshape(-1, 3)
    assert np.all(lab[:, 0] == lab[:, 1]) and np.all(lab[:, 2] != lab[:, 0])
    assert comps.sizes == [2 * 160, 160]


def test_grid_junction_joins_nearby_sheets():
    valid = np.zeros((30, 30, 1), dtype=bool)
    valid[10:14, 10:14] = True
    valid[16:20, 16:20] = True
    assert grid_components(valid).n_components == 2
    joined = grid_components(valid, junctions=[(np.array([15.0, 15.0]), ((0,),))])
    assert joined.n_components == 1 and joined.junction_joins == 1


def test_grid_noise_rule_and_label_order():
    valid = np.zeros((30, 30, 1), dtype=bool)
    valid[2:4, 2:4] = True  # 4 points, first in grid order
    valid[10:20, 10:20] = True  # 100 points
    comps = grid_components(valid, min_points=5)
    assert comps.n_components == 1 and comps.noise_points == 4 and comps.noise_components == 1
    assert comps.labels[:4].tolist() == [-1] * 4 and set(comps.labels[4:]) == {0}
    keep = grid_components(valid)
    assert keep.sizes == [100, 4] and keep.labels[0] == 1  # sizes descending


def test_grid_branches_with_different_masks():
    valid = np.repeat(_band()[..., None], 2, axis=2)
    valid[5:9, 20:, 1] = False  # branch 1 cut (e.g. by a joint limit)
    comps = grid_components(valid, closed=(False, False))
    assert comps.n_components == 2
    assert comps.labels.size == int(valid.sum())
    assert comps.sizes == [160, 80]


def test_grid_validates_shapes():
    with pytest.raises(InvalidParameter):
        grid_components(np.zeros(5, dtype=bool))
    with pytest.raises(InvalidParameter):
        grid_components(np.zeros((4, 4, 1), dtype=bool), closed=(True,))
    with pytest.raises(InvalidParameter):
        grid_components(np.zeros((4, 4, 1), bool), np.zeros((4, 4, 2), bool), [[(0, 0)]])
