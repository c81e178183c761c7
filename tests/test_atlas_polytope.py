"""Chart domains: interval, exact polygon clipping, general polytope (r ≥ 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smm_pin.atlas import Interval, Polygon, Polytope, make_domain
from smm_pin.atlas.chart import principal_cosine
from smm_pin.exceptions import InvalidParameter


def _area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _hull_area(v: np.ndarray) -> float:
    c = v.mean(axis=0)
    order = np.argsort(np.arctan2(v[:, 1] - c[1], v[:, 0] - c[0]))
    return _area(v[order])


def test_make_domain_kinds():
    assert isinstance(make_domain(1, 0.3), Interval)
    assert isinstance(make_domain(2, 0.3), Polygon)
    assert isinstance(make_domain(2, 0.3, general=True), Polytope)
    assert isinstance(make_domain(3, 0.3), Polytope)
    with pytest.raises(InvalidParameter):
        make_domain(0, 0.3)


def test_interval_clip_and_bounded():
    iv = Interval(1.0)
    assert iv.outside_vertex(0.5) is not None
    assert iv.clip([2.0], 0.8)  # 2x <= 0.8 -> hi = 0.4
    assert iv.hi == pytest.approx(0.4)
    assert not iv.clip([1.0], 0.9)  # no effect
    assert iv.clip([-1.0], 0.3)  # -x <= 0.3 -> lo = -0.3
    assert iv.outside_vertex(0.5) is None
    assert iv.contains([0.0]) and not iv.contains([0.5])
    np.testing.assert_allclose(iv.vertices(), [[-0.3], [0.4]])


def test_polygon_exact_half_plane_cut():
    p = Polygon(1.0)
    assert _area(p.vertices()) == pytest.approx(4.0)
    assert p.clip_xy(1.0, 0.0, 0.5)  # x <= 0.5
    v = p.vertices()
    assert _area(v) == pytest.approx(3.0, abs=1e-12)  # counter-clockwise, exact
    assert np.all(v[:, 0] <= 0.5 + 1e-12)
    assert not p.clip_xy(1.0, 0.0, 0.7)  # redundant cut
    # the bisector cut of eq. (22): 2 x·r <= |r|^2 with r = (1, 1)
    assert p.clip([1.0, 1.0], 1.0)  # x + y <= 1 cuts the triangle (.5,.5) (.5,1) (0,1)
    assert _area(p.vertices()) == pytest.approx(3.0 - 0.125, abs=1e-12)
    assert p.contains([0.0, 0.0]) and not p.contains([0.9, 0.9])
    assert p.rmax == pytest.approx(float(np.max(np.linalg.norm(p.vertices(), axis=1))))


def test_polygon_bounded_after_cuts_around():
    p = Polygon(1.0)
    for k in range(12):
        a = 2 * math.pi * k / 12
        p.clip([math.cos(a), math.sin(a)], 0.5)
    assert p.outside_vertex(0.6) is None  # 12-gon around radius 0.5: vertices at 0.518
    assert p.outside_vertex(0.5) is not None


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(-math.pi, math.pi), st.floats(0.05, 1.2)), max_size=8))
def test_general_polytope_matches_polygon(cuts):
    poly, gen = Polygon(1.0), Polytope(2, 1.0)
    for angle, b in cuts:
        a = np.array([math.cos(angle), math.sin(angle)])
        poly.clip(a, b)
        gen.clip(a, b)
    pv, gv = poly.vertices(), gen.vertices()
    # same vertex sets (up to order and near-duplicates)
    for v in gv:
        assert np.min(np.linalg.norm(pv - v, axis=1)) < 1e-9
    for v in pv:
        assert np.min(np.linalg.norm(gv - v, axis=1)) < 1e-9
    assert _area(pv) == pytest.approx(float(_hull_area(gv)), abs=1e-9)
    for x in np.random.default_rng(0).uniform(-1, 1, (50, 2)):
        assert poly.contains(x, tol=1e-9) == gen.contains(x, tol=1e-9)


def test_polytope_3d_corner_cut():
    p = Polytope(3, 1.0)
    assert p.vertices().shape == (8, 3)
    assert p.clip([1.0, 1.0, 1.0], 2.0)  # cuts the corner (1, 1, 1)
    v = p.vertices()
    assert v.shape == (10, 3)
    assert np.all(v @ np.ones(3) <= 2.0 + 1e-12)
    assert p.clip([1.0, 0.0, 0.0], 0.0)  # x <= 0: half the cube
    v = p.vertices()
    assert np.all(v[:, 0] <= 1e-12)
    assert v.shape == (8, 3)
    assert p.contains([-0.5, 0.0, 0.0]) and not p.contains([0.5, 0.0, 0.0])
    assert p.outside_vertex(math.sqrt(3.0)) is None
    assert p.outside_vertex(1.0) is not None


def test_principal_cosine():
    e = np.eye(4)
    assert principal_cosine(e[:, :2], e[:, :2]) == pytest.approx(1.0)
    assert principal_cosine(e[:, :2], e[:, 2:]) == pytest.approx(0.0, abs=1e-12)
    c, s = math.cos(0.3), math.sin(0.3)
    b = np.column_stack([e[:, 0], c * e[:, 1] + s * e[:, 2]])
    assert principal_cosine(e[:, :2], b) == pytest.approx(c)
    b3 = np.column_stack([e[:, 0], e[:, 1], c * e[:, 2] + s * e[:, 3]])
    assert principal_cosine(e[:, :3], b3) == pytest.approx(c)
