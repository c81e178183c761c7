"""Scene files that are too big, too far, ambiguous or hostile (issue 20, scenes).

Bounds on numbers and on the obstacle count, duplicate keys, YAML 1.2 floats, alias
bombs and deep nesting: each is one line and exit 2 on the command line (a
SceneError in Python), or, for ``5e-2``, the number it says.
"""

from __future__ import annotations

import math
import time

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from smm_pin.cli.main import main
from smm_pin.collision.scene import DEFAULT_MAX_OBSTACLES, MAX_ANGLE, MAX_COORDINATE, load_scene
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


# -- the contract under random scene files -------------------------------------------------------


def _mostly(valid, invalid, odds: int = 24):
    """``valid`` ``odds`` times to one ``invalid``: most files reach the loaded scene."""
    return st.sampled_from([True] * odds + [False]).flatmap(lambda ok: valid if ok else invalid)


_bad = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, -0.0, 1e300, -2e3, 2e3, True, "5e-2", "x", None]),
)
_size = _mostly(st.floats(1e-3, 1e3), _bad)
_coordinate = _mostly(st.floats(-1e3, 1e3), _bad)
_angle = _mostly(st.floats(-10, 10), _bad)


def _list(item, count: int):
    return _mostly(st.lists(item, min_size=count, max_size=count), st.lists(_bad, max_size=7))


@st.composite
def _obstacle(draw):
    shape = draw(_mostly(st.sampled_from(["box", "sphere", "cylinder", "capsule"]),
                         st.sampled_from(["cone", "", 3])))  # fmt: skip
    entry: dict = {"shape": shape}
    if shape == "box":
        entry["size"] = draw(_list(_size, 3))
    elif shape in ("sphere", "cylinder", "capsule"):
        entry["radius"] = draw(_size)
        if shape != "sphere":
            entry["length"] = draw(_size)
    if draw(st.booleans()):
        entry["pose"] = draw(_list(_coordinate, 3).flatmap(
            lambda xyz: _list(_angle, 3).map(lambda rpy: xyz + rpy)))  # fmt: skip
    return entry


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(obstacles=st.lists(_obstacle(), max_size=4), as_text=st.booleans())
def test_random_scene_files_load_in_bounds_or_raise_scene_error(tmp_path, obstacles, as_text):
    """A random scene loads with every number within its stated bound, or is a SceneError."""
    import yaml

    f = tmp_path / "random.yaml"
    data = {"obstacles": obstacles}
    f.write_text(yaml.safe_dump(data) if as_text else yaml.safe_dump(data, default_flow_style=True))
    try:
        scene = load_scene(f)
    except SceneError:
        event("refused")
        return
    event("loaded")
    assert len(scene.obstacles) == len(obstacles)
    for o, given_ in zip(scene.obstacles, obstacles, strict=True):
        assert o.shape == given_["shape"]
        assert all(math.isfinite(v) and 0 < v <= MAX_COORDINATE for v in o.dimensions)
        assert all(abs(v) <= MAX_COORDINATE for v in o.xyz_rpy[:3])
        assert all(abs(v) <= MAX_ANGLE for v in o.xyz_rpy[3:])
        if "radius" in given_:
            assert o.dimensions[0] == float(given_["radius"])  # the number given, read as such
        if "pose" in given_:  # three numbers are x y z with no rotation
            pose = list(given_["pose"]) + ([0.0] * 3 if len(given_["pose"]) == 3 else [])
            assert o.xyz_rpy == tuple(float(v) for v in pose)
