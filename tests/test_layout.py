"""The layout of the package: no import cycle between the modules of ``bondem``, and no
module so long that it should be split.

Imports are read with ``ast`` (no import is executed). Every import counts, those inside
functions too (the same dependency, only deferred), except those under ``if TYPE_CHECKING:``
(never executed). An import of a package is an import of its ``__init__``: ``from .. import
__version__`` depends on ``bondem/__init__.py``, which imports everything; ``from . import
engine`` on ``engine`` (a module, or a package's ``__init__``). Importing ``a.b.c`` also runs
the ``__init__`` of the packages on the way (``a.b``) that do not contain the importer.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "bondem"
MAX_LINES = 500
LONG_OK = "over 500 lines"  # the words that, with a reason, let a module be longer


def modules(src: Path = SRC, package: str = PACKAGE) -> dict[str, Path]:
    """Dotted name of every module of the package -> its file (a package: its __init__)."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING"
            or isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(tree: ast.AST):
    """The Import / ImportFrom nodes of ``tree``, except under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
        else:
            stack.extend(ast.iter_child_nodes(node))


def _with_packages(target: str, importer: str, mods: dict[str, Path]) -> set[str]:
    """``target`` and the packages whose ``__init__`` importing it runs first: those on its
    way that do not contain ``importer`` (they have started already)."""
    out = {target}
    parts = target.split(".")
    for k in range(1, len(parts)):
        pkg = ".".join(parts[:k])
        if pkg in mods and not (importer + ".").startswith(pkg + "."):
            out.add(pkg)
    return out


def imports_of(name: str, mods: dict[str, Path]) -> set[str]:
    """The modules of the package that module ``name`` imports (see the module docstring)."""
    path = mods[name]
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    here = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in _import_nodes(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            if node.level:
                base = here.split(".")
                if node.level > 1:
                    base = base[:-(node.level - 1)]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            # ``from base import x``: the submodule base.x if there is one, else base itself
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                       for a in node.names]
        for t in targets:
            while t and t not in mods:  # ``import a.b.x`` where x is not a module
                t = t.rpartition(".")[0]
            if t and t != name:
                out |= _with_packages(t, name, mods)
    out.discard(name)
    return out


def import_graph(src: Path = SRC, package: str = PACKAGE) -> dict[str, set[str]]:
    """Module -> the modules of the package it imports."""
    mods = modules(src, package)
    return {name: imports_of(name, mods) for name in mods}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted, and
    a module that imports itself."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1 or v in graph[v]:
                        out.append(sorted(comp))
    return sorted(out)


def _a_cycle(comp: list[str], graph: dict[str, set[str]]) -> list[str]:
    """One closed path through the component's first module (breadth first: a shortest)."""
    inside = set(comp)
    start = comp[0]
    prev = {start: None}
    queue = [start]
    for v in queue:
        for w in sorted(graph[v] & inside):
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return [*reversed(path), start]
            if w not in prev:
                prev[w] = v
                queue.append(w)
    return comp  # pragma: no cover - a component always closes


def test_the_checker_sees_cycles(tmp_path):
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"e"}, "f": set()}
    assert cycles(g) == [["a", "b", "c"], ["e"]]
    assert _a_cycle(["a", "b", "c"], g) == ["a", "b", "c", "a"]
    files = {
        "__init__.py": "from . import a\nfrom ._v import V\n",
        "_v.py": "V = 1\n",
        "a.py": "from typing import TYPE_CHECKING\nimport numpy\n\nif TYPE_CHECKING:\n"
                "    from .b import B\n\n\ndef f():\n    from .sub import c\n",
        "b.py": "from . import a\nimport pkg.sub.c\n",
        "sub/__init__.py": "",
        "sub/c.py": "from .. import V\n",
    }
    for name, text in files.items():
        (tmp_path / "pkg" / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "pkg" / name).write_text(text)
    graph = import_graph(tmp_path, "pkg")
    assert graph == {"pkg": {"pkg.a", "pkg._v"}, "pkg._v": set(),
                     "pkg.a": {"pkg.sub", "pkg.sub.c"},  # deferred; the package on the way
                     "pkg.b": {"pkg.a", "pkg.sub", "pkg.sub.c"}, "pkg.sub": set(),
                     "pkg.sub.c": {"pkg"}}  # ``from .. import V``: the package's __init__
    assert cycles(graph) == [["pkg", "pkg.a", "pkg.sub.c"]]
    (tmp_path / "pkg" / "sub" / "c.py").write_text("from .._v import V\n")
    assert cycles(import_graph(tmp_path, "pkg")) == []


def test_no_import_cycle():
    graph = import_graph()
    found = cycles(graph)
    assert not found, "import cycles between the modules of bondem:\n" + "\n".join(
        "  " + " -> ".join(_a_cycle(c, graph)) + (f"   (component: {', '.join(c)})"
                                                   if len(c) > 2 else "")
        for c in found)


def test_no_module_over_500_lines_without_a_reason():
    long = []
    for path in modules().values():
        text = path.read_text(encoding="utf-8")
        n = len(text.splitlines())
        if n <= MAX_LINES:
            continue
        doc = ast.get_docstring(ast.parse(text)) or ""
        head = " ".join(doc.split("\n\n")[0].split())  # its first paragraph, one line
        if LONG_OK not in head:
            long.append(f"{path.relative_to(SRC)}: {n} lines")
    assert not long, (f"modules over {MAX_LINES} lines (split them, or say why not in the "
                      f"first paragraph of the docstring, with the words {LONG_OK!r}):\n  "
                      + "\n  ".join(long))
