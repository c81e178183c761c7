"""The README's quick-start snippet prints exactly what the README says it prints."""

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from markdown_blocks import REPO, blocks, missing_lines, pages, shell_commands, transcript

README = REPO / "README.md"


def test_quick_start_snippet_output():
    text = README.read_text(encoding="utf-8")
    match = re.search(r"## Quick start.*?```python\n(.*?)```\s*prints\s*```\n(.*?)```", text, re.S)
    assert match, "quick-start snippet not found"
    code, expected = match.groups()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    assert out.getvalue() == expected


def test_readme_names_the_two_setup_commands_and_ci_runs_the_test_one():
    text = README.read_text(encoding="utf-8")
    assert "pip install . && smm demo" in text
    assert "pip install '.[test]' && python -m pytest -q" in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert "python -m pytest -q" in ci


# -- every output block in README.md and docs/ is what its command prints ----------------------
# (the conventions are in tests/markdown_blocks.py)

OUTPUTS = [
    b for page in pages() for b in blocks(page) if b.is_transcript or b.is_output_of_previous
]


def scratch(folder: Path) -> dict:
    """A scratch folder where ``examples/`` and ``robots/`` resolve; the environment to run in."""
    for name in ("examples", "robots"):
        (folder / name).symlink_to(REPO / name, target_is_directory=True)
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"  # smm
    env.setdefault("MPLBACKEND", "Agg")
    return env


def run_shell(cmd: str, cwd: Path, env: dict, *, check: bool = True) -> str:
    """What ``cmd`` prints (stdout, then stderr); ``check``: it must exit 0."""
    proc = subprocess.run(
        ["bash", "-c", cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )
    if check:
        assert proc.returncode == 0, f"$ {cmd}\nexit {proc.returncode}\n{proc.stderr[-2000:]}"
    return proc.stdout + proc.stderr


def test_output_blocks_are_found():
    """The README has output blocks, and each is recognised as one (not skipped silently)."""
    assert any(b.path.name == "README.md" for b in OUTPUTS)


@pytest.mark.slow
@pytest.mark.parametrize("block", OUTPUTS, ids=[b.where for b in OUTPUTS])
def test_output_block_is_what_its_command_prints(block, tmp_path, monkeypatch):
    env = scratch(tmp_path)
    if block.is_transcript:
        for cmd, expected in transcript(block):
            printed = run_shell(cmd, tmp_path, env, check=False)  # a transcript may show an error
            missing = missing_lines(expected, printed)
            assert not missing, (
                f"{block.where}: $ {cmd}\nnot printed:\n"
                + "\n".join(missing)
                + "\n-- printed:\n"
                + printed[-3000:]
            )
        return
    prev = block.previous
    if prev.lang == "python":  # the page's python blocks up to it, in one namespace, in order
        monkeypatch.chdir(tmp_path)
        namespace: dict = {}
        for b in blocks(block.path):
            if b.lang != "python" or b.line > prev.line:
                continue
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(b.text, b.where, "exec"), namespace)
        assert out.getvalue() == block.text, f"{block.where}: printed {out.getvalue()!r}"
        return
    printed = "".join(run_shell(cmd, tmp_path, env) for cmd in shell_commands(prev.text))
    missing = missing_lines(block.text, printed)
    assert not missing, (
        f"{block.where}: not printed by {prev.where}:\n"
        + "\n".join(missing)
        + "\n-- printed:\n"
        + printed[-3000:]
    )
