"""The figures of a sweep: each varied key against the test's main result, with the spread
over seeds, drawn from the results table (``campaign.table``) at the end of ``bondem
sweep`` (``run.sweep``), and the drawing that ``bondem plot`` (``campaign.plot``) shares.

``sweep_KEY.png`` (and ``.pdf``; ``sweep_KEY_TEST.png`` when the campaign holds several
tests) in the campaign's folder, for each varied key that takes more than one value among
the finished cases: x the key's value (its unit from the schema; a log scale when the values
are positive and span more than 2 decades; a key whose values are not numbers — a law, a
list — one point per category on a categorical axis), y the test's main result (``MAIN``:
peak σ1 for uniaxial, peak q for biaxial and periodic biaxial, σ_t for Brazilian, τ_p for
simple shear, H for indentation, the tensile strength for tension; stresses in kPa, MPa...):
each case a point, and at each value the mean over the cases (seeds) with ± one standard
deviation as bars (n ≥ 2; the sample standard deviation); a case that failed its
quasi-static verdict (``quasi_static_pass`` false) is marked with a red cross. When other
keys vary too, one series per combination of their values (up to ``MAX_SERIES``; more:
pooled, and the title says so). Every axis label carries its unit in brackets ([-]: dimensionless).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io import write_png  # noqa: E402
from ..scenarios.report import si_axis  # noqa: E402
from . import table as T  # noqa: E402

# each test's main result: (column of the table, its name on an axis)
MAIN = {
    "uniaxial": ("peak_stress_Pa", "peak axial stress σ1"),
    "biaxial": ("peak_deviator_Pa", "peak deviator q"),
    "periodic_biaxial": ("peak_deviator_Pa", "peak deviator q"),
    "brazilian": ("splitting_tensile_strength_Pa", "splitting tensile strength σ_t"),
    "simple_shear": ("peak_shear_strength_Pa", "peak shear strength τ_p"),
    "indentation": ("hardness_Pa", "hardness H"),
    "tension": ("tensile_strength_Pa", "tensile strength σ_t"),
}
MAX_SERIES = 8  # more combinations of the other varied keys than this: pooled
LOG_DECADES = 2.0  # positive values spanning more decades than this: a log axis
# the columns that are the keys of cases rather than results (never on a sweep's x)
NOT_VARIED = ("seed", "replica", "test")


def column_unit(name: str) -> str | None:
    """The unit of a table column (``scenarios.columns.RESULTS``; a varied key: the
    schema's), None where none is known."""
    c = T.COLUMNS_TABLE.get(name)
    return c.unit if c is not None else T.key_unit(name)


def numeric(values: Sequence) -> bool:
    """True when every value that is not None is a number (not a boolean)."""
    vals = [v for v in values if v is not None]
    return bool(vals) and all(isinstance(v, int | float) and not isinstance(v, bool)
                              for v in vals)


def text(v: Any) -> str:
    """A value as a category's label (lists and tables as JSON)."""
    return json.dumps(v) if isinstance(v, list | dict) else str(v)


def set_axis(ax, which: str, name: str, values: Sequence, title: str | None = None):
    """Label the ``which`` ("x" or "y") axis of ``ax`` for column ``name`` holding
    ``values`` and return the positions to plot them at (numbers: the values, stresses in
    Pa with SI-prefixed ticks; else: categories, in order of first appearance). The label:
    ``title`` (default the column's name without its unit suffix) with its unit in
    brackets; a log scale for positive numbers over more than ``LOG_DECADES`` decades."""
    axis = ax.xaxis if which == "x" else ax.yaxis
    unit = column_unit(name)
    base = title or _bare(name)
    if not numeric(values):
        cats = list(dict.fromkeys(text(v) for v in values if v is not None))
        pos = [np.nan if v is None else float(cats.index(text(v))) for v in values]
        getattr(ax, f"set_{which}ticks")(range(len(cats)), cats,
                                         rotation=30 if which == "x" and len(cats) > 3 else 0)
        getattr(ax, f"set_{which}lim")(-0.5, len(cats) - 0.5)
        getattr(ax, f"set_{which}label")(base)
        return np.array(pos, float)
    pos = np.array([np.nan if v is None else float(v) for v in values])
    good = pos[np.isfinite(pos)]
    if unit == "Pa":
        shown = si_axis(axis, good)
    else:
        shown = "-" if unit in (None, "1") else unit
    if good.size and good.min() > 0 and math.log10(good.max() / good.min()) > LOG_DECADES:
        getattr(ax, f"set_{which}scale")("log")
    getattr(ax, f"set_{which}label")(f"{base} [{shown}]")
    return pos


def _bare(name: str) -> str:
    c = T.COLUMNS_TABLE.get(name)
    return c.name.replace("_", " ") if c is not None else name


def draw(ax, x: np.ndarray, y: np.ndarray, series: list[str], categorical: bool) -> None:
    """Each (x, y) a point; per series and x value, the mean with ± one standard deviation
    (n ≥ 2) and, on a numeric x, a line through the means (in x order)."""
    names = list(dict.fromkeys(series))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    width = 0.25 if categorical and len(names) > 1 else 0.0
    for k, name in enumerate(names):
        colour = colours[k % len(colours)]
        pick = np.array([s == name for s in series]) & np.isfinite(x) & np.isfinite(y)
        shift = width * (k / max(len(names) - 1, 1) - 0.5) if width else 0.0
        xs, ys = x[pick] + shift, y[pick]
        label = name or None
        ax.plot(xs, ys, "o", ms=4, alpha=0.55, color=colour, mec="none",
                label=f"{label}: cases" if label else "cases")
        at = np.unique(xs)
        mean = np.array([ys[xs == v].mean() for v in at])
        std = np.array([ys[xs == v].std(ddof=1) if (xs == v).sum() > 1 else np.nan
                        for v in at])
        ax.errorbar(at, mean, yerr=np.where(np.isfinite(std), std, 0.0),
                    fmt="s" if categorical else "s-", ms=5,
                    capsize=3, lw=1.0, color=colour,
                    label=f"{label}: mean ± std" if label else "mean ± std over seeds")
    ax.grid(alpha=0.3)


def legend(ax) -> None:
    """The legend to the right of the axes, never over the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=7,
              frameon=False)


def sweep_figure(rows: list[dict], key: str, test: str, path: Path, others: list[str],
                 name: str = ""):
    """The figure of varied ``key`` against ``test``'s main result over ``rows`` (finished
    cases of that test), one series per combination of the ``others`` varied keys;
    written to ``path`` (PNG and PDF); returns the figure (closed)."""
    column, what = MAIN[test]
    series, pooled = _series(rows, others)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    xv = [r.get(key) for r in rows]
    x = set_axis(ax, "x", key, xv)
    y = set_axis(ax, "y", column, [r.get(column) for r in rows], title=what)
    draw(ax, x, y, series, not numeric(xv))
    bad = np.array([r.get("quasi_static_pass") is False for r in rows])
    if bad.any():  # flagged, not hidden: the verdict is in the table
        ax.plot(x[bad], y[bad], "x", color="tab:red", ms=7,
                label="not quasi-static (quasi_static_pass false)")
    legend(ax)
    seeds = len({r.get("seed") for r in rows})
    ax.set_title(f"{name + ': ' if name else ''}{test}, {len(rows)} cases, {seeds} seed(s)"
                 + (" (other varied keys pooled)" if pooled else ""), fontsize=9)
    write_png(path, fig, bbox_inches="tight")
    return fig


def _series(rows: list[dict], others: list[str]) -> tuple[list[str], bool]:
    """Each row's series label (the values of the other varied keys) and whether they were
    pooled (too many combinations)."""
    moving = [k for k in others if len({text(r.get(k)) for r in rows}) > 1]
    labels = [", ".join(f"{k}={text(r.get(k))}" for k in moving) for r in rows]
    if len(set(labels)) > MAX_SERIES:
        return [""] * len(rows), True
    return labels, False


def figures(table: list[dict], out: str | Path, varied: list[str], name: str = "",
            warn: Callable[[str], Any] = print) -> list[Path]:
    """Draw every sweep figure of ``table`` (the rows of ``table.rows``) into ``out``;
    ``varied``: the campaign's varied keys. Returns the paths written (PNG; a PDF beside
    each). A key or a test with nothing to draw is skipped (``warn`` says why once)."""
    out = Path(out)
    keys = [k for k in varied if k not in NOT_VARIED]
    done = [r for r in table if r.get("status") == "finished"]
    tests = [t for t in MAIN if any(r.get("test") == t for r in done)]
    made = []
    for test in tests:
        column = MAIN[test][0]
        rows = [r for r in done if r.get("test") == test and _finite(r.get(column))]
        if not rows:
            warn(f"sweep figure: no finished {test} case has its {column}")
            continue
        for key in keys:
            if len({text(r.get(key)) for r in rows}) < 2:
                continue
            stem = f"sweep_{file_part(key)}" + (f"_{test}" if len(tests) > 1 else "")
            path = out / f"{stem}.png"
            sweep_figure(rows, key, test, path, [k for k in keys if k != key], name)
            made.append(path)
    return made


def _finite(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def file_part(name: str) -> str:
    """``name`` as part of a file name (dots kept; anything else not a word character: _)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name).strip(".") or "key"
