"""Meshcat scenes, standalone pages, and plots (no browser needed here)."""

from __future__ import annotations

import base64
import gzip
import json
import re
import struct

import numpy as np
import pytest
import umsgpack
from PIL import Image
from test_viz_data import dh5_set, panda_page

import smm_pin
from smm_pin.exceptions import InvalidParameter
from smm_pin.manifold import ManifoldSet
from smm_pin.motion.path import self_motion_path
from smm_pin.viz.html import animation_commands, animation_html, write_animation_html
from smm_pin.viz.plot import axis_indices, display_subsample, plot_manifolds, wrap_breaks
from smm_pin.viz.scene import RobotScene, color_int


@pytest.fixture(scope="module")
def dh5_path():
    return self_motion_path(dh5_set(), step=0.08)


def decode_page(page: str) -> list[dict]:
    """The Meshcat commands a page replays."""
    meta = json.loads(re.search(r"window\.smm = (\{.*?\});", page).group(1))
    blob = re.search(r'<script id="smm-scene"[^>]*>([^<]*)</script>', page).group(1)
    data = base64.b64decode(blob)
    if meta["gzip"]:
        data = gzip.decompress(data)
    cmds, off = [], 0
    while off < len(data):
        (n,) = struct.unpack_from("<I", data, off)
        cmds.append(umsgpack.unpackb(data[off + 4 : off + 4 + n]))
        off += 4 + n
    return cmds


def test_dh5_scene_has_primitive_visuals_in_urdf_colours(dh5):
    scene = RobotScene(dh5)
    assert len(scene.visuals) == 11 and not scene.has_meshes
    kinds = {v.object["geometries"][0]["type"] for v in scene.visuals}
    assert kinds == {"CylinderGeometry", "SphereGeometry"}
    colours = {v.object["materials"][0]["color"] for v in scene.visuals}
    assert color_int((0.85, 0.45, 0.1)) in colours  # the orange links


def test_placements_follow_forward_kinematics(dh5, rng):
    scene = RobotScene(dh5)
    q = dh5.random_configurations(3, rng)
    T = scene.placements(q)
    ee = [v.name for v in scene.visuals].index("ee_0")
    for k in range(3):
        assert np.allclose(T[k, ee, :3, 3], dh5.frame_position(q[k], "ee"), atol=1e-12)


def test_page_replays_scene_and_animation(dh5_path):
    robot = dh5_path.load_robot()
    page = animation_html(dh5_path, robot=robot, ghosts=3)
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert "<script src" not in page and "connect(" not in page.split("</script>", 1)[1]
    cmds = decode_page(page)
    types = [c["type"] for c in cmds]
    assert types.count("set_animation") == 1
    assert any(c["path"] == "/meshcat/target" for c in cmds)
    assert any(c["path"].startswith("/meshcat/ghosts/2/") for c in cmds)
    anim = next(c for c in cmds if c["type"] == "set_animation")
    assert len(anim["animations"]) == 11
    track = anim["animations"][0]["clip"]["tracks"][0]
    values = np.frombuffer(track["values"].data, dtype=np.float32).reshape(-1, 3)
    assert values.shape == (dh5_path.points, 3)
    # the end-effector ball's keyframes sit on the target (float32 precision)
    names = [a["path"] for a in anim["animations"]]
    ball = anim["animations"][names.index("/meshcat/robot/ee_0")]["clip"]["tracks"][0]
    pos = np.frombuffer(ball["values"].data, dtype=np.float32).reshape(-1, 3)
    assert np.abs(pos - np.asarray(dh5_path.target)).max() < 1e-6
    assert anim["options"]["loopMode"] == 2201  # a closed loop repeats


