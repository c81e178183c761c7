import numpy as np

from smm_pin.components.neighbors import WrappedKDTree, coverage_distance
from smm_pin.kinematics.angles import wrapped_distance


def test_tree_matches_brute_force_with_mixed_coordinates(rng):
    periodic = np.array([True, False, True])
    pts = np.column_stack(
        [rng.uniform(-np.pi, np.pi, 300), rng.uniform(-2, 3, 300), rng.uniform(-np.pi, np.pi, 300)]
    )
    queries = np.column_stack(
        [rng.uniform(-4, 4, 50), rng.uniform(-8, 9, 50), rng.uniform(-np.pi, np.pi, 50)]
    )
    tree = WrappedKDTree(pts, periodic)
    d, idx = tree.query(queries)
    brute = wrapped_distance(queries[:, None, :], pts[None, :, :], periodic)
    assert np.allclose(d, brute.min(axis=1), atol=1e-12)
    assert np.array_equal(idx, brute.argmin(axis=1))


def test_wrap_makes_pi_and_minus_pi_neighbours():
    periodic = np.array([True, True])
    tree = WrappedKDTree(np.array([[np.pi - 0.01, 0.0], [0.0, 0.0]]), periodic)
    d, i = tree.query([[-np.pi + 0.01, 0.0]])
    assert i[0] == 0 and np.isclose(d[0], 0.02)
    assert coverage_distance([[-np.pi, 0.0]], [[np.pi, 0.0]], periodic)[0] < 1e-12
    assert tree.query_pairs(0.1).shape == (0, 2)
    assert sorted(tree.query_ball_point([[3.1, 0.0]], 0.1)[0]) == [0]


def test_single_ball_query_matches_brute_force_on_every_kind_of_arm(rng):
    # all periodic (dh5), none (panda), mixed: the fast single query agrees with the
    # wrap-around distance computed directly, including queries outside the data range
    for periodic in ([True] * 5, [False] * 7, [True, False, True, False]):
        periodic = np.array(periodic)
        pts = rng.uniform(-3.0, 3.0, (300, periodic.size))
        tree = WrappedKDTree(pts, periodic)
        for q in rng.uniform(-4.0, 4.0, (40, periodic.size)):
            brute = np.flatnonzero(wrapped_distance(q, pts, periodic) <= 1.2)
            assert sorted(tree.query_ball_one(q, 1.2)) == brute.tolist()
