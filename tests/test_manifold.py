import json

import numpy as np
import pytest

import smm_pin
from smm_pin import InvalidParameter, ManifoldSet, ResultFileError


def make_result(paper_task) -> ManifoldSet:
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (10, 5))
    return ManifoldSet(
        q=q,
        component=np.array([0] * 6 + [1] * 3 + [-1]),
        method="test",
        robot="dh5",
        task=paper_task.to_dict(),
        joint_names=paper_task.robot.joint_names,
        params={"n": 3},
        seconds=0.5,
        info={"extra": 1},
        arrays={"chart_centers": np.zeros((2, 5))},
    )


def test_summary_counts(paper_task):
    r = make_result(paper_task)
    s = r.summary()
    assert s["points"] == 10 and s["components"] == 2 and s["component_sizes"] == [6, 3]
    assert s["noise_points"] == 1 and s["target"] == [0.2, 0.0, 0.3]
    for key in (
        "method",
        "robot",
        "target",
        "points",
        "components",
        "component_sizes",
        "seconds",
        "max_residual",
        "n",
        "extra",
    ):
        assert key in s
    json.dumps(s)


def test_save_load_round_trip_without_pickle(paper_task, tmp_path):
    r = make_result(paper_task)
    path = r.save(tmp_path / "r.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert set(npz.files) == {"q", "component", "meta", "chart_centers"}
        meta = json.loads(str(npz["meta"]))
    assert meta["version"] == smm_pin.__version__
    assert meta["joint_names"] == paper_task.robot.joint_names
    back = ManifoldSet.load(path)
    assert np.array_equal(back.q, r.q) and np.array_equal(back.component, r.component)
    assert back.params == {"n": 3} and back.arrays["chart_centers"].shape == (2, 5)
    assert back.load_task().to_dict() == paper_task.to_dict()
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


def test_failed_save_leaves_old_file(paper_task, tmp_path):
    r = make_result(paper_task)
    path = r.save(tmp_path / "r.npz")
    before = path.read_bytes()
    r.arrays["bad"] = np.array([object()])  # would need pickle to load
    with pytest.raises(InvalidParameter, match="'bad'"):
        r.save(path)
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]


def test_load_errors(tmp_path):
    with pytest.raises(ResultFileError, match="no such file"):
        ManifoldSet.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip")
    with pytest.raises(ResultFileError, match="not a readable"):
        ManifoldSet.load(junk)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ResultFileError, match="missing entries"):
        ManifoldSet.load(other)


def test_label_count_must_match(paper_task):
    with pytest.raises(InvalidParameter, match="one per point"):
        ManifoldSet(
            q=np.zeros((3, 5)),
            component=np.zeros(2),
            method="x",
            robot="dh5",
            task=paper_task.to_dict(),
            joint_names=paper_task.robot.joint_names,
        )
