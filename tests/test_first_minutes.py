"""The first ten minutes of a new user: quick start and examples in a fresh copy, nothing left.

The fresh-copy test copies the repository's files (what ``git ls-files`` lists, plus
new files not ignored: what a commit of the working tree would hold) into a temporary
folder, commits them there, runs the README's quick start (the ``bash`` block after
``<!-- quickstart -->``, see ``tests/markdown_blocks.py``) and then every example in
order, as a user would from the checkout's root, with the copy's own ``smm_pin`` on
``PYTHONPATH``, and requires ``git status --porcelain --ignored`` of the copy to be
empty: no file left (ignored ones count too), none rewritten. Examples run with
``SMM_EXAMPLE_SMALL=1`` (``examples/07``: a coarser map grid).

Also here: ``smm bench`` says what it runs on stderr, ``smm compare --full`` refuses
over the memory budget before computing, ``examples/make_readme_figures.py`` writes
only into a folder it is given.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from markdown_blocks import QUICKSTART_MARKER, REPO, pages, quickstart, shell_commands

EXAMPLES = sorted(p.name for p in (REPO / "examples").glob("[0-9][0-9]_*.py"))


def _git(*args: str, cwd: Path) -> str:
    proc = subprocess.run(
        ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=120, check=True
    )
    return proc.stdout


def fresh_copy(dest: Path) -> Path:
    """The repository's files (tracked and new, not ignored) in ``dest``, committed there."""
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("needs git and a git checkout")
    names = _git("ls-files", "-z", "--cached", "--others", "--exclude-standard", cwd=REPO)
    for name in filter(None, names.split("\0")):
        src, dst = REPO / name, dest / name
        if src.is_symlink():  # a tracked link (smm_pin/robots -> ../robots) stays a link
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.symlink_to(os.readlink(src))
        elif src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    _git("init", "-q", cwd=dest)
    _git("add", "-A", cwd=dest)
    _git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "copy", cwd=dest)
    return dest


def user_env(copy: Path, tmp: Path) -> dict:
    """A user's shell in the copy: ``smm`` on PATH, the copy's package imported."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = str(copy)
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # no __pycache__ in the copy (a user's would be ignored)
    env["MPLBACKEND"] = "Agg"
    env["SMM_EXAMPLE_SMALL"] = "1"
    env["TMPDIR"] = str(tmp)  # temporary folders (mktemp -d, tempfile) land in pytest's
    return env


def quickstart_commands() -> list[str]:
    for page in pages():
        block = quickstart(page)
        if block is not None:
            return shell_commands(block.text)
    pytest.fail(f"no quick-start block: put {QUICKSTART_MARKER} before the README's bash block")
    return []  # not reached


@pytest.mark.slow
def test_fresh_copy_runs_the_quick_start_and_every_example_and_leaves_nothing(tmp_path):
    copy = fresh_copy(tmp_path / "copy")
    (tmp_path / "tmp").mkdir()
    env = user_env(copy, tmp_path / "tmp")
    commands = quickstart_commands()
    script = "set -euo pipefail\ntrap 'echo \"quick start failed at: $BASH_COMMAND\" >&2' ERR\n"
    proc = subprocess.run(
        ["bash", "-c", script + "\n".join(commands)],
        cwd=copy,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"{proc.stdout[-1500:]}\n{proc.stderr[-2500:]}"
    status = ["status", "--porcelain", "--ignored", "--untracked-files=all"]
    after_quickstart = _git(*status, cwd=copy)
    for name in EXAMPLES:
        proc = subprocess.run(
            [sys.executable, f"examples/{name}"],
            cwd=copy,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, f"{name}: {proc.stderr[-2500:]}"
    after_examples = _git(*status, cwd=copy)
    # the examples first: their check does not depend on the README
    assert after_examples == after_quickstart, (
        f"the examples left or changed in the checkout:\n{after_examples}"
    )
    assert not [p.name for p in (tmp_path / "tmp").iterdir() if p.name.startswith("smm-example")]
    assert after_quickstart == "", (
        f"the quick start left or changed in the checkout:\n{after_quickstart}"
    )


def test_make_readme_figures_writes_only_when_given_a_folder(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(REPO / "examples" / "make_readme_figures.py")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and "usage:" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_bench_prints_one_progress_line_per_case_on_stderr():
    cases = ["sweep-n300", "sweep-n300-grid"]
    proc = subprocess.run(
        [sys.executable, "-m", "smm_pin", "bench", "--case", *cases, "--repeat", "1", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("bench: [")]
    assert lines == ["bench: [1/2] sweep-n300 (1 runs)", "bench: [2/2] sweep-n300-grid (1 runs)"]
    assert proc.stdout.lstrip().startswith("{")  # stdout keeps the one JSON object


def test_compare_full_refuses_over_the_budget_before_computing(tmp_path):
    env = {**os.environ, "SMM_MEMORY_BUDGET": "2G"}
    proc = subprocess.run(
        [sys.executable, "-m", "smm_pin", "compare", "--full", "--json"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "smm compare --full" in proc.stderr and "over the memory budget of 2 GiB" in proc.stderr
    assert "Traceback" not in proc.stderr and "running" not in proc.stderr  # nothing ran


def test_full_compare_estimate_bounds_the_measured_peak():
    """The estimate is at least the 4.0 GB peak measured for ``smm compare --full`` (dh5)."""
    import smm_pin
    from smm_pin.compare import full_compare_bytes

    task = smm_pin.PositionTask(smm_pin.load_robot("dh5"), [0.2, 0.0, 0.3])
    est = full_compare_bytes(task)
    assert 4.0e9 <= est <= 6.0e9, est  # measured 4.0 GB (docs/limits.md); not wildly above
