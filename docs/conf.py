"""Sphinx configuration of bondem's documentation (``make docs``: docs/_build/html).

Offline by design: no intersphinx, MathJax from the ``sphinx-mathjax-offline`` package. The
reference is generated from the code at every build: the Python API by ``autosummary``
walking the ``bondem`` package (``:recursive:``), the scenario keys, the output columns and
the exit codes by ``_ext/bondem_reference.py`` (from ``bondem.scenarios.keys``,
``bondem.scenarios.columns`` and the CLI's constants), the command line by
``sphinx-argparse`` on ``bondem.cli._parser``.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent / "src"))

from bondem import __version__  # noqa: E402

project = "bondem"
author = "the bondem developers"
copyright = "the bondem developers, BSD-3-Clause"  # noqa: A001 - Sphinx's name
version = release = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx_copybutton",
    "sphinxarg.ext",
    "sphinx-mathjax-offline",  # MathJax shipped with the package: math without a network
    "bondem_reference",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "**/.ipynb_checkpoints"]
templates_path = ["_templates"]
root_doc = "index"

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = False   # a module's __all__, where it has one, is its list
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "none"   # the signature shows the hints; numpydoc's sections the meaning
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

nitpicky = True
# third-party and builtin types named in signatures and docstrings (no intersphinx: offline)
nitpick_ignore_regex = [
    (r"py:.*", r"(.*\.)?_[A-Za-z].*"),   # private bases shown by show-inheritance
    (r"py:.*", r"(numpy|np|pydantic|argparse|pathlib|collections|typing|os|dask|distributed"
               r"|matplotlib|meshio|concurrent|enum|dataclasses|types|abc)\..*"),
    (r"py:.*", r"(NDArray|ArrayLike|Path|BaseModel|Any|Callable|Iterable|Iterator|Mapping"
               r"|Sequence|Generator|Literal|Self|Enum|IntEnum|Exception|ValueError"
               r"|RuntimeError|OSError|TypeError|KeyError|object|float|int|str|bool|dict"
               r"|list|tuple|bytes|None|type|numba\..*)"),
]

html_theme = "pydata_sphinx_theme"
html_title = f"bondem {release}"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
html_context = {"default_mode": "light"}
copybutton_prompt_text = r"\$ |>>> "
copybutton_prompt_is_regexp = True
