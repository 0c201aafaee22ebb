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


# ---------------------------------------------------------------- the root of the package
# Issue 29: every concept is a package; at the root of ``src/bondem/`` stand only the
# facade, its public re-exports (the shims of moved modules) and truly cross-cutting pieces,
# each with the reason it is there. A new module goes into the package of its concept (see
# docs/contributing/design.md, "The map of the house"), not here.
ROOT_MODULES = {
    "bondem": "the public API (``bondem.Simulation``, ``Material``, ...), re-exported",
    "bondem._version": "the version, read by packaging and ``bondem --version``",
    "bondem.simulation": "the facade: ``Simulation``, over engine, bonds, walls and the cell",
    "bondem.run_context": "the facade's run entry (a mixin of ``Simulation``), beside it",
    "bondem.state_checks": "the facade's checks of the state before a run (a mixin)",
    "bondem.state": "the particle state (host arrays) that every layer reads",
    "bondem.validation": "the input checks and ``BondemInputError``, used everywhere",
    "bondem.parallel": "the threading layer, configured before numba loads anything",
    "bondem.cli": "the ``bondem`` command, over scenarios and campaigns",
    "bondem.health": "blow-up detection on any state, by the facade and the scenarios",
    "bondem.materials": "``Material``: host-side, shared by every contact law and dimension",
    "bondem.integrator": "the stable time step from stiffness and mass, host-side, shared",
    "bondem.walls": "the public walls and rigid bodies (``bondem.walls.Line``, ...)",
    "bondem.shapes": "the walls' gap kernels, shared by the step, energies and measures",
    "bondem.neighbors": "the 2D cell list shared by the engine and ``periodic_cell``",
    "bondem.trig": "the vectorised cos/sin of every particle, for the bond kernel",
    "bondem.kernel_cache": "numba's disk cache for every package's kernels (imports nothing)",
}
# shims: old import paths of moved modules (module -> where it moved). Each is only a
# docstring "Moved to ``bondem.X``; kept for old import paths." and imports from X.
SHIMS = {
    "bondem.cell": "bondem.periodic_cell.cell",
    "bondem.cell_control": "bondem.periodic_cell.control",
    "bondem.periodic": "bondem.periodic_cell.view",
    "bondem.neighbors_periodic": "bondem.periodic_cell.neighbors",
    "bondem.energy": "bondem.measure.energy",
    "bondem.interaction_forces": "bondem.measure.interaction_forces",
    "bondem.measure_particles": "bondem.measure.particles",
    "bondem.compaction": "bondem.generation.compaction",
}
# the modules that still import through a shim: the files being rewritten on the issue-28
# branch (engine/, bonds/, run_context, simulation), fixed after its merge. Remove a name
# once it imports from the new place; a module of bondem must not start using a shim.
SHIM_USERS: set[str] = set()  # no module of bondem imports an old path


