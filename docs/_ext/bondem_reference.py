"""Reference pages generated from the code at every build, so that they cannot drift.

Writes ``reference/generated/*.rst`` (ignored by git) when the builder starts:

* ``scenario_keys.rst``: every key of every table of a scenario file, from
  ``bondem.scenarios.keys.rows()`` (which reads the pydantic schema, ``scenarios.schema``):
  type, default, range, unit (the bracket of its description) and meaning;
* ``columns.rst``: every column bondem writes in a CSV, from ``bondem.scenarios.columns``
  (``HISTORY`` with each test's own meaning ``LAB``, ``BREAKS``, ``ENVELOPE``, ``RESULTS``):
  header in the file, unit, type, sign convention and meaning;
* ``exit_codes.rst``: the exit-code constants of ``bondem.cli`` and
  ``bondem.campaign.cli`` with their values.

The API reference (``autosummary`` walking the package) skips the shims, the modules left at
an old import path when a module moved (issue 29: their docstring starts "Moved to
``bondem.X``"): each name is documented once, where it now lives. The template
(``_templates/autosummary/module.rst``) reads their names from ``shims``
(``autosummary_context``); when a page of ``reference/api/`` is of a module that no longer
exists or became a shim, the folder is emptied before autosummary writes it (a stale page
would be a document in no toctree, and would list the old modules).
"""

from __future__ import annotations

import re
from pathlib import Path

_UNIT = re.compile(r"\[([^\]]+)\]")


def esc(text: object) -> str:
    """``text`` as reStructuredText with its markup characters taken literally."""
    return re.sub(r"([\\*`|_<>])", r"\\\1", str(text))


def lit(text: object) -> str:
    """``text`` as an inline literal (empty stays empty)."""
    s = str(text)
    return f"``{s}``" if s else ""


def list_table(header: list[str], rows: list[list[str]], widths: str | None = None) -> str:
    """A ``list-table`` directive (its cells already reStructuredText)."""
    out = [".. list-table::", "   :header-rows: 1"]
    if widths:
        out.append(f"   :widths: {widths}")
    out.append("")
    for row in [header, *rows]:
        first = True
        for cell in row:
            out.append(f"   {'* -' if first else '  -'} {cell if cell else ' '}")
            first = False
    return "\n".join(out) + "\n"


def title(text: str, char: str) -> str:
    """A section title underlined with ``char``."""
    return f"{text}\n{char * len(text)}\n"


def scenario_keys() -> str:
    """The page of every scenario key, one table per section."""
    from bondem.scenarios import keys

    rows = keys.rows()
    tables = keys.tables()
    out = [title("Scenario keys", "="), "",
           "Every key a scenario file (TOML) accepts, generated from the schema "
           "(``bondem.scenarios.schema``) at each build: the same list ``bondem keys "
           "[SECTION]`` prints. The unit is the bracket of the key's description; "
           "``(required)`` has no default. Override any key on the command line with "
           "``--set section.key=value`` (the value read as TOML).", "",
           f"{len(rows)} keys in {len(tables) + 1} tables.", ""]

    def section_of(key: str) -> str:
        inside = [t for t in tables if key.startswith(f"{t}.")]
        return max(inside, key=len) if inside else "top"

    groups: dict[str, list[dict]] = {"top": []}
    for t in tables:
        groups[t] = []
    for r in rows:
        groups[section_of(r["key"])].append(r)
    for name, group in groups.items():
        if not group:
            continue
        out.append(title("Top-level keys" if name == "top" else f"[{name}]", "-"))
        out.append("")
        body = []
        for r in group:
            desc = r["description"]
            m = _UNIT.search(desc)
            unit = m.group(1) if m else ""
            body.append([lit(r["key"]), lit(r["type"]), lit(repr(r["default"])),
                         lit(r["range"]), esc(unit), esc(desc)])
        out.append(list_table(["key", "type", "default", "range", "unit", "meaning"], body,
                              "18 14 12 8 6 42"))
    return "\n".join(out)


def _columns_table(cols) -> str:
    body = [[lit(c.header), esc(c.unit), c.type, esc(c.sign or ""), esc(c.description)]
            for c in cols]
    return list_table(["column", "unit", "type", "sign", "meaning"], body, "20 6 8 16 50")


