"""The documentation (issue 30): every snippet runs, the generated reference holds every
scenario key, CLI option and output column, the site builds offline without a warning,
and the public API's docstrings are complete (a docstring for every name of a public
``__all__``, a unit in brackets for every numpydoc parameter)."""

from __future__ import annotations

import argparse
import importlib
import inspect
import os
import pkgutil
import re
import shlex
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import bondem

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)

sybil = pytest.importorskip("sybil", reason="the docs extra: pip install -e '.[docs]'")
from sybil import Sybil  # noqa: E402
from sybil.parsers.myst import PythonCodeBlockParser, SkipParser  # noqa: E402
from sybil.parsers.myst.codeblock import CodeBlockParser  # noqa: E402

# shell commands cheap enough to run from the pages (the others are full-size runs)
CHEAP = re.compile(r"^bondem (keys\b|check .*--no-estimate|--version$|info\b)")


def _shell(example) -> None:
    """Run a shell block's cheap ``bondem`` lines in-process; they must exit 0."""
    from bondem.cli import main

    for line in example.parsed.splitlines():
        line = line.split("  #")[0].strip()
        if CHEAP.match(line):
            try:
                rc = main(shlex.split(line)[1:])
            except SystemExit as e:  # --version: argparse exits
                rc = e.code
            assert rc in (0, None), f"{line!r} exited {rc}"


SYBIL = Sybil(parsers=[PythonCodeBlockParser(), SkipParser(),
                       CodeBlockParser(language="bash", evaluator=_shell)])


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    """A scratch folder holding ``examples`` (a link), as the pages' working directory."""
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    import matplotlib

    matplotlib.use("Agg")
    return tmp_path


@pytest.mark.parametrize("page", [*PAGES, ROOT / "README.md"],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_snippet_of_the_page_runs(page, scratch):
    """Each page's code blocks, in order, in one namespace (a page is one script); a
    doctest block's output is checked; a block after ``% skip: next "why"`` is skipped."""
    doc = SYBIL.parse(page)
    ran, skipped = 0, []
    for example in doc:
        try:
            example.evaluate()
        except pytest.skip.Exception:
            raise
        except Exception as e:  # sybil's SkipTest for a skipped block: note it, go on
            if type(e).__name__ == "SkipTest":
                skipped.append(str(e))
                continue
            raise
        ran += 1
    assert all(skipped), f"{page}: a skipped block must say why"
    # every Python block of the page was found (and run or skipped with its reason)
    assert ran + len(skipped) >= page.read_text().count("```python"), (ran, skipped)


def test_skipped_blocks_say_why_and_are_few():
    """Every skip names its reason; the pages stay mostly executed."""
    skips = []
    for page in PAGES:
        for m in re.finditer(r"^% skip: (.*)$", page.read_text(), re.M):
            skips.append((page.name, m.group(1)))
    for where, how in skips:
        assert re.match(r'next "[^"]{15,}"$', how), (where, how)
    assert len(skips) <= 6, skips


# ---------------------------------------------------------------- the generated reference
sys.path.insert(0, str(DOCS / "_ext"))
import bondem_reference as REF  # noqa: E402


def test_the_scenario_key_page_lists_every_key_of_the_schema():
    from bondem.scenarios import keys

    page = REF.scenario_keys()
    for r in keys.rows():
        assert f"``{r['key']}``" in page, r["key"]
    for t in keys.tables():
        assert f"[{t}]\n" in page, t
    # a unit comes from the description's bracket
    assert "``sample.width``" in page and "\n     - m\n" in page


def test_the_column_page_lists_every_output_column():
    from bondem.scenarios import columns as C

    page = REF.columns()
    for c in [*C.HISTORY.values(), *C.BREAKS, *C.ENVELOPE.values(), *C.RESULTS.values()]:
        assert f"``{c.header}``" in page, c.header


def test_the_exit_code_page_holds_the_constants():
    from bondem import cli
    from bondem.campaign import cli as ccli

    page = REF.exit_codes()
    for code in (cli.EXIT_INPUT, cli.EXIT_BLOWUP, cli.EXIT_IO, ccli.EXIT_INCOMPLETE):
        assert f"* - {code}\n" in page


def test_plain_text_docstrings_become_valid_markup():
    lines = ["|x − xc| ≤ D/6 and ``a | b``", "R* and (n, *tail)", "* a bullet, f_t*",
             "**bold** *emphasis*", "see WC_* here"]
    REF.plain_text_markup(lines)
    assert lines == ["\\|x − xc\\| ≤ D/6 and ``a | b``", "R\\* and (n, \\*tail)",
                     "* a bullet, f_t\\*", "**bold** *emphasis*", "see WC\\_\\* here"]


def _cli_options(parser: argparse.ArgumentParser, prefix: str = "bondem"):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prefix} {name}", None
                yield from _cli_options(sub, f"{prefix} {name}")
        elif action.option_strings:
            yield prefix, max(action.option_strings, key=len)


