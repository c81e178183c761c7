"""Shared test helpers: robots loaded once, NaN rejection, finite differences."""

from __future__ import annotations

import numpy as np
import pytest

import smm_pin

#: The paper's target (Table 2) [m].
PAPER_TARGET = (0.2, 0.0, 0.3)


def assert_finite(a, what: str = "array") -> np.ndarray:
    """Fail on any NaN or inf; returns the array."""
    a = np.asarray(a, dtype=float)
    assert np.all(np.isfinite(a)), f"{what} has non-finite entries"
    return a


def finite_difference_jacobian(func, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of ``func`` (R^n → R^m) at q, shape (m, n)."""
    cols = [(func(q + h * e) - func(q - h * e)) / (2 * h) for e in np.eye(q.size)]
    return np.column_stack(cols)


@pytest.fixture(scope="session")
def dh5() -> smm_pin.Robot:
    return smm_pin.load_robot("dh5")


@pytest.fixture(scope="session")
def panda() -> smm_pin.Robot:
    return smm_pin.load_robot("panda")


@pytest.fixture(scope="session")
def ur5() -> smm_pin.Robot:
    return smm_pin.load_robot("ur5")


@pytest.fixture(scope="session")
def paper_task(dh5) -> smm_pin.PositionTask:
    return smm_pin.PositionTask(dh5, PAPER_TARGET)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
