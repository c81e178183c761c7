"""Fenced blocks of the project's Markdown pages, and which of them are outputs to check.

Conventions (README.md and docs/**/*.md), checked by ``tests/test_readme.py`` and
``tests/test_first_minutes.py``:

- **Transcript**: a fenced block with no language or ``text`` / ``console`` whose first
  line starts with ``$ ``. Each ``$ COMMAND`` line is run (bash, in a scratch folder
  where ``examples/`` and ``robots/`` of the repository are reachable by those relative
  paths); every line after it, up to the next ``$ ``, must be a line of what the command
  printed (stdout and stderr), in any order — a block may show only some of the lines.
- **Output after a command**: a fenced block with no language or ``text`` right after a
  ``bash`` or ``python`` block (at most a short sentence such as "prints" between them).
  A ``python`` block's output must be exactly what the code prints (the page's python
  blocks run before it, in order, in one namespace); a ``bash`` block's commands are run
  on their own, in a scratch folder, and each output line must be among what they print.
- In an expected line ``…`` (U+2026) matches anything (a time, a path).
- **Quick start**: the ``bash`` block right after the line ``<!-- quickstart -->`` (without
  the marker, the first ``bash`` block under a "Quick start" heading); the fresh-copy test
  runs its commands in order in the copy's root (``#`` comments dropped, ``\\``
  continuations joined), so the block must not write into the checkout: its first command
  moves to a scratch folder (``cd "$(mktemp -d)"``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUTPUT_LANGS = ("", "text", "console", "output")
COMMAND_LANGS = ("bash", "sh", "shell", "python")
QUICKSTART_MARKER = "<!-- quickstart -->"
_FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})\s*([\w+-]*)")


@dataclass
class Block:
    """A fenced block: its file, first line (1-based), language, text and what precedes it."""

    path: Path
    line: int
    lang: str
    text: str
    before: str  # the Markdown between the previous block (or the file start) and this one
    previous: Block | None = None

    @property
    def where(self) -> str:
        return f"{self.path.relative_to(REPO)}:{self.line}"

    @property
    def is_transcript(self) -> bool:
        first = next((ln for ln in self.text.splitlines() if ln.strip()), "")
        return self.lang in OUTPUT_LANGS and first.startswith("$ ")

    @property
    def is_output_of_previous(self) -> bool:
        if self.lang not in OUTPUT_LANGS or self.is_transcript or self.previous is None:
            return False
        gap = self.before.strip()
        return self.previous.lang in COMMAND_LANGS and len(gap) <= 200 and "#" not in gap


def blocks(path: Path) -> list[Block]:
    """Every fenced block of a Markdown file, in order."""
    out: list[Block] = []
    lines = path.read_text(encoding="utf-8").splitlines()
    i, prose_start = 0, 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, lang, start = m.group(2), m.group(3).lower(), i
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        indent = len(m.group(1))
        body = "\n".join(ln[indent:] for ln in lines[i + 1 : j])
        before = "\n".join(lines[prose_start:start])
        out.append(Block(path, start + 1, lang, body + "\n", before, out[-1] if out else None))
        i = prose_start = j + 1
    return out


def pages() -> list[Path]:
    """README.md and the documentation pages (docs/**/*.md)."""
    return [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]


def shell_commands(text: str) -> list[str]:
    """The commands of a bash block: continuations joined, comments and blank lines dropped."""
    joined = re.sub(r"\\\n\s*", " ", text)
    out = []
    for line in joined.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        out.append(re.sub(r"\s+#\s.*$", "", line))  # a trailing comment
    return out


def quickstart(path: Path) -> Block | None:
    """The bash block after the ``<!-- quickstart -->`` marker; without a marker, the first
    bash block after a "Quick start" heading; None when there is neither."""
    found = blocks(path)
    for b in found:
        tail = [ln.strip() for ln in b.before.splitlines() if ln.strip()]
        if tail and tail[-1] == QUICKSTART_MARKER and b.lang in ("bash", "sh", "shell"):
            return b
    under = False
    for b in found:
        heads = [ln for ln in b.before.splitlines() if ln.startswith("#")]
        if heads:
            under = "quick start" in heads[-1].lower()
        if under and b.lang in ("bash", "sh", "shell"):
            return b
    return None


def transcript(block: Block) -> list[tuple[str, str]]:
    """A transcript's (command, expected output) pairs; ``\\`` continues a command."""
    pairs: list[tuple[str, list[str]]] = []
    lines = block.text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("$ "):
            cmd = line[2:]
            while cmd.endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd[:-1] + " " + lines[i].strip()
            pairs.append((cmd, []))
        elif pairs:
            pairs[-1][1].append(line)
        i += 1
    return [(cmd, "\n".join(out)) for cmd, out in pairs]


def expected_pattern(line: str) -> re.Pattern:
    """An expected output line as a pattern: literal text, ``…`` matching anything."""
    return re.compile(".*".join(re.escape(p) for p in line.rstrip().split("…")) + r"\s*")


def missing_lines(expected: str, actual: str) -> list[str]:
    """Expected lines (non-blank) that match no line of ``actual``."""
    got = [ln.rstrip() for ln in actual.splitlines()]
    out = []
    for line in expected.splitlines():
        if not line.strip():
            continue
        pat = expected_pattern(line)
        if not any(pat.fullmatch(g) for g in got):
            out.append(line)
    return out
