"""Issue 19, part 1: when the finder is complete, its components are the answer.

Two cases where one atlas over every component got the count wrong:

- *close pair*: the 4R arm of ``tests/reference.py`` with joint 4's upper limit moved to
  −1.0058 rad (just under the top of one of its self-motion loops at the target below):
  the limit cuts each of two loops into two arcs whose ends lie 0.18 rad apart on the
  limit face, closer than σ = 0.3. One atlas joined them (2 components); the brute-force
  reference (projection + flood + clustering at 0.1 rad) and the CA say 4.
- *thin strip*: the Panda axis target of issue 19, where the sweep (complete) finds 8
  components, one of them a strip about 0.006 rad wide that one atlas covered with nine
  one-chart pieces (16 components).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from reference import ARM4_URDF, brute_force_reference, random_reachable

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.cli.main import main
from smm_pin.components.neighbors import WrappedKDTree
from smm_pin.hybrid import hybrid

#: The thin-strip target of issue 19 (x y z [m], tool axis).
STRIP_TARGET = [
    0.40553629670058255,
    0.34226230074367614,
    0.7220644104468316,
    0.1967539651476151,
    0.6584274304621535,
    0.7264717448144126,
]


@pytest.fixture(scope="module")
def close_pair():
    base = smm_pin.Robot.from_urdf_string(ARM4_URDF, frame="tool")
    target = base.frame_position(random_reachable(base, 5))
    urdf = ARM4_URDF.replace(
        '<limit lower="-2.8" upper="2.8"', '<limit lower="-2.8" upper="-1.0058"'
    )
    assert urdf != ARM4_URDF
    task = smm_pin.PositionTask(smm_pin.Robot.from_urdf_string(urdf, frame="tool"), target)
    ref = brute_force_reference(task, samples=3000, radius=0.1, confirm=True)
    assert ref.valid, ref.note
    return task, ref


def test_the_close_pair_is_closer_than_sigma(close_pair):
    task, ref = close_pair
    periodic = task.robot.periodic
    gaps = [
        float(WrappedKDTree(ref.points[ref.labels == a], periodic)
              .query(ref.points[ref.labels == b])[0].min())
        for a in range(ref.count)
        for b in range(a + 1, ref.count)
    ]  # fmt: skip
    assert ref.count == 4
    assert sum(g < 0.25 for g in gaps) == 2  # two pairs 0.18 rad apart, < σ = 0.3


@pytest.mark.parametrize("method", ["hybrid", "atlas"])
def test_close_pair_keeps_the_finders_count(close_pair, method):
    task, ref = close_pair
    r = hybrid(task) if method == "hybrid" else all_components(task)
    info = r.info
    assert info["finder_complete"] and info["finder_components"] == ref.count
    assert r.n_components == ref.count, info["disagreements"]
    assert info["complete"] is True and info["disagreements"] == []
    assert info["one_atlas_per_component"] is True
    assert info["finder_points_covered"] == info["finder_points_checked"] > 0
    # each result component lies on one reference component, all of them hit
    _, nn = WrappedKDTree(ref.points, task.robot.periodic).query(r.q)
    pairs = set(zip(r.component.tolist(), ref.labels[nn].tolist(), strict=True))
    assert len(pairs) == ref.count
    assert task.errors(r.q).max() <= 1e-9 and task.robot.within_limits(r.q, tol=0.0).all()


@pytest.fixture(scope="module")
def strip_run():
    """``smm hybrid panda --task axis --target STRIP_TARGET --json``: exit code and JSON."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["hybrid", "panda", "--task", "axis", "--target",
                     *map(str, STRIP_TARGET), "--json"])  # fmt: skip
    return code, json.loads(out.getvalue())


def test_thin_strip_reports_the_finders_8(strip_run):
    code, s = strip_run
    assert code == 0 and s["finder"] == "sweep" and s["finder_components"] == 8
    assert s["components"] == 8 and s["complete"] is True and s["disagreements"] == []
    assert s["finder_points_covered"] == s["finder_points_checked"]
    # the strip: one finder component covered by several chart pieces, named and explained
    split = {k: v for k, v in s["atlas_pieces"].items() if v > 1}
    assert split, s["atlas_pieces"]
    assert any("so it is one component" in n for n in s["finder_decides"])
    assert s["max_residual"] <= 1e-9


def test_incomplete_finder_keeps_one_atlas_and_says_who_may_be_wrong(paper_task):
    """A finder that is not complete does not decide: one atlas, disagreements explained."""
    from smm_pin.finder import find_components

    found = find_components(paper_task, "ca", ca_cell=0.3, ca_seeds=256)
    assert found.n_components == 2
    found.component[:] = 0  # a finder that merged the two, and says it is not complete
    found.info["complete"] = False
    found.info.pop("component_singular", None)
    r = all_components(paper_task, finder_result=found, sigma=0.45)
    assert r.info["one_atlas_per_component"] is False and r.info["complete"] is False
    assert r.n_components == 2 and r.info["finder_decides"] == []
    msgs = [d for d in r.info["disagreements"] if "components, the atlas" in d]
    assert msgs and all("not complete, so either may be wrong" in d for d in msgs)
    assert np.isfinite(r.q).all()


@pytest.mark.slow
def test_thin_strip_count_agrees_with_brute_force(panda, strip_run):
    """The finder's 8 against projection + flood + clustering (no method of ours)."""
    ref = brute_force_reference(smm_pin.AxisTask(panda, STRIP_TARGET), samples=3000, radius=0.3)
    assert ref.valid, ref.note
    assert strip_run[1]["components"] == ref.count == 8
