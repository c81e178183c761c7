"""The package's layout: no import circles, no private name imported across modules.

Imports are read from the source (the AST), not executed, so an import inside a
function counts as much as one at the top: a lazy import is still a dependency
and a circle through it is still a circle. Two kinds of import are not edges:
those under ``if TYPE_CHECKING:`` (never run) and imports of the root package
``smm_pin`` itself (it imports nothing at run time: its names are lazy, PEP 562).
"""

from __future__ import annotations

import ast
from pathlib import Path

import smm_pin

PACKAGE = Path(smm_pin.__file__).resolve().parent


def _modules() -> dict[str, tuple[Path, bool]]:
    """Module name → (file, is a package's ``__init__``)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = ("smm_pin", *path.relative_to(PACKAGE).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                skip.update(id(n) for n in ast.walk(child))
    return skip


def _imports(modules):
    """Yield (importer, imported module, imported name or None) for every smm_pin import."""
    for name, (path, is_pkg) in modules.items():
        package = name if is_pkg else name.rsplit(".", 1)[0]
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_nodes(tree)
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] != "smm_pin":
                    continue
                for alias in node.names:
                    yield name, target, alias.name
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == "smm_pin":
                        yield name, alias.name, None


def _graph(modules) -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {m: set() for m in modules}
    for importer, target, name in _imports(modules):
        sub = f"{target}.{name}" if name else target
        dep = sub if sub in modules else target
        if dep in modules and dep not in (importer, "smm_pin"):
            edges[importer].add(dep)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    counter = 0
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def test_no_import_circles():
    assert _cycles(_graph(_modules())) == []


def test_the_circle_finder_finds_a_circle():
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(edges) == [["a", "b", "c"]]


def test_no_private_name_imported_from_another_module():
    modules = _modules()
    private = [
        f"{importer} imports {name} from {target}"
        for importer, target, name in _imports(modules)
        if name
        and name.startswith("_")
        and not name.startswith("__")
        and f"{target}.{name}" not in modules
        and target != importer
    ]
    assert private == []


def test_modules_are_near_the_size_guide():
    """One concept per module: none far past the ~400-line guide (the largest are named)."""
    sizes = {
        str(path.relative_to(PACKAGE)): len(path.read_text(encoding="utf-8").splitlines())
        for path, _ in _modules().values()
    }
    assert {p: n for p, n in sizes.items() if n > 520} == {}
