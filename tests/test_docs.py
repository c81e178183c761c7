"""The documentation site builds without a warning and says what the code does.

- ``mkdocs build --strict`` (the one command the README names) succeeds: no broken
  link or anchor, no page missing from the nav, no docstring mkdocstrings cannot read;
- the architecture page lists every folder and top-level module of ``smm_pin``, and
  nothing that is not there;
- every Python block in ``docs/`` runs, and a block followed by "prints" prints exactly
  the block after it;
- every example script a tutorial shows is run by a test, and every example has a
  tutorial;
- every ``smm_pin.…`` name the pages mention exists, every ``smm`` subcommand has a
  section on the command-line page, and nothing points outside the repository.
"""

from __future__ import annotations

import ast
import contextlib
import importlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PACKAGE = ROOT / "smm_pin"
EXAMPLES = ROOT / "examples"
PAGES = sorted(DOCS.rglob("*.md"))

#: A fenced block: its language and its body.
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
#: A snippet include (pymdownx.snippets) of a repository file.
INCLUDE = re.compile(r'^--8<-- "([^"]+)"\s*$', re.M)


def _section(text: str, heading: str) -> str:
    """The text under ``## heading`` up to the next ``## `` heading."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert match, f"section '## {heading}' not found"
    return match.group(1)


def _table_names(section: str) -> list[str]:
    """The names in backticks in the first column of a Markdown table."""
    return re.findall(r"^\| `([^`]+)` \|", section, re.M)


def _python_blocks(text: str) -> list[tuple[str, str | None]]:
    """Each ```python block of a page and, when "prints" follows it, the block after."""
    blocks = list(FENCE.finditer(text))
    found = []
    for i, block in enumerate(blocks):
        if block.group(1) != "python" or INCLUDE.search(block.group(2)):
            continue
        expected = None
        if i + 1 < len(blocks):
            between = text[block.end() : blocks[i + 1].start()].strip()
            if between.startswith("prints"):
                expected = blocks[i + 1].group(2)
        found.append((block.group(2), expected))
    return found


def _page_id(page: Path) -> str:
    return page.relative_to(DOCS).as_posix()


# -- the build -----------------------------------------------------------------------------


def test_site_builds_strict(tmp_path):
    pytest.importorskip("mkdocs", reason="MkDocs is not installed (pip install '.[test]')")
    pytest.importorskip("material", reason="mkdocs-material is not installed")
    pytest.importorskip("mkdocstrings", reason="mkdocstrings is not installed")
    site = tmp_path / "site"
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-4000:]
    for page in ("index.html", "architecture/index.html", "api/index.html"):
        assert (site / page).is_file(), page
    # the API reference is generated from the docstrings, not empty headings
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    assert "Load a robot by name or URDF path" in api
    # the tutorials include the example scripts themselves
    tutorial = (site / "tutorials" / "01_reproduce_table2" / "index.html").read_text("utf-8")
    assert "compare_methods" in tutorial


# -- the architecture page matches the package ------------------------------------------


def _package_folders() -> set[str]:
    folders = set()
    for here, dirs, _files in os.walk(PACKAGE):
        dirs[:] = [d for d in dirs if d != "__pycache__" and not d.startswith(".")]
        for d in dirs:
            folders.add((Path(here) / d).relative_to(PACKAGE).as_posix() + "/")
    return folders


def test_architecture_lists_every_folder_and_no_other():
    page = (DOCS / "architecture.md").read_text(encoding="utf-8")
    listed = _table_names(_section(page, "Folders"))
    assert len(listed) == len(set(listed)), f"a folder is listed twice: {listed}"
    actual = _package_folders()
    missing, extra = sorted(actual - set(listed)), sorted(set(listed) - actual)
    assert not missing and not extra, (
        f"docs/architecture.md '## Folders' does not match smm_pin/: "
        f"add a line for {missing}, remove {extra}"
    )


def test_architecture_lists_every_top_level_module_and_no_other():
    page = (DOCS / "architecture.md").read_text(encoding="utf-8")
    listed = _table_names(_section(page, "Top-level modules"))
    actual = {p.name for p in PACKAGE.glob("*.py")}
    missing, extra = sorted(actual - set(listed)), sorted(set(listed) - actual)
    assert not missing and not extra, (
        f"docs/architecture.md '## Top-level modules' does not match smm_pin/*.py: "
        f"add {missing}, remove {extra}"
    )


def test_architecture_move_table_names_files_that_exist():
    """Where the modules moved: every new path exists, a module moved whole is gone."""
    page = (DOCS / "architecture.md").read_text(encoding="utf-8")
    rows = re.findall(
        r"^\| (.+?) \| (.+?) \|$", _section(page, "Where the modules moved (issue 21)"), re.M
    )
    rows = [(before, now) for before, now in rows if before not in ("before", "---")]
    assert len(rows) >= 20
    path = re.compile(r"`(smm_pin/[\w/]+\.py)`")
    for before, now in rows:
        new = path.findall(now)
        assert new and all((ROOT / p).is_file() for p in new), now
        old = path.findall(before)
        assert len(old) == 1, before
        if before == f"`{old[0]}`":  # the whole module moved: the old file is gone
            assert not (ROOT / old[0]).exists(), f"{old[0]} still exists"
        else:  # a part moved out of a module that stays
            assert (ROOT / old[0]).is_file(), f"{old[0]} does not exist"


def _floors() -> dict[str, int]:
    """Folder (``x/``, ``x/y/``) or top-level module (``x.py``) → its floor on the page."""
    page = (DOCS / "architecture.md").read_text(encoding="utf-8")
    items = re.findall(
        r"^(\d+)\. (.*?)(?=^\d+\. |^\S|\Z)", _section(page, "The floors, lowest first"), re.M | re.S
    )
    floors: dict[str, int] = {}
    for number, text in items:
        for name in re.findall(r"`([\w/]+/|\w+\.py)`", text):
            if (PACKAGE / name).exists():
                floors.setdefault(name, int(number))
    return floors


def _unit(module: str, floors: dict[str, int]) -> str | None:
    """The floor unit of a dotted module name (its longest listed folder, or its file)."""
    parts = module.split(".")[1:]
    for i in range(len(parts), 0, -1):
        folder = "/".join(parts[:i]) + "/"
        if folder in floors:
            return folder
    name = parts[0] + ".py" if parts else "__init__.py"
    return name if name in floors else None


def _import_time_imports(path: Path) -> list[str]:
    """smm_pin modules that ``path`` imports at import time (module level, not TYPE_CHECKING)."""
    module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    package = package.removesuffix(".__init__")
    found = []
    for node in ast.parse(path.read_text(encoding="utf-8")).body:  # module level only
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            found.append(".".join(base + ([node.module] if node.module else [])))
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("smm_pin"):
            found.append(node.module)
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("smm_pin")]
    return found


def test_architecture_floors_are_the_import_order():
    """At import time a module imports only from its own floor or the floors below."""
    floors = _floors()
    placed = set(floors)
    expected = (_package_folders() - {"robots/"}) | {
        p.name for p in PACKAGE.glob("*.py") if p.name not in ("__init__.py", "__main__.py")
    }
    # nested folders may sit on their parent's floor
    unplaced = sorted(
        name for name in expected - placed if not any(name.startswith(f) for f in placed)
    )
    assert not unplaced, f"docs/architecture.md: no floor for {unplaced}"
    upward = []
    for path in PACKAGE.rglob("*.py"):
        if path.name == "__main__.py" or path == PACKAGE / "__init__.py":
            continue
        here = _unit(".".join(path.relative_to(ROOT).with_suffix("").parts), floors)
        for target in _import_time_imports(path):
            there = _unit(target, floors)
            if here and there and floors[there] > floors[here]:
                upward.append(
                    f"{path.relative_to(PACKAGE)} (floor {floors[here]}) imports "
                    f"{target} (floor {floors[there]})"
                )
    assert not upward, "imports against the floors of docs/architecture.md:\n" + "\n".join(upward)


# -- every Python example the docs show runs ----------------------------------------------

RUNNABLE = [page for page in PAGES if _python_blocks(page.read_text(encoding="utf-8"))]


@pytest.mark.parametrize("page", RUNNABLE, ids=_page_id)
def test_python_blocks_run_and_print_what_the_page_says(page, tmp_path, monkeypatch):
    """Every ```python block of the page runs (in order, one namespace, a clean folder)."""
    (tmp_path / "examples").symlink_to(EXAMPLES)  # pages refer to files as from the root
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__main__"}
    for k, (code, expected) in enumerate(_python_blocks(page.read_text(encoding="utf-8"))):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, f"{_page_id(page)} block {k}", "exec"), namespace)
        if expected is not None:
            assert out.getvalue() == expected, f"{_page_id(page)} block {k}"


@pytest.mark.parametrize("page", RUNNABLE, ids=_page_id)
def test_every_runnable_page_checks_an_output(page):
    """Each page with Python shows what one of its blocks prints, so the test above checks it."""
    blocks = _python_blocks(page.read_text(encoding="utf-8"))
    assert any(expected is not None for _code, expected in blocks), _page_id(page)


def _tests_that_run(script: str) -> list[str]:
    """Test files that run ``examples/<script>`` as a subprocess."""
    return [
        p.name
        for p in (ROOT / "tests").glob("test_*.py")
        if p.name != "test_docs.py"
        and f'"{script}"' in (text := p.read_text(encoding="utf-8"))
        and "subprocess.run" in text
    ]


def test_examples_shown_in_the_docs_are_run_by_tests():
    shown = {
        Path(path).name
        for page in PAGES
        for path in INCLUDE.findall(page.read_text(encoding="utf-8"))
        if path.startswith("examples/") and path.endswith(".py")
    }
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from test_examples import CASES
    finally:
        sys.path.remove(str(ROOT / "tests"))
    not_run = sorted(s for s in shown if s not in CASES and not _tests_that_run(s))
    assert not not_run, f"examples shown in docs/ that no test runs: {not_run}"
    # and every example script (but the figure maker, which needs Chromium) has a tutorial
    scripts = {p.name for p in EXAMPLES.glob("[0-9]*.py")}
    assert scripts <= shown, f"examples without a tutorial page: {sorted(scripts - shown)}"


# -- the pages say what the code does ----------------------------------------------------


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for name in parts[i:]:
                obj = getattr(obj, name)
        except AttributeError:
            return False
        return True
    return False


def test_every_smm_pin_name_on_the_pages_exists():
    names = set()
    for page in [*PAGES, ROOT / "README.md"]:
        text = page.read_text(encoding="utf-8")
        names |= set(re.findall(r"`(smm_pin(?:\.\w+)+)", text))
        names |= set(re.findall(r"^::: (smm_pin(?:\.\w+)+)", text, re.M))
    missing = sorted(n for n in names if not _resolves(n))
    assert names and not missing, f"names in the docs that smm_pin does not have: {missing}"


def test_api_reference_shows_every_public_name():
    import smm_pin

    page = (DOCS / "api.md").read_text(encoding="utf-8")
    shown = {name.rsplit(".", 1)[-1] for name in re.findall(r"^::: (smm_pin[\w.]*)", page, re.M)}
    missing = sorted(n for n in smm_pin.__all__ if n != "__version__" and n not in shown)
    assert not missing, f"docs/api.md has no '::: smm_pin.X' entry for {missing}"


def test_cli_page_has_a_section_per_command():
    from smm_pin.cli.main import COMMANDS

    page = (DOCS / "cli.md").read_text(encoding="utf-8")
    headings = set(re.findall(r"^## `smm (\w+)`", page, re.M))
    missing = sorted(set(COMMANDS) - headings)
    assert not missing, f"docs/cli.md has no '## `smm X`' section for {missing}"


def test_nothing_points_outside_the_repository():
    link = re.compile(r"\]\(([^)\s]+)\)")
    for page in [*PAGES, ROOT / "README.md"]:
        text = page.read_text(encoding="utf-8")
        assert "DESIGN.md" not in text and "shared/" not in text, page
        for target in link.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue  # a web address or an anchor on the same page
            resolved = (page.parent / target.split("#")[0]).resolve()
            assert resolved.is_relative_to(ROOT), f"{page.name}: {target} leaves the repository"
            assert resolved.exists(), f"{page.name}: {target} does not exist"
        for path in INCLUDE.findall(text):
            assert (ROOT / path).resolve().is_relative_to(ROOT) and (ROOT / path).is_file()


def test_docstrings_point_inside_the_repository():
    """The API reference renders the docstrings: they must not send readers away either."""
    offenders = [
        p.relative_to(ROOT).as_posix()
        for p in PACKAGE.rglob("*.py")
        if "DESIGN.md" in (text := p.read_text(encoding="utf-8")) or "../shared" in text
    ]
    assert not offenders, f"modules that refer to files outside the repository: {offenders}"


def test_readme_names_the_docs_build_command():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "mkdocs build --strict" in text
    assert (ROOT / "mkdocs.yml").is_file()
