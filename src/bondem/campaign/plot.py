"""``bondem plot DIR X Y [--by KEY] [--out FILE.png]``: any column of a campaign's results
table (``DIR/results.parquet``, ``campaign.table``) against any other.

Each case with both values is a point; where several cases share an x (seeds), their mean
with ± one standard deviation is drawn over them and a line joins the means
(``sweep_figures.draw``). ``--by KEY``: one series per value of column KEY. Numbers on a
numeric axis (stresses in kPa, MPa...; a log scale for positive values over more than 2
decades), anything else (a law, a status) on a categorical one; every label carries its
unit from ``columns.json``'s table (``scenarios.columns.RESULTS``, the schema for a varied
key). A column not in the table is refused (``BondemInputError``) with the closest names
(``difflib``) and the list of the table's columns. Written to ``DIR/plot_X_vs_Y.png`` and
``.pdf`` beside it, or to ``--out FILE.png`` (and ``FILE.pdf``).
"""

from __future__ import annotations

import argparse
import difflib
from pathlib import Path

from ..validation import BondemInputError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The arguments of ``bondem plot``."""
    p.add_argument("folder", type=Path, help="a campaign's output folder (bondem sweep "
                   "--out), holding results.parquet")
    p.add_argument("x", help="the column on the x axis (e.g. contact.rolling_stiffness)")
    p.add_argument("y", help="the column on the y axis (e.g. peak_stress_Pa)")
    p.add_argument("--by", default=None, metavar="KEY",
                   help="one series per value of this column (e.g. seed, test)")
    p.add_argument("--out", type=Path, default=None, metavar="FILE.png",
                   help="where to write the figure (a PDF beside it; default "
                        "DIR/plot_X_vs_Y.png)")


def load(folder: str | Path) -> tuple[list[dict], list[str]]:
    """The rows and the column names of the results table in ``folder``."""
    from . import table as T

    path = Path(folder) / T.PARQUET
    if not path.is_file():
        raise BondemInputError(f"{folder}: no {T.PARQUET} (not a campaign's output folder, "
                               "or no sweep has written its table yet: run bondem sweep "
                               f"CAMPAIGN.toml --out {folder})")
    import pyarrow.parquet as pq

    t = pq.read_table(path)
    return t.to_pylist(), list(t.column_names)


def check_column(name: str, columns: list[str], what: str) -> None:
    """Refuse a column ``name`` not among ``columns``, naming the closest ones."""
    if name in columns:
        return
    close = difflib.get_close_matches(name, columns, n=3, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    raise BondemInputError(f"{what}={name!r}: not a column of the results table{hint} "
                           f"(its columns: {', '.join(columns)})")


def plot(folder: str | Path, x: str, y: str, by: str | None = None,
         out: str | Path | None = None):
    """Draw column ``y`` against column ``x`` of the table in ``folder`` (module text);
    returns (the PNG's path, the figure, closed)."""
    import matplotlib.pyplot as plt

    from ..io import write_png
    from .sweep_figures import draw, file_part, legend, numeric, set_axis, text

    rows, columns = load(folder)
    for name, what in ((x, "x"), (y, "y"), *(((by, "--by"),) if by is not None else ())):
        check_column(name, columns, what)
    path = Path(out) if out is not None else \
        Path(folder) / f"plot_{file_part(x)}_vs_{file_part(y)}.png"
    if path.suffix.lower() != ".png":
        raise BondemInputError(f"--out={str(path)!r}: expected a .png file (a PDF is written "
                               "beside it)")
    keep = [r for r in rows if r.get(x) is not None and r.get(y) is not None]
    if not keep:
        raise BondemInputError(f"{folder}: no case has both {x} and {y} (finished cases "
                               "only have results)")
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    xs = set_axis(ax, "x", x, [r[x] for r in keep])
    ys = set_axis(ax, "y", y, [r[y] for r in keep])
    series = [f"{by}={text(r.get(by))}" if by is not None else "" for r in keep]
    draw(ax, xs, ys, series, not numeric([r[x] for r in keep]))
    legend(ax)
    ax.set_title(f"{Path(folder).name}: {y} against {x}, {len(keep)} cases", fontsize=9)
    write_png(path, fig, bbox_inches="tight")
    return path, fig


def cli_plot(a: argparse.Namespace) -> int:
    """Run ``bondem plot`` (``BondemInputError`` propagates: exit 2)."""
    path, _ = plot(a.folder, a.x, a.y, by=a.by, out=a.out)
    print(f"figure written to {path} (and {path.with_suffix('.pdf').name})")
    return 0
