"""The written outputs of the bonded-pair envelope (``bonded_pair``): ``write_envelope`` runs
``envelope`` and writes envelope.csv, curves.csv, the two figures and envelope.json."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path as _FsPath

import numpy as np

from ..bonds import BondModel
from ..io import atomic_write, json_safe
from .bonded_pair_driver import envelope
from .bonded_pair_figures import plot_curves, plot_envelope
from .bonded_pair_results import CURVE_FIELDS


# ---------------------------------------------------------------------- outputs
def _csv_bytes(rows: list[dict]) -> bytes:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (repr(float(v)) if isinstance(v, float | np.floating) else v)
                    for k, v in r.items()})
    return buf.getvalue().encode()


def write_envelope(out_dir, model: BondModel, *, meta: dict | None = None, **kwargs) -> dict:
    """Run ``envelope(model, **kwargs)`` and write into ``out_dir``: envelope.csv (one row per
    path: direction, failure point, κ terms, mode, analytic predictions and relative errors),
    curves.csv (every record of every path), envelope.png, curves.png and envelope.json (the
    returned summary, plus the entries of ``meta``). All files are written atomically."""
    out = _FsPath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = envelope(model, **kwargs)
    atomic_write(out / "envelope.csv", _csv_bytes(res.table()))
    rows = []
    for p in res.paths:
        c = p.curves
        for k in range(c["step"].shape[0]):
            row = {"path": p.name}
            for name in CURVE_FIELDS:
                v = c[name][k]
                row[name] = int(v) if name in ("step", "intact") else float(v)
            rows.append(row)
    atomic_write(out / "curves.csv", _csv_bytes(rows))
    plot_envelope(res, res.criterion, out / "envelope.png")
    plot_curves(res, out / "curves.png")
    summary = res.summary()
    summary["files"] = ["envelope.csv", "curves.csv", "envelope.png", "curves.png",
                        "envelope.json"]
    summary["out_dir"] = str(out)
    summary.update(json_safe(meta or {}))
    atomic_write(out / "envelope.json", json.dumps(summary, indent=2, allow_nan=False).encode())
    return summary

