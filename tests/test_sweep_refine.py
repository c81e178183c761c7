"""Fold refinement: exact points, inherited labels, better coverage, junction circles."""

import math

import numpy as np
import pytest

import smm_pin
from smm_pin.sweep import Dh5Plugin, sweep
from smm_pin.sweep.refine import coverage, reference_set

from helpers import PAPER_TARGET

TOL = 1e-9


@pytest.fixture(scope="module")
def refined(paper_task):
    return sweep(paper_task, n=300, refine=True)


@pytest.fixture(scope="module")
def reference(dh5):
    return reference_set(Dh5Plugin(), dh5, np.array(PAPER_TARGET), random_cells=20_000, n=301)


def test_refined_points_are_exact(refined, paper_task, rng):
    grid = refined.info["grid_points"]
    assert grid == 144_648 and refined.points == grid + refined.info["refined_points"]
    extra = refined.q[grid:]
    assert extra.shape[0] > 0
    err = np.linalg.norm(Dh5Plugin().forward(extra) - np.array(PAPER_TARGET), axis=1)
    assert err.max() <= TOL
    assert paper_task.errors(extra[rng.choice(extra.shape[0], 200, replace=False)]).max() <= TOL
    assert extra.min() >= -math.pi and extra.max() < math.pi


def test_refinement_keeps_the_components(refined):
    assert refined.n_components == 2
    assert np.all(refined.component >= 0)


def test_refinement_improves_coverage(refined, paper_task, reference, dh5):
    plain = sweep(paper_task, n=300, cluster="none")
    before = coverage(reference, plain.q, dh5.periodic)
    after = coverage(reference, refined.q, dh5.periodic)
    assert after["max"] < 0.5 * before["max"]
    assert after["p99"] < 0.25 * before["p99"]


def test_reference_set_is_on_the_manifold(reference):
    err = np.linalg.norm(Dh5Plugin().forward(reference) - np.array(PAPER_TARGET), axis=1)
    assert err.max() <= TOL


def test_refine_adds_the_q3_circles_at_junctions(dh5):
    target = (0.3, 0.2, 0.1)
    r = sweep(smm_pin.PositionTask(dh5, target), n=150, refine=True)
    plugin = Dh5Plugin()
    (q45, _), *_ = plugin.junctions(np.array(target))
    on = r.q[np.all(np.abs(r.q[:, 3:] - q45) < 1e-12, axis=1)]
    assert on.shape[0] >= 16  # a circle of q3 over one (q4, q5) point
    assert np.ptp(on[:, 2]) > 6.0
    assert r.n_components == 1
