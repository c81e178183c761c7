"""Scene files that are too big, too far, ambiguous or hostile (issue 20, scenes).

Bounds on numbers and on the obstacle count, duplicate keys, YAML 1.2 floats, alias
bombs and deep nesting: each is one line and exit 2 on the command line (a
SceneError in Python), or, for ``5e-2``, the number it says.
"""

from __future__ import annotations

import time

import pytest

from smm_pin.cli.main import main
from smm_pin.collision.scene import DEFAULT_MAX_OBSTACLES, MAX_COORDINATE, load_scene
from smm_pin.collision.scene_yaml import MAX_DEPTH
from smm_pin.exceptions import SceneError


def write(tmp_path, text: str, name: str = "scene.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return f


def one_line(capsys, *argv, needle: str) -> str:
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    return lines[0]


SPHERE = "{{shape: sphere, radius: {r}, pose: [{x}, 0, 0.2, 0, 0, 0]}}"


@pytest.mark.parametrize(
    ("obstacle", "needle"),
    [
        (SPHERE.format(r=0.05, x="1e200"), "pose"),  # collides with nothing … or everything
        (SPHERE.format(r=0.05, x=1001), "[-1000, 1000]"),
        (SPHERE.format(r="1e4", x=0), "radius"),
        ("{shape: box, size: [0.1, 0.1, 2e3]}", "size"),
        ("{shape: capsule, radius: 0.1, length: 1e9}", "length"),
        ("{shape: sphere, radius: 0.1, rpy: [0, 0, 1e300]}", "rpy"),
        ("{shape: mesh, file: m.stl, scale: 1e300}", "scale"),
        ("{shape: mesh, file: m.stl, scale: [1, 1, 1e-9]}", "[1e-06, 1000]"),
    ],
)
def test_numbers_are_bounded(tmp_path, capsys, obstacle, needle):
    (tmp_path / "m.stl").write_text("solid m\nendsolid m\n")
    f = write(tmp_path, f"obstacles:\n  - {obstacle}\n")
    with pytest.raises(SceneError, match="valid is"):
        load_scene(f)
    one_line(capsys, "info", "dh5", "--scene", f, needle=needle)


def test_the_largest_allowed_numbers_load(tmp_path):
    f = write(tmp_path, f"obstacles:\n  - {SPHERE.format(r=MAX_COORDINATE, x=-MAX_COORDINATE)}\n")
    (o,) = load_scene(f).obstacles
    assert o.dimensions == (1000.0,) and o.xyz_rpy[0] == -1000.0


def test_obstacle_count_is_bounded_and_overridable(tmp_path, capsys, monkeypatch):
    many = DEFAULT_MAX_OBSTACLES + 1
    lines = [f"  - {{shape: sphere, radius: 0.01, pose: [{i * 0.01}, 2, 0]}}" for i in range(many)]
    f = write(tmp_path, "obstacles:\n" + "\n".join(lines) + "\n")
    one_line(capsys, "info", "dh5", "--scene", f, needle=f"at most {DEFAULT_MAX_OBSTACLES:,}")
    monkeypatch.setenv("SMM_MAX_OBSTACLES", str(many))
    assert len(load_scene(f).obstacles) == many
    monkeypatch.setenv("SMM_MAX_OBSTACLES", "lots")
    with pytest.raises(SceneError, match="SMM_MAX_OBSTACLES"):
        load_scene(f)


def test_an_alias_bomb_is_refused_cheaply(tmp_path, capsys):
    # 20,001 obstacles from one anchor: ≈ 100 KB of YAML
    text = "obstacles:\n  - &o {shape: sphere, radius: 0.01, pose: [0, 2, 0]}\n"
    text += "".join("  - *o\n" for _ in range(20_000))
    f = write(tmp_path, text)
    t0 = time.process_time()
    line = one_line(capsys, "info", "dh5", "--scene", f, needle="20,001 obstacles")
    assert time.process_time() - t0 < 5.0  # refused on the count, before any obstacle is built
    assert "at most" in line
    # nested aliases (a "billion laughs" shape, 9⁹ ones) in a field: a bounded message
    levels = ["&a0 [1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    levels += [f"&a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]" for k in range(1, 10)]
    for field in ("name", "pose", "shape"):
        bomb = write(tmp_path, "obstacles:\n  - {shape: sphere, radius: 0.1, "
                     f"{field}: [{', '.join(levels)}]}}\n".replace("shape: sphere, radius: 0.1, "
                     "shape", "radius: 0.1, shape"), f"{field}.yaml")  # fmt: skip
        t0 = time.process_time()
        line = one_line(capsys, "info", "dh5", "--scene", bomb, needle="list of 10: [[1, 1")
        assert time.process_time() - t0 < 5.0 and len(line) < 400


def test_duplicate_keys_are_refused(tmp_path, capsys):
    f = write(
        tmp_path,
        "obstacles:\n  - {shape: sphere, radius: 0.1, pose: [0, 2, 0]}\n"
        "obstacles:\n  - {shape: box, size: [1, 1, 1], pose: [0, -2, 0]}\n",
    )
    one_line(capsys, "info", "dh5", "--scene", f, needle="'obstacles' given twice (line 3)")
    g = write(tmp_path, "obstacles:\n  - {shape: sphere, radius: 0.1, radius: 0.2}\n", "g.yaml")
    with pytest.raises(SceneError, match="'radius' given twice"):
        load_scene(g)
    # merge keys are not duplicates: an obstacle may take its defaults from an anchor
    h = write(
        tmp_path,
        "obstacles:\n  - &ball {shape: sphere, radius: 0.1, pose: [0, 2, 0]}\n"
        "  - {<<: *ball, name: other, pose: [0, -2, 0]}\n",
        "h.yaml",
    )
    balls = load_scene(h).obstacles
    assert [o.xyz_rpy[1] for o in balls] == [2.0, -2.0] and balls[1].dimensions == (0.1,)


@pytest.mark.parametrize(
    ("text", "value"), [("5e-2", 0.05), ("1E-1", 0.1), ("+2.5e-2", 0.025), (".5", 0.5)]
)
def test_yaml_12_floats_are_numbers(tmp_path, text, value):
    f = write(tmp_path, f"obstacles:\n  - {{shape: sphere, radius: {text}, pose: [0, 2, 0]}}\n")
    (o,) = load_scene(f).obstacles
    assert o.dimensions == (value,)
    q = write(tmp_path, 'obstacles:\n  - {shape: sphere, radius: "5e-2"}\n', "q.yaml")
    with pytest.raises(SceneError, match="radius '5e-2'"):  # a quoted string stays a string
        load_scene(q)


@pytest.mark.parametrize("opening", ["[", "{a: ", "- "])
def test_deep_nesting_is_one_line(tmp_path, capsys, opening):
    if opening == "- ":
        text = "obstacles:\n" + "".join("  " * i + "-\n" for i in range(1, 5001))
    else:
        text = "obstacles: " + opening * 5000
    f = write(tmp_path, text)
    line = one_line(capsys, "info", "dh5", "--scene", f, needle="bad scene")
    assert f"{MAX_DEPTH} levels" in line or "YAML" in line
