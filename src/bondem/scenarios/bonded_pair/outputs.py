"""The written outputs of the bonded-pair envelope (``bonded_pair``): ``write_envelope`` runs
``envelope`` and writes envelope.csv, curves.csv, the two figures and envelope.json."""

from __future__ import annotations

import json
from pathlib import Path as _FsPath

from ...bonds import BondModel
from ...io import atomic_write, json_safe, write_json
from .. import columns
from .driver import envelope
from .figures import plot_curves, plot_envelope
from .results import CURVE_FIELDS


# ---------------------------------------------------------------------- outputs
def _csv_bytes(rows: list[dict]) -> bytes:
    """The rows under headers with units (``columns.ENVELOPE``: ``fn_N``, ``M_Nm``...)."""
    return columns.csv_bytes(columns.envelope_columns(rows[0]),
                             ([r[k] for k in rows[0]] for r in rows))


def write_envelope(out_dir, model: BondModel, *, meta: dict | None = None, **kwargs) -> dict:
    """Run ``envelope(model, **kwargs)`` and write into ``out_dir``: envelope.csv (one row per
    path: direction, failure point, κ terms, mode, analytic predictions and relative errors),
    curves.csv (every record of every path), both with units in their headers and
    described column by column in columns.json (``columns``), envelope.png, curves.png (PDF
    beside each) and envelope.json (the returned summary, plus the entries of ``meta``).
    All files are written atomically."""
    out = _FsPath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = envelope(model, **kwargs)
    table = res.table()
    atomic_write(out / "envelope.csv", _csv_bytes(table))
    rows = curve_rows(res.paths, CURVE_FIELDS)
    atomic_write(out / "curves.csv", _csv_bytes(rows))
    write_json(out / "columns.json", columns.package(
        [columns.resource("envelope", columns.envelope_columns(table[0])),
         columns.resource("curves", columns.envelope_columns(rows[0]))]))
    plot_envelope(res, res.criterion, out / "envelope.png")
    plot_curves(res, out / "curves.png")
    summary = res.summary()
    summary["files"] = ["envelope.csv", "curves.csv", "columns.json", "envelope.png",
                        "envelope.pdf", "curves.png", "curves.pdf", "envelope.json"]
    summary["out_dir"] = str(out)
    summary.update(json_safe(meta or {}))
    atomic_write(out / "envelope.json", json.dumps(summary, indent=2, allow_nan=False).encode())
    return summary


def curve_rows(paths, fields) -> list[dict]:
    """Every record of every path as the rows of curves.csv ("path" then ``fields``; step
    and intact as integers), 2D and 3D alike."""
    rows = []
    for p in paths:
        c = p.curves
        for k in range(c["step"].shape[0]):
            row = {"path": p.name}
            for name in fields:
                v = c[name][k]
                row[name] = int(v) if name in ("step", "intact") else float(v)
            rows.append(row)
    return rows