def shim_target(path: Path) -> str | None:
    """The module a shim re-exports (from its docstring's first line), None if ``path`` is
    not a shim."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    first = doc.split("\n", 1)[0]
    if not first.startswith("Moved to ``"):
        return None
    return first[len("Moved to ``"):].split("``", 1)[0]


def test_only_the_facade_its_re_exports_and_cross_cutting_modules_stand_at_the_root():
    mods = modules()
    root = {name for name, path in mods.items()
            if name == PACKAGE or path.parent == SRC / PACKAGE and path.name != "__init__.py"}
    unexplained = sorted(root - set(ROOT_MODULES) - set(SHIMS))
    assert not unexplained, (
        "modules at the root of src/bondem/ without a reason (put them in the package of "
        "their concept, or add them to ROOT_MODULES with a one-line reason):\n  "
        + "\n  ".join(unexplained))
    gone = sorted((set(ROOT_MODULES) | set(SHIMS)) - root)
    assert not gone, f"listed at the root but not there (remove them from the lists): {gone}"
    assert all(reason.strip() for reason in ROOT_MODULES.values())


def test_every_shim_is_a_thin_re_export_of_where_its_module_moved():
    mods = modules()
    for name, target in SHIMS.items():
        path = mods[name]
        assert target in mods, f"{name}: moved to {target}, which does not exist"
        assert shim_target(path) == target, (
            f"{path.name}: its docstring must start 'Moved to ``{target}``; kept for old "
            "import paths.'")
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body[1:]:  # after the docstring: only imports from the target
            assert isinstance(node, ast.ImportFrom) and imports_of(name, mods) == (
                {target} | _with_packages(target, name, mods)), (
                f"{path.name}: a shim holds nothing but imports from {target}")
    # no other module of the package calls itself a shim
    others = [n for n, p in mods.items() if n not in SHIMS and shim_target(p)]
    assert not others, f"modules with a 'Moved to' docstring not listed in SHIMS: {others}"


def test_no_module_of_bondem_imports_a_shim():
    graph = import_graph()
    users = {name for name, deps in graph.items() if deps & set(SHIMS) and name not in SHIMS}
    assert users <= SHIM_USERS, (
        "modules importing an old path (import from where the module moved instead):\n  "
        + "\n  ".join(f"{u}: {sorted(graph[u] & set(SHIMS))}" for u in sorted(users - SHIM_USERS)))
    assert SHIM_USERS <= users, (f"no longer import a shim (remove them from SHIM_USERS): "
                                 f"{sorted(SHIM_USERS - users)}")


def test_old_import_paths_give_the_moved_objects():
    """The public import paths of before the move (README, examples, old scripts) still
    work, and give the very same objects (one class, one kernel: checkpoints and numba's
    cache see one)."""
    import importlib

    for old, new in SHIMS.items():
        a, b = importlib.import_module(old), importlib.import_module(new)
        public = [n for n in vars(b) if not n.startswith("_")
                  and getattr(vars(b)[n], "__module__", None) == new]
        assert public, new
        for n in public:
            assert getattr(a, n) is getattr(b, n), f"{old}.{n} is not {new}.{n}"
    import bondem
    from bondem import generation, measure
    from bondem.scenarios import bonded_pair

    assert bondem.Stress is importlib.import_module("bondem.cell_control").Stress
    for n in ("radii", "dense_rectangle", "compact", "carve_disk", "bond_packing"):
        assert callable(getattr(generation, n))
    for n in ("stress", "porosity", "coordination_number", "elastic_constants"):
        assert callable(getattr(measure, n))
    for n in ("envelope", "write_envelope", "run_envelope", "add_arguments", "cli_envelope"):
        assert callable(getattr(bonded_pair, n))


def test_the_api_reference_documents_each_name_once_where_it_now_lives(tmp_path):
    """The docs' generator skips the shims (their names are documented where they moved)
    and removes the pages autosummary wrote before a module moved (a page in no toctree
    fails the -W build)."""
    import sys

    sys.path.insert(0, str(SRC.parent / "docs" / "_ext"))
    import bondem_reference as REF

    assert REF.shim_modules() == sorted(SHIMS)
    for name in ("bondem.cell", "bondem.periodic_cell.cell", "bondem.gone", "bondem"):
        (tmp_path / f"{name}.rst").write_text("")
    assert [p.name for p in REF.stale_api_pages(tmp_path)] == ["bondem.cell.rst",
                                                              "bondem.gone.rst"]
    template = SRC.parent / "docs" / "_templates" / "autosummary" / "module.rst"
    assert "not in shims" in template.read_text()


def test_every_folder_of_the_package_is_a_package():
    """A folder of modules without ``__init__.py`` imports as a namespace package, but
    setuptools' ``find`` leaves it out of the wheel and the API reference skips it."""
    folders = {p.parent for p in (SRC / PACKAGE).rglob("*.py")}
    missing = sorted(str(f.relative_to(SRC)) for f in folders if not (f / "__init__.py").exists())
    assert not missing, f"folders without __init__.py: {missing}"
