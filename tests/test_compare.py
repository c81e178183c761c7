"""The methods agree: same components, each covering the others (issue 7).

On the paper's target and two others (one with two manifolds, one with one;
targets whose manifolds are well apart — (0.5, 0, 0.2) has two that come
within 0.03 rad, below the CA and atlas resolutions, see docs/limits.md),
the sweep (N = 300), the cellular automaton, the atlas seeded by random starts
only, and the hybrid must report the same number of components, matched one to
one, with stated coverage tolerances (wrap-around distances, rad):

- atlas / hybrid chart centres are within σ of every sweep point of the same
  component (the atlas's covering radius), plus the sweep grid spacing;
- every sweep point is within a cell diagonal of a CA representative, and
  CA representatives and chart centres are within the sweep's own gaps of a
  sweep point (the sweep is sparse where the manifold is tangent to its grid
  lines: measured ≤ 0.39 rad at N = 300 on these targets);
- every configuration has task error ≤ 1e-9.
"""

import json
import math

import numpy as np
import pytest

import smm_pin
from smm_pin.atlas import all_components
from smm_pin.ca import cellular_automata
from smm_pin.cli.main import main
from smm_pin.compare import compare_methods, compare_results
from smm_pin.hybrid import hybrid
from smm_pin.sweep import sweep

from helpers import PAPER_TARGET

SIGMA = 0.3
CELL = 0.1
SWEEP_GAP = 0.45  # largest hole of the N = 300 sweep near folds on these targets [rad]


def methods():
    return {
        "sweep": lambda t: sweep(t, n=300),
        "ca": lambda t: cellular_automata(t, cell=CELL),
        "atlas": lambda t: all_components(t, use_sweep=False, starts=100, rng=1),
        "hybrid": lambda t: hybrid(t),
    }


@pytest.fixture(scope="module", params=[PAPER_TARGET, (0.6, 0.3, -0.2), (0.1, 0.1, 0.6)])
def comparison(request, dh5):
    task = smm_pin.PositionTask(dh5, request.param)
    return compare_methods(task, methods())


def test_all_methods_find_the_same_components(comparison):
    assert comparison.agree, comparison.disagreements
    n = comparison.results["sweep"].n_components
    for name, result in comparison.results.items():
        assert result.n_components == n, name
        if name != "sweep":
            assert len(comparison.matches[name]) == n, name


def test_each_method_covers_the_others(comparison):
    diag = CELL * math.sqrt(5)
    tol = {
        "ca": (diag, SWEEP_GAP),
        "atlas": (SIGMA + 0.05, SWEEP_GAP),
        "hybrid": (SIGMA + 0.05, SWEEP_GAP),
    }
    for name, (of_sweep, by_sweep) in tol.items():
        for m in comparison.matches[name]:
            assert m.coverage_ab <= of_sweep, (name, m)  # sweep points near this method's
            assert m.coverage_ba <= by_sweep, (name, m)  # this method's points near the sweep's


def test_every_configuration_is_on_the_manifold(comparison, dh5):
    for name, result in comparison.results.items():
        task = result.load_task(dh5)
        sample = result.q[:: max(1, result.points // 300)]
        assert task.errors(sample).max() <= 1e-9, name
        assert result.max_residual <= 1e-9, name


def test_disagreement_is_reported_not_hidden(paper_task):
    s = sweep(paper_task, n=120)
    one = smm_pin.ManifoldSet(
        q=s.component_points(0),
        component=np.zeros(s.component_sizes[0]),
        method="partial",
        robot=s.robot,
        task=s.task,
        joint_names=s.joint_names,
    )
    c = compare_results({"sweep": s, "partial": one}, paper_task.robot.periodic)
    assert not c.agree
    assert any("matches no" in d or "components" in d for d in c.disagreements)


def test_demo_writes_its_files(tmp_path, capsys):
    code = main(["demo", "--out-dir", str(tmp_path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["agree"]
    for name in (
        "sweep.npz",
        "atlas.npz",
        "ca.npz",
        "hybrid.npz",
        "comparison.md",
        "manifolds.png",
        "self_motion.html",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    assert {r["method"] for r in out["rows"]} == {"sweep", "ca", "atlas", "hybrid"}
    paper = {r["method"]: r["paper_s"] for r in out["rows"]}
    assert paper["sweep"] == 0.46 and paper["atlas"] == 11.9 and paper["ca"] == 11_347.0
    assert "| sweep |" in (tmp_path / "comparison.md").read_text()