def test_panda_page_is_compressed_and_complete():
    _, page = panda_page()
    cmds = decode_page(page)
    assert json.loads(re.search(r"window\.smm = (\{.*?\});", page).group(1))["gzip"]
    dae = [c for c in cmds if c["type"] == "set_object" and c["path"].startswith("/meshcat/robot")]
    assert len(dae) == 11  # link0 … link7, hand, two fingers: example-robot-data meshes
    obj = dae[0]["object"]["object"]
    assert obj["type"] == "_meshfile_object" and obj["format"] == "dae"
    assert "<COLLADA" in obj["data"]  # embedded whole, with its own materials
    assert len(page) < 12_000_000  # the meshes alone are 10.5 MB of text


def test_write_html_and_bad_options(tmp_path, dh5_path):
    out = write_animation_html(dh5_path, tmp_path / "a.html")
    assert out.stat().st_size > 800_000  # the inlined viewer bundle is most of it
    robot = dh5_path.load_robot()
    with pytest.raises(InvalidParameter, match="fps"):
        animation_commands(robot, dh5_path.q, fps=0.0)
    with pytest.raises(InvalidParameter, match="ghosts"):
        animation_commands(robot, dh5_path.q, ghosts=-1)


def test_wrap_breaks_split_lines_across_pi():
    xyz = np.array([[3.0, 0, 0], [3.1, 0, 0], [-3.1, 0, 0], [-3.0, 0, 0]])
    out = wrap_breaks(xyz, np.array([True, True, True]))
    assert out.shape == (5, 3) and np.isnan(out[2]).all()
    assert wrap_breaks(xyz, np.array([False, True, True])).shape == (4, 3)


def test_display_subsample_keeps_every_component():
    comp = np.r_[np.zeros(500_000), np.ones(300), np.full(20, -1)].astype(np.int64)
    keep = display_subsample(comp, 10_000, seed=1)
    assert len(keep) <= 10_100 and set(np.unique(comp[keep])) == {-1, 0, 1}
    assert np.all(np.diff(keep) > 0)


def test_axis_names(dh5):
    ms = dh5_set()
    assert axis_indices(ms, ["q4", "q5", "q1"]) == [3, 4, 0]
    assert axis_indices(ms, ["joint2", "q3", "Q5"]) == [1, 2, 4]
    with pytest.raises(InvalidParameter, match="q1 … q5"):
        axis_indices(ms, ["q0", "q1", "q2"])
    with pytest.raises(InvalidParameter, match="three joints"):
        axis_indices(ms, ["q1", "q2"])


def png_is_drawn(path, width, height):
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert img.shape == (height, width, 3)
    non_white = np.any(img < 235, axis=2).mean()
    assert non_white > 0.02  # not blank
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50
    return img


def test_plot_side_by_side_png(tmp_path, dh5_path):
    ms = dh5_set()
    out = tmp_path / "fig.png"
    s = plot_manifolds([[ms, dh5_path], ms], out, size=(8.0, 4.0), dpi=80)
    assert out.is_file() and (s["width"], s["height"]) == (640, 320)
    img = png_is_drawn(out, 640, 320)
    # tab10 blue and orange: both components are drawn in the right panel
    right = img[:, 320:].reshape(-1, 3)
    for rgb in ((31, 119, 180), (255, 127, 14)):
        assert np.sum(np.abs(right - rgb).sum(axis=1) < 40) > 20
    assert s["axes"] == ["q4", "q5", "q1"]


def test_plot_subsamples_large_sets_and_says_so(tmp_path, dh5):
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, size=(200_000, 5))
    big = ManifoldSet(
        q=q,
        component=rng.integers(0, 3, size=len(q)),
        method="big",
        robot="dh5",
        task=smm_pin.PositionTask(dh5, (0.2, 0, 0.3)).to_dict(),
        joint_names=dh5.joint_names,
    )
    s = plot_manifolds([big], tmp_path / "big.png", max_points=5000)
    assert s["panels"][0]["drawn"] <= 5100
    assert "subsampled" in s["panels"][0]["title"] and "200,000" in s["panels"][0]["title"]
    png_is_drawn(tmp_path / "big.png", s["width"], s["height"])