@pytest.mark.skipif(os.environ.get("BONDEM_SKIP_DOCS_BUILD") == "1",
                    reason="BONDEM_SKIP_DOCS_BUILD=1")
def test_the_site_builds_offline_without_a_warning_and_holds_the_reference(tmp_path):
    """``sphinx -W --keep-going`` (nitpicky) into a scratch folder: no warning, no network
    (no intersphinx; MathJax shipped), and the pages a newcomer looks things up in hold
    every scenario key, CLI command and option, and output column."""
    pytest.importorskip("sphinx")
    out = tmp_path / "html"
    env = {**os.environ, "no_proxy": "*", "http_proxy": "http://127.0.0.1:9",
           "https_proxy": "http://127.0.0.1:9"}   # any network access would fail
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                        "html", "-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-6000:]
    import html

    def page(name: str) -> str:
        return html.unescape(re.sub(r"<[^>]+>", "", (out / name).read_text()))

    from bondem.cli import _parser
    from bondem.scenarios import columns as C
    from bondem.scenarios import keys

    text = page("reference/generated/scenario_keys.html")
    assert all(r["key"] in text for r in keys.rows())
    cli = page("reference/cli.html")
    for command, option in _cli_options(_parser()):
        assert (option or command.split()[-1]) in cli, (command, option)
    cols = page("reference/generated/columns.html")
    assert all(c.header in cols for c in C.RESULTS.values())
    api = (out / "reference" / "api").glob("*.html")
    assert {p.stem for p in api} >= {"bondem", "bondem.simulation", "bondem.scenarios.schema"}
    assert (out / "_static" / "mathjax").is_dir()   # math without a network
    theory = (out / "theory" / "index.html").read_text()
    scripts = re.findall(r'<script[^>]*src="([^"]+)"', theory)
    assert any("mathjax" in s for s in scripts), scripts
    assert not [s for s in scripts if s.startswith(("http:", "https:", "//"))], scripts


# ---------------------------------------------------------------- docstrings
# types whose parameters have no unit to state (a shape may come first: "(k, 2) array_like
# of int", particle ids)
UNITLESS = re.compile(
    r"^\s*(\([^)]*\)\s*)?"
    r"(optional|bool|str|int|path|callable|none|dict|mapping|simulation|generator"
    r"|(array_like|ndarray|sequence) of int"
    r"|numpy\.random|np\.random|\w*model|material|contact|criterion|wall|list of (str|int)"
    r"|sequence of (str|int)|iterable of (str|int)|argparse|scenario|options|packing|outcome"
    r"|campaign|case)\b", re.I)
UNIT = re.compile(r"\[[^\]]+\]")
# pending: issue 28 branch (the bond kernels' modules are being rewritten there; their
# docstrings are fixed with that branch). Empty today: add a "module.name" only with a
# reason, and remove it when fixed.
PENDING: set[str] = set()
# classes whose public methods and properties are checked too (those of their bases in
# bondem included: the mixins' ``set_cell``, ``cell``), as the user's API
WITH_METHODS = ("bondem.simulation.Simulation", "bondem.spheres.simulation.Simulation")


def _public_modules():
    names = ["bondem"] + [m.name for m in pkgutil.walk_packages(bondem.__path__, "bondem.")]
    for name in names:
        if any(part.startswith("_") for part in name.split(".")):
            continue
        yield importlib.import_module(name)


