"""The NumPy labeller against SciPy, which it replaces on small grids (same labels, same order)."""

import numpy as np
import pytest
from scipy import ndimage, sparse
from scipy.sparse.csgraph import connected_components

from smm_pin.components.union_find import graph_components, label_grid, unique_rows, unique_values


@pytest.mark.parametrize(
    "shape", [(1,), (7,), (1, 1), (0, 4), (5, 9), (30, 40), (6, 7, 8), (3, 4, 5, 6)]
)
@pytest.mark.parametrize("fill", [0.2, 0.5, 0.6, 0.9])
def test_label_grid_equals_ndimage(shape, fill):
    rng = np.random.default_rng(hash((shape, fill)) % 2**32)
    mask = rng.random(shape) < fill
    got, count = label_grid(mask)
    want, want_count = ndimage.label(
        mask, structure=ndimage.generate_binary_structure(len(shape), 1)
    )
    assert count == want_count
    np.testing.assert_array_equal(got, want)


def test_label_grid_on_sweep_like_sheets():
    # smooth regions with long thin arms, like the sweep's valid cells
    x = np.linspace(-3, 3, 400)
    mask = np.sin(2 * x[:, None]) + np.cos(3 * x[None, :]) * np.cos(x[:, None]) > 0.3
    got, count = label_grid(mask)
    want, want_count = ndimage.label(mask)
    assert count == want_count > 1
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("n", [1, 2, 5, 50, 300])
def test_graph_components_equals_scipy(n):
    rng = np.random.default_rng(n)
    edges = rng.integers(0, n, size=(int(rng.integers(0, 2 * n + 1)), 2))
    got = graph_components(edges, n)
    adj = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    np.testing.assert_array_equal(got, connected_components(adj, directed=False)[1])


@pytest.mark.parametrize("size", [0, 1, 7, 500])
def test_unique_equals_numpy(size):
    rng = np.random.default_rng(size)
    values = rng.integers(-5, 20, size=size).astype(np.int32)
    got = unique_values(values)
    np.testing.assert_array_equal(got, np.unique(values))
    assert got.dtype == values.dtype
    rows = rng.integers(0, 6, size=(size, 2))
    np.testing.assert_array_equal(unique_rows(rows), np.unique(rows, axis=0).reshape(-1, 2))
