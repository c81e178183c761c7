"""Workspace maps: targets, symmetry, rows against per-target runs, the store, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import smm_pin
from smm_pin.ca import cellular_automata
from smm_pin.cli.main import main
from smm_pin.exceptions import InvalidParameter, SmmError
from smm_pin.sweep import sweep
from smm_pin.workspace import (
    MapStore,
    compute_map,
    grid_targets,
    half_plane,
    load_targets,
    read_map,
    read_map_meta,
    symmetry_reason,
)

#: dh5 reaches ‖p‖ ≤ Σ a_i = 1 m (joints 1 and 2 sit at the origin).
DH5_REACH = 1.0
#: Columns that differ between two equal maps: timings and the copy's provenance.
VOLATILE = ("seconds", "source_id")


def comparable(df):
    """The map without its timing columns, lists as tuples, for exact comparison."""
    out = df.drop(columns=list(VOLATILE)).copy()
    for col in out.columns:
        if out[col].dtype == object:
            out[col] = [None if v is None else tuple(np.asarray(v).tolist()) for v in out[col]]
    return out


# -- targets --------------------------------------------------------------------------
def test_grid_targets_include_both_ends_in_c_order():
    t = grid_targets([-0.95, 0.95, 0, 0.2, 0.3, 0.3], 0.1)
    assert len(t) == 20 * 3 * 1
    assert np.allclose(t.points[0], [-0.95, 0, 0.3]) and np.allclose(t.points[-1], [0.95, 0.2, 0.3])
    assert np.allclose(t.points[1], [-0.95, 0.1, 0.3])  # z fastest, then y
    assert t.spec == {"box": [-0.95, 0.95, 0, 0.2, 0.3, 0.3], "step": 0.1}


@pytest.mark.parametrize(
    ("box", "step", "word"),
    [([0, 1, 0, 1, 0], 0.1, "six"), ([1, 0, 0, 1, 0, 1], 0.1, "lower"), ([0, 1] * 3, 0.0, "> 0")],
)
def test_grid_targets_bad_input(box, step, word):
    with pytest.raises(InvalidParameter, match=word):
        grid_targets(box, step)


def test_load_targets_text_with_header_and_npy(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("x,y,z\n0.2, 0, 0.3\n# comment\n0.5 0 0.2\n")
    assert np.allclose(load_targets(f).points, [[0.2, 0, 0.3], [0.5, 0, 0.2]])
    g = tmp_path / "t.npy"
    np.save(g, np.array([[0.1, 0.2, 0.3]]))
    assert load_targets(g).points.shape == (1, 3)
    f.write_text("0.2 0 0.3\n0.5 0\n")
    with pytest.raises(InvalidParameter, match="three numbers"):
        load_targets(f)
    with pytest.raises(InvalidParameter, match="existing"):
        load_targets(tmp_path / "missing.csv")


# -- symmetry -------------------------------------------------------------------------
def test_symmetry_applies_to_dh5_position_only(dh5, panda, ur5):
    assert symmetry_reason(dh5, "position") is None
    assert symmetry_reason(ur5, "position") is None  # joint 1 at z = 0.089 m, on the z axis
    assert "pose" in symmetry_reason(dh5, "pose")
    assert "limits" in symmetry_reason(panda, "position")  # panda's joint 1 is limited


def test_symmetry_refused_when_joint1_is_off_the_base_axis():
    urdf = (Path(smm_pin.__file__).parent / "robots" / "dh5.urdf").read_text()
    xml = urdf.replace(
        '<origin xyz="0 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>',
        '<origin xyz="0.1 0 0" rpy="0 0 0"/>\n    <axis xyz="0 0 1"/>',
        1,
    )
    assert xml != urdf
    shifted = smm_pin.Robot.from_urdf_string(xml, frame="ee")
    assert "not a rotation about the base z axis" in symmetry_reason(shifted, "position")
    with pytest.raises(InvalidParameter, match="workers can load"):  # no file to reload
        compute_map(shifted, [[0.2, 0, 0.3]], Path("unused"), scheduler="serial")


def test_half_plane_groups_by_radius_and_height():
    pts = np.array([[0.3, 0.4, 0.1], [0.5, 0, 0.1], [0, -0.5, 0.1], [0.5, 0, 0.2]])
    group, reps = half_plane(pts)
    assert group[0] == group[1] == group[2] != group[3]
    assert np.allclose(reps[group[0]], [0.5, 0, 0.1]) and reps.shape == (2, 3)


# -- rows against per-target runs -----------------------------------------------------
#: Reachable targets with 1 and 2 components, one beyond reach, one on the base axis.
TARGETS = np.array(
    [[0.2, 0.0, 0.3], [0.3, 0.3, 0.0], [0.0, 0.9, 0.1], [-0.6, 0.2, 0.4], [0.9, 0.6, 0.3],
     [0.0, 0.0, 0.3]]
)  # fmt: skip


@pytest.fixture(scope="module")
def sweep_map(tmp_path_factory):
    out = tmp_path_factory.mktemp("maps") / "sweep"
    df = compute_map("dh5", TARGETS, out, method="sweep", scheduler="serial", symmetry="off")
    return out, df


def test_sweep_map_counts_equal_per_target_sweep(dh5, sweep_map):
    _, df = sweep_map
    assert list(df["target_id"]) == list(range(len(TARGETS)))
    for i, p in enumerate(TARGETS[:-1]):
        row = df.iloc[i]
        ref = sweep(smm_pin.PositionTask(dh5, p), n=300)
        assert row["error"] is pd_na() and row["components"] == ref.n_components
        assert list(row["component_sizes"]) == ref.component_sizes
        assert row["points"] == ref.points
        assert bool(row["reachable"]) == (np.linalg.norm(p) <= DH5_REACH)  # analysis
        if row["reachable"]:
            assert row["max_residual"] <= 1e-12
            # grid measure: points × (2π / 299)² rad²
            cell = (2 * math.pi / 299) ** 2
            assert np.allclose(row["component_measure"], np.array(ref.component_sizes) * cell)
            assert list(row["component_closed"]) == [True] * ref.n_components  # no limits
        else:
            assert row["components"] == 0 and "reach" in str(row["empty_reason"])
    assert df["components"].iloc[:5].tolist() == [2, 1, 2, 2, 0]
    on_axis = df.iloc[-1]
    assert "InvalidTarget" in on_axis["error"] and on_axis["components"] is pd_na()


def pd_na():
    import pandas as pd

    return pd.NA


def test_cli_sweep_json_agrees_with_the_map(sweep_map, capsys):
    _, df = sweep_map
    for i in (0, 3):
        assert main(["sweep", "--target", *map(str, TARGETS[i]), "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["components"] == df["components"].iloc[i]
        assert out["component_sizes"] == list(df["component_sizes"].iloc[i])


def test_ca_map_counts_equal_per_target_ca(dh5, tmp_path):
    pts = TARGETS[[0, 2, 4]]
    params = {"cell": 0.3, "seeds": 256}
    df = compute_map("dh5", pts, tmp_path / "ca", method="ca", params=params, scheduler="serial")
    assert df.attrs["smm_map"]["symmetry"]["used"]  # rows on a circle are copies
    for i, p in enumerate(pts):
        ref = cellular_automata(
            smm_pin.PositionTask(dh5, p), cell=0.3, seeds=256, max_cells=500_000
        )
        assert df["components"].iloc[i] == ref.n_components
        assert bool(df["reachable"].iloc[i]) == (ref.points > 0)
        assert df["complete"].iloc[i] == ref.info["complete"]
    assert list(df["components"]) == [2, 2, 0]
    assert df["component_measure"].iloc[0] is None  # CA does not measure


def test_symmetry_shortcut_gives_the_full_table(tmp_path):
    t = grid_targets([-0.75, 0.75, -0.75, 0.75, 0.0, 0.5], 0.5)  # 4 × 4 × 2, no axis point
    full = compute_map("dh5", t, tmp_path / "full", method="sweep", scheduler="serial",
                       symmetry="off", params={"n": 120})  # fmt: skip
    half = compute_map("dh5", t, tmp_path / "half", method="sweep", scheduler="serial",
                       symmetry="on", params={"n": 120})  # fmt: skip
    assert (half["source_id"] != half["target_id"]).sum() > len(t) // 2  # most rows copied
    a, b = comparable(full), comparable(half)
    b["max_residual"] = a["max_residual"]  # rounding differs at ~1e-16 between rotated targets
    assert half["max_residual"].max() <= 1e-12
    assert a.equals(b)


def test_pose_map_fixes_the_orientation(tmp_path, ur5):
    pts = np.array([[0.4, 0.1, 0.3], [3.0, 0.0, 0.0]])
    params = {"cell": 0.4, "seeds": 256}
    df = compute_map(ur5, pts, tmp_path / "pose", task="axis", orientation=[0, 0, -1],
                     method="ca", params=params, scheduler="serial")  # fmt: skip
    meta = df.attrs["smm_map"]
    assert meta["spec"]["orientation"] == [0, 0, -1] and not meta["symmetry"]["used"]
    assert bool(df["reachable"].iloc[0]) and not bool(df["reachable"].iloc[1])


# -- the store ------------------------------------------------------------------------
def test_rerun_resumes_and_refuses_other_parameters(sweep_map, tmp_path):
    out, df = sweep_map
    chunks = sorted(p.name for p in out.glob("part-*.parquet"))
    again = compute_map("dh5", TARGETS, out, method="sweep", scheduler="serial", symmetry="off")
    assert sorted(p.name for p in out.glob("part-*.parquet")) == chunks  # nothing recomputed
    assert comparable(again).equals(comparable(df))  # the failed target is not retried
    with pytest.raises(InvalidParameter, match=r"spec.params: stored .*'n': 300.*'n': 200"):
        compute_map("dh5", TARGETS, out, method="sweep", params={"n": 200}, scheduler="serial")
    with pytest.raises(InvalidParameter, match="targets"):
        compute_map("dh5", TARGETS[:2], out, method="sweep", scheduler="serial", symmetry="off")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("x")
    with pytest.raises(InvalidParameter, match="empty or new folder"):
        compute_map("dh5", TARGETS, tmp_path / "other", scheduler="serial")
    meta = read_map_meta(out)
    assert meta["spec"]["robot"] == "dh5" and meta["version"] == smm_pin.__version__


def test_store_keeps_whole_chunks_only(tmp_path):
    spec = {"robot": "dh5", "task": "position", "method": "sweep"}
    meta = {"spec": spec, "targets": {"count": 4}, "symmetry": {}}
    with MapStore(tmp_path / "m", meta) as store:
        store.write_chunk([{"target_id": 3, "x": 0.0, "y": 0.0, "z": 0.0, "error": "E: x"}])
        assert store.done_ids().tolist() == [3]
    # a temporary left by a killed writer is ignored by readers and removed on reopen
    junk = tmp_path / "m" / ".part-000001.parquet.abc.tmp"
    junk.write_bytes(b"PAR1 half a file")
    assert len(read_map(tmp_path / "m")) == 1
    with MapStore(tmp_path / "m", meta) as store:
        assert not junk.exists() and store.done_ids().tolist() == [3]
    import pandas as pd  # the directory reads as a plain Parquet dataset too

    assert pd.read_parquet(tmp_path / "m")["target_id"].tolist() == [3]


# -- command line ---------------------------------------------------------------------
def test_cli_map_summary_and_bad_input(tmp_path, capsys):
    out = tmp_path / "m"
    args = ["map", "dh5", "--box", "0.3", "1.1", "0", "0", "0.1", "0.1", "--step", "0.4"]
    assert main([*args, "--method", "sweep", "--n", "60", "--scheduler", "serial",
                 "--out", str(out), "--json"]) == 0  # fmt: skip
    s = json.loads(capsys.readouterr().out)
    assert s["targets"] == 3 and s["reachable"] == 2 and s["errors"] == 0
    assert s["params"]["n"] == 60 and s["symmetry"]["used"]
    for bad, word in (
        (["--out", str(out)], "--step"),  # --box without --step
        (["--step", "0.4", "--orientation", "0", "0", "0", "--out", str(out)], "--orientation"),
        (["--step", "0.4", "--method", "ca", "--n", "5", "--out", str(out)], "--n"),
        (["--step", "0.4", "--method", "sweep", "--n", "61", "--out", str(out)], "differs"),
    ):
        assert main(args[:9] + bad + ["--scheduler", "serial"]) == 2
        err = capsys.readouterr().err
        assert word in err and len(err.strip().splitlines()) == 1


def test_bad_arguments_raise_smm_errors(tmp_path):
    for kwargs in ({"symmetry": "maybe"}, {"method": "magic"}, {"batch_size": 0},
                   {"task": "pose"}, {"params": {"nn": 3}, "method": "sweep"}):  # fmt: skip
        with pytest.raises(SmmError):
            compute_map("dh5", TARGETS[:1], tmp_path / "x", scheduler="serial", **kwargs)
    for bad in ([[np.nan, 0, 0]], [[0.1, 0.2]], np.zeros((0, 3))):
        with pytest.raises(InvalidParameter, match="targets"):
            compute_map("dh5", bad, tmp_path / "y", scheduler="serial")
    assert not (tmp_path / "y").exists()


# -- pictures -------------------------------------------------------------------------
def test_plot_map_dir_png_and_html(sweep_map, tmp_path, capsys):
    from PIL import Image

    out, _ = sweep_map
    png = tmp_path / "map.png"
    assert main(["plot", str(out), "--out", str(png), "--slices", "4", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["targets_drawn"] == len(TARGETS) and s["max_components"] == 2
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    orange = np.all(np.abs(img - [255, 127, 14]) <= 3, axis=2)  # tab10 orange: 2 manifolds
    blue = np.all(np.abs(img - [31, 119, 180]) <= 3, axis=2)  # tab10 blue: 1
    assert orange.sum() > 100 and blue.sum() > 100
    page = tmp_path / "map.html"
    assert main(["plot", str(out), "--out", str(page)]) == 0
    text = page.read_text()
    assert "smm_pin map: dh5" in text and '"drawn": 5' in text  # 4 reachable, 1 error


def test_closed_flag_marks_components_that_reach_a_joint_limit(panda):
    from smm_pin.manifold import ManifoldSet
    from smm_pin.workspace.compute import result_row

    mid = 0.5 * (panda.lower + panda.upper)
    at_limit = mid.copy()
    at_limit[3] = panda.lower[3] + 0.01  # within one CA cell (0.1 rad) of joint 4's limit
    task = smm_pin.PositionTask(panda, panda.frame_position(mid))
    res = ManifoldSet(q=[mid, mid + 0.01, at_limit, at_limit + np.eye(7)[3] * 0.01],
                      component=[0, 0, 1, 1], method="ca", robot="panda", task=task.to_dict(),
                      joint_names=panda.joint_names, params={"cell": 0.1},
                      info={"cell_side": [0.1] * 7})  # fmt: skip
    row = result_row(res, task)
    assert row["component_closed"] == [True, False] and row["component_sizes"] == [2, 2]
    assert row["component_measure"] is None  # CA: not measured


def test_hybrid_map_measures_chart_areas(dh5, tmp_path):
    df = compute_map("dh5", TARGETS[:1], tmp_path / "h", method="hybrid", scheduler="serial")
    row = df.iloc[0]
    assert row["components"] == sweep(smm_pin.PositionTask(dh5, TARGETS[0])).n_components == 2
    assert all(m > 0 for m in row["component_measure"]) and row["max_residual"] <= 1e-9


def _fd_singular(robot, q, h=1e-5) -> bool:
    """σ_min/σ_max ≤ 1e-6 of a central-difference position Jacobian (not the engine's code)."""
    cols = [(robot.frame_position(q + h * e) - robot.frame_position(q - h * e)) / (2 * h)
            for e in np.eye(robot.nq)]  # fmt: skip
    s = np.linalg.svd(np.array(cols).T, compute_uv=False)
    return bool(s[-1] <= 1e-6 * s[0])


def test_row_sizes_and_singular_flag_against_finite_differences(dh5):
    from smm_pin.manifold import ManifoldSet
    from smm_pin.workspace.compute import result_row

    rng = np.random.default_rng(13)
    regular = rng.uniform(dh5.lower, dh5.upper, size=(4, dh5.nq))
    assert not any(_fd_singular(dh5, q) for q in regular)
    stretched = np.zeros(dh5.nq)  # dh5 at q = 0: the position Jacobian has rank 2
    assert _fd_singular(dh5, stretched)
    task = smm_pin.PositionTask(dh5, dh5.frame_position(regular[0]))
    kw = {"method": "ca", "robot": "dh5", "task": task.to_dict(), "joint_names": dh5.joint_names,
          "params": {"cell": 0.1}}  # fmt: skip
    for q, singular in ((regular, False), (np.vstack([regular, stretched]), True)):
        comp = [0, 0, 2, -1, 2][: len(q)]  # label 1 absent, one noise point
        row = result_row(ManifoldSet(q=q, component=comp, **kw), task)
        assert row["singular"] is singular and row["singular_source"] == "sample"
        assert row["components"] == 2 and row["component_sizes"] == [2, len(q) - 3]
        assert row["noise_points"] == 1
    many = rng.integers(-1, 40, size=500)  # many labels: the bincount path
    row = result_row(ManifoldSet(q=rng.uniform(-1, 1, (500, dh5.nq)), component=many, **kw), task)
    present = sorted(set(many.tolist()) - {-1})
    assert row["components"] == len(present)
    assert row["component_sizes"] == [int(np.sum(many == k)) for k in present]


def test_map_with_a_scene_checks_collisions_at_every_target(tmp_path):
    """A scene reaches every target's sweep: counts equal the per-target collision sweep."""
    scene = tmp_path / "ball.yaml"
    scene.write_text(
        "obstacles:\n  - {name: ball, shape: sphere, radius: 0.05, pose: [0, 0, 0.2, 0, 0, 0]}\n"
    )
    settings = {"scene": str(scene), "srdf": None, "self_collision": False, "clearance": 0.0}
    pts = [[0.2, 0.0, 0.3], [0.25, 0.0, 0.3]]
    df = compute_map(
        "dh5", pts, tmp_path / "m", method="sweep", collisions=settings, scheduler="serial"
    )
    meta = df.attrs["smm_map"]
    assert meta["symmetry"]["used"] is False and "collisions" in meta["symmetry"]["reason"]
    assert meta["spec"]["collisions"]["obstacles"][0]["name"] == "ball"
    robot = smm_pin.load_robot("dh5", scene=scene, self_collision=False)
    plain = smm_pin.load_robot("dh5")
    for p, row in zip(pts, df.sort_values("target_id").itertuples(), strict=True):
        with_ball = sweep(smm_pin.PositionTask(robot, p), n=300).n_components
        assert row.components == with_ball
        assert with_ball != sweep(smm_pin.PositionTask(plain, p), n=300).n_components
    # a different scene is a different map: the rerun refuses
    with pytest.raises(InvalidParameter):
        compute_map("dh5", pts, tmp_path / "m", method="sweep", scheduler="serial")