def _docstring_problems() -> list[str]:
    from numpydoc.docscrape import ClassDoc, FunctionDoc

    problems = []
    for mod in _public_modules():
        for name in getattr(mod, "__all__", []):
            where = f"{mod.__name__}.{name}"
            if where in PENDING:
                continue
            obj = getattr(mod, name)
            if not (inspect.isclass(obj) or inspect.isroutine(obj) or inspect.ismodule(obj)):
                continue   # a constant: documented by its module (it has no __doc__ of its own)
            own = obj.__dict__.get("__doc__") if inspect.isclass(obj) else obj.__doc__
            if not (own and own.strip()):
                problems.append(f"{where}: no docstring")
                continue
            if inspect.ismodule(obj):
                continue
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                doc = ClassDoc(obj) if inspect.isclass(obj) else FunctionDoc(obj)
            problems += _parameter_problems(where, doc)
            if inspect.isclass(obj) and where in WITH_METHODS:
                problems += _method_problems(where, obj)
    return problems


def _parameter_problems(where: str, doc) -> list[str]:
    problems = []
    for p in [*doc["Parameters"], *doc["Other Parameters"]]:
        text = f"{p.type} {' '.join(p.desc)}"
        if not (UNIT.search(text) or UNITLESS.match(p.type or "")):
            problems.append(f"{where}: parameter {p.name!r} ({p.type}) states no "
                            "unit in brackets ([m], [Pa], [-])")
    return problems


def _method_problems(where: str, cls: type) -> list[str]:
    """The public methods and properties of ``cls`` and of its bases defined in bondem: a
    docstring each, and a unit for each numpydoc parameter of a method."""
    from numpydoc.docscrape import FunctionDoc

    problems, seen = [], set()
    for base in cls.__mro__:
        if not base.__module__.startswith("bondem"):
            continue
        for name, member in vars(base).items():
            if name.startswith("_") or name in seen:
                continue
            seen.add(name)
            func = member.fget if isinstance(member, property) else (
                member.__func__ if isinstance(member, staticmethod | classmethod) else member)
            if not inspect.isfunction(func):
                continue   # a class attribute: documented by the class
            if not (func.__doc__ and func.__doc__.strip()):
                problems.append(f"{where}.{name}: no docstring")
                continue
            if isinstance(member, property):
                continue   # no parameters: its unit is in its one-line summary
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                doc = FunctionDoc(func)
            problems += _parameter_problems(f"{where}.{name}", doc)
    return problems


def test_public_names_have_docstrings_with_units():
    problems = _docstring_problems()
    assert not problems, "\n".join(problems)


def test_the_docstring_check_fails_on_a_missing_docstring_or_unit(monkeypatch):
    import types

    fake = types.ModuleType("bondem.fake_module")

    def undocumented(x):
        return x

    def no_unit(length):
        """Something.

        Parameters
        ----------
        length : float
            The length.
        """

    def with_unit(length, flag):
        """Something.

        Parameters
        ----------
        length : float
            The length [m].
        flag : bool
            A switch.
        """

    class Facade:
        """A class whose methods are checked."""

        def method(self, ids, length):
            """Something.

            Parameters
            ----------
            ids : (k, 2) array_like of int
                Particle ids.
            length : float
                The length.
            """

        @property
        def size(self):
            return 1

        def _private(self):
            return 0

    Facade.__module__ = fake.__name__
    fake.undocumented, fake.no_unit, fake.with_unit = undocumented, no_unit, with_unit
    fake.Facade = Facade
    fake.__all__ = ["undocumented", "no_unit", "with_unit", "Facade"]
    monkeypatch.setattr(sys.modules[__name__], "_public_modules", lambda: [fake])
    monkeypatch.setattr(sys.modules[__name__], "WITH_METHODS", ("bondem.fake_module.Facade",))
    problems = _docstring_problems()
    assert problems == ["bondem.fake_module.undocumented: no docstring",
                        "bondem.fake_module.no_unit: parameter 'length' (float) states no "
                        "unit in brackets ([m], [Pa], [-])",
                        "bondem.fake_module.Facade.method: parameter 'length' (float) states "
                        "no unit in brackets ([m], [Pa], [-])",
                        "bondem.fake_module.Facade.size: no docstring"]


def test_the_method_check_covers_the_simulation_s_api():
    """Every public method and property of ``Simulation`` is looked at (its own and the
    mixins'), so a new one without a docstring or a unit fails the check."""
    from bondem import Simulation

    names = {n for c in Simulation.__mro__ if c.__module__.startswith("bondem")
             for n in vars(c) if not n.startswith("_")}
    assert {"add_particles", "run", "bond", "energy", "skin", "set_cell", "cell"} <= names
    assert _method_problems("Simulation", Simulation) == []
