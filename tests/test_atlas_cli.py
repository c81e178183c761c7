"""``smm atlas``: summary, JSON, result file, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smm_pin.bench.atlas import DH5_LARGEST_SEED
from smm_pin.cli.main import main
from smm_pin.manifold import ManifoldSet


def test_atlas_json_and_out(tmp_path, capsys):
    out = tmp_path / "a.npz"
    seed = [str(v) for v in DH5_LARGEST_SEED]
    code = main(
        [
            *("atlas", "dh5", "--sigma", "0.6", "--epsilon", "0.2", "--seed-config", *seed),
            *("--out", str(out), "--json"),
        ]
    )
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    assert s["method"] == "atlas" and s["robot"] == "dh5" and s["target"] == [0.2, 0.0, 0.3]
    assert s["charts"] == s["points"] > 0 and s["components"] == 1
    assert s["sigma"] == 0.6 and s["max_residual"] <= 1e-10
    for key in ("seconds_projection", "seconds_search", "seconds_clipping", "charts_per_second"):
        assert key in s
    res = ManifoldSet.load(out)
    assert res.arrays["chart_bases"].shape == (s["charts"], 5, 2)
    with np.load(out, allow_pickle=False) as npz:
        assert "chart_edges" in npz.files


def test_atlas_all_components_text(capsys):
    code = main(["atlas", "dh5", "--sigma", "0.6", "--epsilon", "0.2", "--all-components"])
    assert code == 0
    text = capsys.readouterr().out
    assert "components: 2" in text and "charts/s" in text


def test_atlas_curve_robot(capsys):
    code = main(["atlas", "ur5", "--task", "axis", "--target", "0.4", "0.1", "0.3", "0", "0", "-1"])
    assert code == 0
    assert "closed" in capsys.readouterr().out


def test_atlas_bad_input(capsys):
    with pytest.raises(SystemExit) as exc:  # argparse: one line, exit 2
        main(["atlas", "dh5", "--sigma", "-1"])
    assert exc.value.code == 2
    code = main(["atlas", "dh5", "--theta", "3"])
    assert code == 2
    assert "theta" in capsys.readouterr().err
    code = main(["atlas", "dh5", "--seed-config", "1", "2"])
    assert code == 2
    assert "seed configuration" in capsys.readouterr().err
    code = main(["atlas", "dh5", "--seed-config", "0", "0", "0", "0", "0", "--all-components"])
    assert code == 2
    code = main(["atlas", "panda", "--task", "axis"])  # no default target
    assert code == 2