def columns() -> str:
    """The page of every output column, one table per file."""
    from bondem.scenarios import columns as C

    out = [title("Output columns", "="), "",
           "Every column bondem writes in a CSV, generated from "
           "``bondem.scenarios.columns`` at each build. A column's header carries its SI "
           "unit as a suffix (``axial_stress_Pa``); dimensionless columns (unit 1) keep "
           "their name. Each run folder's ``columns.json`` holds the same description for "
           "the columns that run wrote (a Frictionless tabular data package).", "",
           title("history.csv", "-"), "",
           "One row every ``output.every`` steps (plus the last step). A test writes the "
           "columns it measures.", "", _columns_table(C.HISTORY.values()), "",
           title("Test-specific meaning of the axial columns", "~"), "",
           "In these tests the columns below replace the common meaning above:", ""]
    body = []
    for test, cols in C.LAB.items():
        for name, (desc, sign) in cols.items():
            body.append([lit(test), lit(C.HISTORY[name].header), esc(sign or ""), esc(desc)])
    out += [list_table(["test", "column", "sign", "meaning"], body, "15 20 20 45"), "",
            title("breaks.csv", "-"), "", "One row per bond failure.", "",
            _columns_table(C.BREAKS), "",
            title("envelope.csv and curves.csv", "-"), "",
            "The bonded-pair envelope (``bondem envelope``): ``envelope.csv`` one row per "
            "displacement path, ``curves.csv`` every record along the paths.", "",
            _columns_table(C.ENVELOPE.values()), "",
            title("A campaign's results.csv", "-"), "",
            "``DIR/results.parquet`` and ``results.csv`` of ``bondem sweep``, ``strength`` "
            "and ``calibrate``: one row per case. The varied keys are columns too (their "
            "unit from the schema). New columns are only ever appended.", "",
            _columns_table(C.RESULTS.values())]
    return "\n".join(out)


def exit_codes() -> str:
    """The page of the exit codes, from the constants the commands return."""
    from bondem import cli
    from bondem.campaign import cli as ccli

    rows = [["0", "", "done (a campaign: every case finished)"],
            [str(cli.EXIT_INPUT), "``bondem.cli.EXIT_INPUT``",
             "bad input: the message names the key, its value and what is allowed; an "
             "``--out`` that holds an earlier run without ``--force``, cannot be created "
             "or written, or that another bondem process is running in; nothing is run"],
            [str(cli.EXIT_BLOWUP), "``bondem.cli.EXIT_BLOWUP``",
             "the run blew up (``BlowUpError``): the last good checkpoint and the outputs "
             "so far are kept, ``summary.json`` says ``\"status\": \"blown_up\"``"],
            [str(ccli.EXIT_INCOMPLETE), "``bondem.campaign.cli.EXIT_INCOMPLETE``",
             "a campaign ran but some cases did not finish (failed, blown up, interrupted "
             "by an I/O fault, locked by another process): the results table says which "
             "and why"],
            [str(cli.EXIT_IO), "``bondem.cli.EXIT_IO``, ``bondem.campaign.cli.EXIT_WRITE``",
             "an I/O error (disk full, read-only folder): the files written so far, each "
             "written atomically, and the last good checkpoint are kept"],
            ["128 + signal", "",
             "interrupted by SIGINT/SIGTERM (130, 143): a checkpoint is written, "
             "``bondem resume DIR`` (a campaign: the same command again) continues"]]
    assert ccli.EXIT_WRITE == cli.EXIT_IO, "the table merges EXIT_IO and EXIT_WRITE"
    return "\n".join([
        title("Exit codes", "="), "",
        "Every ``bondem`` command returns one of these codes (the values are read from the "
        "constants the commands return, at each build).", "",
        list_table(["code", "constant", "meaning"], rows, "12 30 58"), "",
        title("bondem run, resume, demo, check", "-"), "",
        ".. automodule:: bondem.cli", "   :no-members:", "   :no-index:", "",
        title("bondem sweep, strength, calibrate", "-"), "",
        ".. automodule:: bondem.campaign.cli", "   :no-members:", "   :no-index:", ""])


PAGES = {"scenario_keys.rst": scenario_keys, "columns.rst": columns,
         "exit_codes.rst": exit_codes}


