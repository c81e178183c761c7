"""``smm path``, ``smm animate --html``, ``smm plot`` from the command line."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from PIL import Image
from test_viz_data import dh5_set

from smm_pin.cli.main import main
from smm_pin.manifold import ManifoldSet


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    return dh5_set().save(tmp_path_factory.mktemp("viz") / "set.npz")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_path_cli_writes_a_path_file(capsys, tmp_path, result_file):
    out = tmp_path / "p.npz"
    code, stdout, _ = run(capsys, "path", result_file, "--component", 1, "--out", out, "--json")
    assert code == 0
    summary = json.loads(stdout)
    assert summary["method"] == "path" and summary["component"] == 1
    assert summary["max_residual"] <= 1e-8 and summary["max_step_rad"] <= 0.05
    p = ManifoldSet.load(out)
    assert p.points == summary["frames"] and set(p.component) == {1}


def test_path_cli_between(capsys, tmp_path, result_file):
    ms = dh5_set()
    a, b = ms.component_points(0)[[0, 100]]
    code, stdout, _ = run(
        capsys, "path", result_file, "--from", *a, "--to", *b, "--step", "0.04", "--json"
    )
    s = json.loads(stdout)
    assert code == 0 and s["kind"] == "between" and s["max_step_rad"] <= 0.04


def test_animate_cli_html(capsys, tmp_path, result_file):
    page = tmp_path / "a.html"
    code, stdout, _ = run(capsys, "animate", result_file, "--html", page, "--ghosts", 2)
    assert code == 0 and page.is_file() and f"html: {page}" in stdout
    assert "MeshCat.Viewer" in page.read_text()


def test_plot_cli(capsys, tmp_path, result_file):
    out = tmp_path / "f.png"
    code, stdout, _ = run(
        capsys, "plot", result_file, result_file, "--out", out, "--size", 6, 3, "--dpi", 50
    )
    assert code == 0 and "(300×150 px)" in stdout
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape == (150, 300, 3) and np.any(img < 200)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["path", "missing.npz"], "cannot read result file"),
        (["path", "{set}", "--component", "9"], "invalid component 9"),
        (["path", "{set}", "--from", "1", "2"], "5 finite joint values"),
        (["animate", "{set}"], "one of the arguments --html --serve is required"),
        (["animate", "{set}", "--serve", "--host", "0.0.0.0"], "loopback"),
        (["plot", "{set}", "--out", "x.png", "--axes", "q1", "q2", "q7"], "invalid axis 'q7'"),
    ],
)
def test_bad_input_exit_2_one_line(capsys, result_file, argv, needle):
    argv = [a.replace("{set}", str(result_file)) for a in argv]
    with pytest.raises(SystemExit) as exc:
        sys.exit(main(argv))
    err = capsys.readouterr().err
    assert exc.value.code == 2 and needle in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
