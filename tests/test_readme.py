"""The README's quick-start snippet prints exactly what the README says it prints."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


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
