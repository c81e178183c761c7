"""The standalone page in a real headless Chromium, and the loopback-only viewer.

Chromium comes from Debian's ``chromium`` package (``.ci/run`` installs it).
Outside CI a missing browser skips the screenshot tests; with ``CI=true`` it fails.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from test_viz_data import dh5_set, panda_page

from smm_pin.exceptions import InvalidParameter
from smm_pin.motion.path import self_motion_path
from smm_pin.viz.html import write_animation_html
from smm_pin.viz.server import LoopbackViewer

from helpers import default_sigint

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
    "--virtual-time-budget=2000",
]
SIZE = (480, 360)


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("chromium is not installed (apt-get install chromium); CI needs it")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    return exe


def screenshot(page: Path, fragment: str, out: Path) -> np.ndarray:
    exe = chromium()
    with tempfile.TemporaryDirectory(prefix="smm-chromium-") as profile:
        cmd = [
            exe,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={SIZE[0]},{SIZE[1]}",
            f"--screenshot={out}",
            f"{page.resolve().as_uri()}#{fragment}",
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert out.is_file(), f"no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]}"
    return np.asarray(Image.open(out).convert("RGB")).astype(float) / 255.0


def hue_mask(img: np.ndarray, lo: float, hi: float, min_sat: float = 0.5) -> np.ndarray:
    """Pixels whose hue is in [lo, hi] degrees, saturated and not dark."""
    mx, mn = img.max(axis=2), img.min(axis=2)
    delta = np.where(mx - mn > 1e-9, mx - mn, 1.0)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    hue = np.where(
        mx == r,
        (60 * (g - b) / delta) % 360,
        np.where(mx == g, 60 * (b - r) / delta + 120, 60 * (r - g) / delta + 240),
    )
    sat = np.where(mx > 0, (mx - mn) / np.where(mx > 0, mx, 1), 0)
    return (hue >= lo) & (hue <= hi) & (sat >= min_sat) & (mx >= 0.25) & (mx - mn > 1e-9)


@pytest.fixture(scope="module")
def dh5_page(tmp_path_factory):
    path = self_motion_path(dh5_set(), step=0.08)
    out = tmp_path_factory.mktemp("browser") / "dh5.html"
    write_animation_html(path, out, ghosts=0)
    return out, path


@pytest.mark.browser
def test_dh5_animation_draws_the_robot_and_moves(tmp_path, dh5_page):
    page, path = dh5_page
    half = path.points // 2
    a = screenshot(page, "frame=0,still", tmp_path / "a.png")
    b = screenshot(page, f"frame={half},still", tmp_path / "b.png")
    assert a.shape == b.shape == (SIZE[1], SIZE[0], 3)
    # dh5 links are orange (rgba 0.85 0.45 0.1, hue 28°); the sky background is blue
    orange_a, orange_b = hue_mask(a, 15, 45), hue_mask(b, 15, 45)
    assert orange_a.sum() > 300 and orange_b.sum() > 300, (orange_a.sum(), orange_b.sum())
    # the robot moved: its pixels are elsewhere, and the images differ
    moved = np.logical_xor(orange_a, orange_b).sum()
    assert moved > 300, moved
    changed = (np.abs(a - b).sum(axis=2) > 0.2).mean()
    assert changed > 0.005, changed
    # ``#t=SECONDS`` freezes the same pose as ``#frame=K`` (K / fps seconds)
    c = screenshot(page, f"t={half / 30.0},still", tmp_path / "c.png")
    assert (np.abs(b - c).sum(axis=2) > 0.2).mean() < 0.001


@pytest.mark.browser
def test_panda_meshes_are_drawn(tmp_path):
    """example-robot-data meshes (Collada, gzip-embedded in the page) render."""
    path, text = panda_page()
    page = tmp_path / "panda.html"
    page.write_text(text, encoding="utf-8")
    a = screenshot(page, f"frame={path.points // 3},still", tmp_path / "a.png")
    # the Panda's white shells: bright, unsaturated pixels (the background is saturated blue)
    white = (a.min(axis=2) > 0.7) & (a.max(axis=2) - a.min(axis=2) < 0.12)
    assert white.sum() > 500, white.sum()
    # its black joint covers, and the red target marker
    assert (a.max(axis=2) < 0.2).sum() > 50
    assert (hue_mask(a, 0, 8) | hue_mask(a, 352, 360)).sum() > 30


def dump_dom(page: Path, fragment: str, size: tuple[int, int] = SIZE) -> str:
    exe = chromium()
    with tempfile.TemporaryDirectory(prefix="smm-chromium-") as profile:
        cmd = [exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}"]
        cmd.append("--dump-dom")
        cmd.append(f"{page.resolve().as_uri()}#{fragment}")
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    return proc.stdout


@pytest.mark.browser
def test_side_by_side_page_plays_both_paths(tmp_path):
    """``smm animate BOTH.npz --html``: the arm, the green ghost, the counter, both lengths."""
    from smm_pin.atlas import all_components
    from smm_pin.motion.path_compare import compare_paths
    from smm_pin.sweep import sweep
    from smm_pin.viz.compare_html import write_comparison_html

    sw = sweep(dh5_set().load_task(), n=120)
    at = all_components(sw.load_task(), rng=0)
    comp = sw.component_points(0)
    cmp = compare_paths(sw, at, start=comp[len(comp) // 8], goal=comp[len(comp) // 2], step=0.05)
    both = cmp.to_manifold_set()
    page = write_comparison_html(both, tmp_path / "both.html")
    frames = max(p.points for p in cmp.paths)
    a = screenshot(page, "frame=0,still", tmp_path / "a.png")
    b = screenshot(page, f"frame={frames // 2},still", tmp_path / "b.png")
    # the solid dh5 arm's links are orange (hue 28°), the ghost green (hue ~125°); at the
    # shared start the ghost covers the arm, mid-way they separate
    for img in (a, b):
        assert hue_mask(img, 95, 150, min_sat=0.3).sum() > 200
        assert hue_mask(img, 15, 45).sum() > 50
    moved = np.logical_xor(hue_mask(a, 95, 150, 0.3), hue_mask(b, 95, 150, 0.3)).sum()
    assert moved > 300, moved
    dom = dump_dom(page, "frame=7,still")
    la, lb = (f"{f['length_rad']:.3f} rad" for f in cmp.figures)
    assert f"frame 8 / {frames}" in dom and la in dom and lb in dom


# -- the loopback viewer ------------------------------------------------------------------


def _listening(pid: int) -> list[str]:
    """Addresses ``ip:port`` of the TCP sockets process ``pid`` listens on (Linux /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        m = re.fullmatch(r"socket:\[(\d+)\]", link)
        if m:
            inodes.add(m.group(1))
    out = []
    for proto in ("tcp", "tcp6"):
        try:
            lines = Path(f"/proc/{pid}/net/{proto}").read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                hexaddr, hexport = fields[1].split(":")
                raw = bytes.fromhex(hexaddr)
                # /proc prints each 32-bit word in host (little-endian) order
                raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
                family = socket.AF_INET if len(raw) == 4 else socket.AF_INET6
                out.append(f"{socket.inet_ntop(family, raw)}:{int(hexport, 16)}")
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_serve_binds_loopback_only_and_stops_on_ctrl_c(tmp_path):
    path = self_motion_path(dh5_set(), step=0.1)
    f = path.save(tmp_path / "p.npz")
    proc = subprocess.Popen(
        [sys.executable, "-m", "smm_pin", "animate", str(f), "--serve", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,
    )
    try:
        url = None
        deadline = time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            m = re.match(r"url: (http://\S+)", line)
            url = m.group(1) if m else None
        assert url is not None, proc.stderr.read() if proc.poll() is not None else "no url"
        assert url.startswith("http://127.0.0.1:")
        addrs = _listening(proc.pid)
        assert addrs, "the viewer listens on no socket"
        assert all(a.startswith("127.0.0.1:") for a in addrs), addrs
        assert url.rstrip("/").endswith(addrs[0].split(":")[1])
        with urllib.request.urlopen(url, timeout=30) as resp:
            body = resp.read().decode()
        assert resp.status == 200 and "MeshCat.Viewer" in body
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=30)
        err = proc.stderr.read()
        assert code == 0 and "viewer stopped" in err and "Traceback" not in err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_viewer_refuses_other_interfaces():
    for host in ("0.0.0.0", "192.168.1.10", "::", "localhost", "example.org"):
        with pytest.raises(InvalidParameter, match="loopback"):
            LoopbackViewer("<html></html>", host=host)


def test_viewer_serves_the_page_in_process():
    with LoopbackViewer("<html>smm</html>") as viewer:
        assert viewer.host == "127.0.0.1" and viewer.port > 0
        with urllib.request.urlopen(viewer.url, timeout=30) as resp:
            assert resp.read() == b"<html>smm</html>"
        viewer.update("<html>new</html>")
        with urllib.request.urlopen(viewer.url + "index.html", timeout=30) as resp:
            assert resp.read() == b"<html>new</html>"
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(viewer.url + "secret", timeout=30)


@pytest.mark.browser
def test_obstacles_drawn_and_arm_turns_red_near_contact(tmp_path):
    """A dh5 page with a sphere and a box: purple obstacles; the arm red when in contact."""
    import smm_pin
    from smm_pin.collision import Obstacle, Scene
    from smm_pin.viz.html import animation_commands, standalone_html

    scene = Scene(
        (
            Obstacle("ball", "sphere", (0.08,), (0.0, 0.25, 0.3, 0.0, 0.0, 0.0)),
            Obstacle("wall", "box", (0.3, 0.05, 0.3), (0.4, -0.3, 0.2, 0.0, 0.0, 0.0)),
        )
    )
    robot = smm_pin.load_robot("dh5", scene=scene, self_collision=False)
    qs = np.linspace([0, 0.3, 0.5, 0.2, 0.1], [2 * np.pi, 0.3, 0.5, 0.2, 0.1], 60)
    clearance = robot.collisions.distance(qs)[0]
    hit, clear = int(np.argmin(clearance)), int(np.argmax(clearance))
    assert clearance[hit] < 0 < 0.05 < clearance[clear]
    cmds = animation_commands(robot, qs, obstacles=scene, clearance=clearance)
    page = tmp_path / "obstacles.html"
    page.write_text(standalone_html(cmds, meta={"fps": 30.0, "frames": len(qs)}))
    a = screenshot(page, f"frame={hit},still", tmp_path / "hit.png")
    b = screenshot(page, f"frame={clear},still", tmp_path / "clear.png")
    for img in (a, b):  # the obstacles: purple (hue ≈ 275°), the sky is blue (≈ 210°)
        assert hue_mask(img, 255, 300, min_sat=0.3).sum() > 300
    red = lambda img: (hue_mask(img, 0, 8) | hue_mask(img, 352, 360)).sum()  # noqa: E731
    assert red(a) > 150, red(a)  # in contact: the arm is red
    assert red(b) < red(a) / 4, (red(a), red(b))  # clear: red only from the x axis line
    assert hue_mask(b, 15, 45).sum() > 150


# -- framing: the whole robot and the target inside the view -------------------------------

#: Appended to a page: once the scene is replayed, seek every ``step``-th frame, project the
#: corners of every mesh's bounding box under the robot, ghost and target nodes with the page's
#: own camera, and write the normalised-device-coordinate range per node into ``#smm-probe``.
_PROBE = """<script>
(function () {
  function box(node) {
    var V = viewer.camera.position.constructor, lo = [1e9, 1e9, 1e9], hi = [-1e9, -1e9, -1e9];
    var n = 0;
    node.traverse(function (o) {
      if (!o.isMesh || !o.geometry || !o.visible) return;
      if (!o.geometry.boundingBox) o.geometry.computeBoundingBox();
      var b = o.geometry.boundingBox;
      for (var i = 0; i < 8; i++) {
        var v = new V(i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y,
                      i & 4 ? b.max.z : b.min.z);
        v.applyMatrix4(o.matrixWorld).project(viewer.camera);
        var c = [v.x, v.y, v.z];
        for (var k = 0; k < 3; k++) {
          lo[k] = Math.min(lo[k], c[k]);
          hi[k] = Math.max(hi[k], c[k]);
        }
        n++;
      }
    });
    return {lo: lo, hi: hi, corners: n};
  }
  function probe() {
    if (document.body.dataset.ready !== "1") { setTimeout(probe, 10); return; }
    var root = viewer.scene_tree.find(["meshcat"]);
    var step = Math.max(1, Math.floor((smm.frames || 1) / STEPS));
    var out = {window_aspect: viewer.camera.aspect, aspect: ASPECT, frames: []};
    viewer.camera.aspect = ASPECT;  // as a window of that shape would set it
    for (var f = 0; f < Math.max(smm.frames || 1, 1); f += step) {
      if (viewer.animator.actions.length) viewer.animator.seek(f / smm.fps);
      viewer.scene.updateMatrixWorld(true);
      viewer.camera.updateMatrixWorld(true);
      viewer.camera.updateProjectionMatrix();
      var row = {frame: f};
      Object.keys(root.children).forEach(function (k) { row[k] = box(root.children[k].object); });
      out.frames.push(row);
    }
    var pre = document.createElement("pre");
    pre.id = "smm-probe";
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  }
  probe();
})();
</script>
</body>"""


def probe_framing(page: Path, out: Path, steps: int = 12, aspect: float = 1.0) -> dict:
    """Projected bounding boxes of the page's robot, ghost and target nodes over its frames.

    ``aspect`` (width / height) is the window shape the camera is set to; 1 is the
    narrowest the pages promise to frame.
    """
    import json

    text = page.read_text(encoding="utf-8")
    head, _, tail = text.rpartition("</body>")
    probe = _PROBE.replace("STEPS", str(steps)).replace("ASPECT", repr(float(aspect)))
    out.write_text(head + probe + tail, encoding="utf-8")
    dom = dump_dom(out, "")
    m = re.search(r'<pre id="smm-probe">(.*?)</pre>', dom, re.S)
    assert m, f"no probe output in the page's DOM ({len(dom)} characters)"
    return json.loads(m.group(1).replace("&quot;", '"'))


def assert_in_view(probe: dict, nodes: tuple[str, ...]) -> None:
    """Every projected corner of ``nodes`` inside the view (NDC in [-1, 1]) at every frame."""
    assert probe["frames"], probe
    for row in probe["frames"]:
        for name in nodes:
            b = row[name]
            assert b["corners"] >= 8, (name, row["frame"], b)
            lo, hi = np.array(b["lo"]), np.array(b["hi"])
            # x, y on screen; z in (-1, 1): between the near and the far plane
            assert np.all(lo >= -1.0) and np.all(hi <= 1.0), (name, row["frame"], lo, hi)


def panda_comparison_page(tmp_path: Path) -> tuple[Path, int]:
    """The Panda's side-by-side page with the same path twice: the ghost on the arm throughout."""
    from test_viz_data import panda_curve

    from smm_pin.motion.path_compare import compare_paths
    from smm_pin.viz.compare_html import write_comparison_html

    curve = panda_curve()
    q = curve.q
    cmp = compare_paths(curve, curve, start=q[len(q) // 4], goal=q[len(q) // 2], step=0.1)
    page = write_comparison_html(cmp.to_manifold_set(), tmp_path / "panda_both.html")
    return page, max(p.points for p in cmp.paths)


@pytest.mark.browser
def test_dh5_page_frames_the_whole_swept_arm_and_the_target(tmp_path, dh5_page):
    page, _ = dh5_page
    probe = probe_framing(page, tmp_path / "probe.html")
    assert_in_view(probe, ("robot", "target"))


@pytest.mark.browser
def test_panda_page_frames_the_whole_swept_arm_and_the_target(tmp_path):
    _, text = panda_page()
    page = tmp_path / "panda.html"
    page.write_text(text, encoding="utf-8")
    probe = probe_framing(page, tmp_path / "probe.html")
    assert_in_view(probe, ("robot", "target"))


def _with_script(page: Path, out: Path, body: str) -> Path:
    """A copy of ``page`` running ``body`` (JS) once the scene is replayed and frozen."""
    script = (
        "<script>(function () { function go() { if (document.body.dataset.ready !== '1') "
        "{ setTimeout(go, 10); return; } " + body + " viewer.set_dirty(); } go(); })();</script>"
    )
    head, _, tail = page.read_text(encoding="utf-8").rpartition("</body>")
    out.write_text(head + script + "</body>" + tail, encoding="utf-8")
    return out


def _hide(*paths: str) -> str:
    return " ".join(
        f"viewer.scene_tree.find({list(p.strip('/').split('/'))!r}).object.visible = false;"
        for p in paths
    )


def red(img: np.ndarray) -> np.ndarray:
    return hue_mask(img, 0, 8) | hue_mask(img, 352, 360)


def assert_target_visible(page: Path, fragment: str, tmp_path: Path, arm: tuple[str, ...]):
    """The red target's pixels with the arm drawn are (nearly) those with the arm hidden."""
    both = _with_script(page, tmp_path / "both.html", _hide("/Axes"))
    alone = _with_script(page, tmp_path / "alone.html", _hide("/Axes", *arm))
    a = red(screenshot(both, fragment, tmp_path / "both.png"))
    b = red(screenshot(alone, fragment, tmp_path / "alone.png"))
    assert b.sum() > 30, b.sum()  # the marker is drawn and in view
    seen = (a & b).sum() / b.sum()
    assert seen > 0.95, (seen, int(a.sum()), int(b.sum()))  # before this release: 0.73


@pytest.mark.browser
def test_panda_comparison_page_frames_both_arms_and_shows_the_target(tmp_path):
    """The same Panda path twice: the ghost lies on the arm at every frame, the target at
    the tool inside the wrist's shell; both stay in view and the target stays visible."""
    page, frames = panda_comparison_page(tmp_path)
    probe = probe_framing(page, tmp_path / "probe.html")
    assert_in_view(probe, ("robot", "compare", "target"))
    arm = ("/meshcat/robot", "/meshcat/compare")
    assert_target_visible(page, f"frame={frames // 2},still", tmp_path, arm)


@pytest.mark.browser
def test_dh5_comparison_ghost_does_not_z_fight_and_the_target_shows(tmp_path):
    """Path B = path A, then A moved by 1e-5 and 1e-4 rad: the ghost lies on (nearly) the same
    surfaces. Without a depth offset the arm's orange shows through the ghost in speckles
    where the depths nearly tie (before this release: 128 → 268 → 339 orange pixels); with
    it the picture stays that of exactly coinciding paths."""
    from smm_pin.motion.path_compare import compare_paths
    from smm_pin.sweep import sweep
    from smm_pin.viz.compare_html import write_comparison_html

    sw = sweep(dh5_set().load_task(), n=120)
    comp = sw.component_points(0)
    cmp = compare_paths(sw, sw, start=comp[len(comp) // 8], goal=comp[len(comp) // 2], step=0.05)
    both = cmp.to_manifold_set()
    orange, blend = [], []
    for k, eps in enumerate((0.0, 1e-5, 1e-4)):
        both.arrays["frames_b"] = both.arrays["frames_a"] + eps
        page = write_comparison_html(both, tmp_path / f"both{k}.html")
        img = screenshot(page, "frame=40,still", tmp_path / f"b{k}.png")
        orange.append(int(hue_mask(img, 15, 45).sum()))  # the arm, not under the ghost
        blend.append(int(hue_mask(img, 55, 100, 0.3).sum()))  # the arm seen through the ghost
    assert blend[0] > 300, blend  # the ghost covers the arm
    assert max(orange[1:]) <= 1.2 * orange[0] + 20, orange
    assert_target_visible(page, "frame=40,still", tmp_path, ("/meshcat/robot", "/meshcat/compare"))


@pytest.mark.browser
def test_plan_page_draws_the_tool_path_and_moves_the_arm(tmp_path):
    """``smm animate PLAN.npz --html``: the arm plays the plan, the tool path is drawn in red."""
    import plan_reference as ref
    from test_plan_io import ref_circle, ref_dh_urdf, write_csv

    import smm_pin
    from smm_pin.cli.main import main
    from smm_pin.motion.plan_file import load_plan
    from smm_pin.sweep import register_plugin, unregister_plugin
    from smm_pin.viz.html import animation_commands, standalone_html

    urdf = tmp_path / "yaw3r.urdf"
    urdf.write_text(ref_dh_urdf())  # the reference arm, with visuals
    robot = smm_pin.load_robot(str(urdf), frame="ee")
    assert ref.Yaw3RPlugin().matches(robot, "ee")
    wp = ref_circle()
    csv = write_csv(tmp_path / "circle.csv", wp)
    out, page = tmp_path / "plan.npz", tmp_path / "plan.html"
    argv = ["plan", str(urdf), "--frame", "ee", "--path", csv, "--cyclic", "--out", str(out)]
    plugin = register_plugin(ref.Yaw3RPlugin())  # the arm's sweep: a quick complete finder
    try:
        assert main(argv) == 0
    finally:
        unregister_plugin(plugin.name)
    assert main(["animate", str(out), "--html", str(page)]) == 0
    plan = load_plan(out)
    assert plan.points == len(wp)
    half = plan.points // 2
    a = screenshot(page, "frame=0,still", tmp_path / "a.png")
    b = screenshot(page, f"frame={half},still", tmp_path / "b.png")
    # the arm (orange links, hue ≈ 28°) is drawn and moves between the two waypoints
    orange_a, orange_b = hue_mask(a, 15, 45), hue_mask(b, 15, 45)
    assert orange_a.sum() > 200 and orange_b.sum() > 200, (orange_a.sum(), orange_b.sum())
    assert np.logical_xor(orange_a, orange_b).sum() > 100
    # the tool path: red pixels beyond those of the same arm page without it (its only red
    # is the x axis line); Meshcat lines are one pixel wide, so the margin is modest
    bare = tmp_path / "bare.html"
    cmds = animation_commands(robot, plan.q, closed=True, frame_points=wp)
    bare.write_text(standalone_html(cmds, meta={"fps": 30.0, "frames": plan.points}))
    c = screenshot(bare, "frame=0,still", tmp_path / "c.png")
    red = lambda img: (hue_mask(img, 0, 8) | hue_mask(img, 352, 360)).sum()  # noqa: E731
    assert red(a) > max(2 * red(c), red(c) + 50), (red(a), red(c))
    dom = dump_dom(page, "frame=3")
    assert f"plan along {len(wp)} waypoints (cyclic)" in dom and "red: tool path" in dom
