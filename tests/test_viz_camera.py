"""Camera framing of the pages: a pinhole projection of the framed points (not the formula)."""

from __future__ import annotations

import numpy as np

import smm_pin
from smm_pin.viz.camera import (
    ELEVATION_DEG,
    FIT_MARGIN,
    FOV_DEG,
    camera_commands,
    camera_distance,
    scene_placement,
)
from smm_pin.viz.scene import RobotScene


def _look_at(eye: np.ndarray) -> np.ndarray:
    """Rows right, up, back of a camera at ``eye`` looking at the origin, world z up."""
    back = eye / np.linalg.norm(eye)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(back, right), back])


def test_camera_distance_fits_every_point_tightly():
    rng = np.random.default_rng(3)
    tan = np.tan(np.deg2rad(FOV_DEG) / 2)
    el = np.deg2rad(ELEVATION_DEG)
    for _ in range(20):
        pts = rng.normal(size=(50, 3)) * rng.uniform(0.05, 2.0, size=3)
        dist = camera_distance(pts)
        eye = dist * np.array([np.cos(el), 0.0, np.sin(el)])
        cam = (pts - eye) @ _look_at(eye).T  # camera frame: x right, y up, -z forward
        depth = -cam[:, 2]
        assert np.all(depth > 0)
        spread = np.maximum(np.abs(cam[:, 0]), np.abs(cam[:, 1])) / depth
        assert spread.max() <= FIT_MARGIN * tan * (1 + 1e-9)  # inside, with the margin
        if dist > 0.1 + 1e-9:  # not the floor: some point touches the margin
            assert spread.max() >= FIT_MARGIN * tan * (1 - 1e-9)


def test_camera_commands_move_the_box_centre_to_the_origin():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    place = scene_placement(pts.min(axis=0), pts.max(axis=0))
    assert np.allclose(place[:3, :3] @ [0.5, 1.0, 1.5] + place[:3, 3], 0.0)
    cmds = camera_commands(pts, ("/meshcat", "/Grid"))
    assert [c["path"] for c in cmds] == ["/meshcat", "/Grid", "/Cameras/default/rotated/<object>"]
    eye = np.array(cmds[-1]["value"])  # y-up frame: x forward, y up
    assert np.isclose(np.degrees(np.arctan2(eye[1], eye[0])), ELEVATION_DEG) and eye[2] == 0


def test_swept_corners_hold_the_panda_geometry_beyond_its_link_origins():
    """The Panda's visual meshes reach past their frame origins: the box of the corners is
    larger than the box of the origins, and holds every origin."""
    robot = smm_pin.load_robot("panda")
    scene = RobotScene(robot)
    assert all(v.bounds is not None for v in scene.visuals)
    qs = robot.random_configurations(5, np.random.default_rng(0))
    placements = scene.placements(qs)
    corners = scene.swept_corners(placements)
    assert corners.shape == (5 * len(scene.visuals) * 8, 3)
    origins = placements[:, :, :3, 3].reshape(-1, 3)
    assert np.all(corners.min(axis=0) <= origins.min(axis=0) - 0.03)
    assert np.all(corners.max(axis=0) >= origins.max(axis=0) + 0.03)
