import numpy as np

from smm_pin.kinematics.catalog import ROBOTS_DIR
from smm_pin.kinematics.dh import dh_to_urdf, dh_transform, load_dh_table

from helpers import assert_finite


def paper_position(q: np.ndarray) -> np.ndarray:
    """Paper eq. (4), vectorised over rows of q (P, 5)."""
    q1, q2, q3, q4, q5 = q.T
    a = 1 + np.cos(q4) + np.cos(q4 + q5)
    b = np.sin(q4) + np.sin(q4 + q5)
    big_a = a * np.cos(q2 + q3) + np.cos(q2)
    return np.column_stack(
        [
            (np.cos(q1) * big_a + b * np.sin(q1)) / 4,
            (np.sin(q1) * big_a - b * np.cos(q1)) / 4,
            (a * np.sin(q2 + q3) + np.sin(q2)) / 4,
        ]
    )


def test_checked_in_urdf_matches_generator():
    name, rows = load_dh_table(ROBOTS_DIR / "dh5.json")
    assert (ROBOTS_DIR / "dh5.urdf").read_text() == dh_to_urdf(rows, name)


def test_pinocchio_fk_equals_paper_closed_form(dh5, rng):
    qs = rng.uniform(-np.pi, np.pi, size=(10_000, 5))
    fk = np.array([dh5.frame_position(q) for q in qs])
    assert_finite(fk, "fk")
    assert np.max(np.abs(fk - paper_position(qs))) <= 1e-12


def test_fig1b_pose_equals_dh_product(dh5):
    q = np.deg2rad([20.0, 30.0, 10.0, 30.0, 45.0])
    _, rows = load_dh_table(ROBOTS_DIR / "dh5.json")
    t = np.eye(4)
    for row, qi in zip(rows, q, strict=True):
        t = t @ dh_transform(row, qi)
    placement = dh5.frame_placement(q, "ee")
    assert np.allclose(placement.translation, t[:3, 3], atol=1e-12)
    assert np.allclose(placement.rotation, t[:3, :3], atol=1e-12)
    assert np.allclose(t[:3, 3], paper_position(q[None])[0], atol=1e-12)


def test_reference_pose_is_stretched_arm(dh5):
    # q = 0: every link along x of the base frame, one metre of links in all.
    assert np.allclose(dh5.frame_position(np.zeros(5)), [1.0, 0.0, 0.0], atol=1e-12)