def write_pages(folder: Path) -> list[Path]:
    """Write every generated page into ``folder`` (only those whose text changed, so that
    an incremental build stays incremental); return their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in PAGES.items():
        path = folder / name
        # the wide tables take the page's full width (no "on this page" column)
        text = ":html_theme.sidebar_secondary.remove: true\n\n" + make()
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        paths.append(path)
    return paths


_BULLET = re.compile(r"^(\s*)\* ")
_LITERAL = re.compile(r"(``.+?``)")
_EMPHASIS = re.compile(r"(\*\*[^\s*].*?(?<=\S)\*\*|(?<![\w*])\*[^\s*][^*]*?(?<=\S)\*(?![\w*]))")
_TABLE_LINE = re.compile(r"^\s*\+[-=]")


def plain_text_markup(lines: list[str]) -> None:
    """Make bondem's plain-text docstrings valid reStructuredText, in place.

    The docstrings write absolute values and norms as ``|x − xc|`` and starred names as
    ``R*`` or ``f_t*``: in reStructuredText the first is a substitution, the second the
    start of an emphasis; ``WC_*`` a reference. Outside inline literals, every ``|`` (but
    in a grid table's border), every underscore ending a word and every ``*`` that does
    not open or close an emphasis (a bullet's star excepted) are escaped, so the text
    reads as written."""
    for k, line in enumerate(lines):
        bullet = _BULLET.match(line)
        head, body = (line[:bullet.end()], line[bullet.end():]) if bullet else ("", line)
        parts = _LITERAL.split(body)  # odd indices: ``literals``, left as they are
        for i in range(0, len(parts), 2):
            if not _TABLE_LINE.match(line):
                parts[i] = parts[i].replace("|", "\\|")
            parts[i] = re.sub(r"(?<=\w)_(?!\w)", r"\\_", parts[i])  # WC_*: no reference
            pieces = _EMPHASIS.split(parts[i])  # odd: *emphasis* and **strong**, kept
            for j in range(0, len(pieces), 2):
                pieces[j] = pieces[j].replace("*", "\\*")
            parts[i] = "".join(pieces)
        lines[k] = head + "".join(parts)


SRC = Path(__file__).resolve().parents[2] / "src"


def modules(src: Path = SRC) -> dict[str, Path]:
    """Dotted name of every module of ``bondem`` -> its file (a package: its __init__)."""
    out = {}
    for path in sorted((src / "bondem").rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def shim_modules(src: Path = SRC) -> list[str]:
    """The modules that only keep an old import path (docstring "Moved to ``bondem.X``";
    kept for old import paths), read with ``ast`` (nothing is imported)."""
    import ast

    out = []
    for name, path in modules(src).items():
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        if doc.startswith("Moved to ``bondem."):
            out.append(name)
    return sorted(out)


def stale_api_pages(folder: Path, src: Path = SRC) -> list[Path]:
    """The pages of ``folder`` (``reference/api``) that autosummary wrote for a module that
    is gone or is now a shim."""
    keep = set(modules(src)) - set(shim_modules(src))
    return sorted(p for p in folder.glob("bondem*.rst") if p.stem not in keep)


def _remove_stale_api_pages(app) -> None:
    # autosummary generates every entry it finds in any page, the old pages too (the old
    # bondem.rst lists the moved modules): once one page is stale, all are written afresh
    folder = Path(app.srcdir) / "reference" / "api"
    if stale_api_pages(folder):
        for page in folder.glob("bondem*.rst"):
            page.unlink()


def _shims_to_templates(app, config) -> None:
    config.autosummary_context = {**config.autosummary_context, "shims": shim_modules()}


def _process_docstring(app, what, name, obj, options, lines) -> None:
    plain_text_markup(lines)


def _generate(app) -> None:
    write_pages(Path(app.srcdir) / "reference" / "generated")


def setup(app):
    """Sphinx entry point: generate the pages when the builder starts."""
    app.connect("config-inited", _shims_to_templates)
    # before autosummary (priority 500) writes the API pages
    app.connect("builder-inited", _remove_stale_api_pages, priority=400)
    app.connect("builder-inited", _generate)
    app.connect("autodoc-process-docstring", _process_docstring, priority=400)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "version": "1"}
