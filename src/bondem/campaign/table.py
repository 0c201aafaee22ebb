"""The results table of a campaign: one row per case, rebuilt from the case folders.

``results.parquet`` (pyarrow) and ``results.csv`` in the campaign's output folder, both
written atomically and rebuilt from every case's ``case.json`` and ``summary.json``, so a
campaign killed at any moment loses no finished case: the next run (or ``rebuild``) writes
the table again. Columns, in order:

* ``case`` (the case's index in the campaign), ``key`` (SHA-256 of its resolved scenario,
  ``bondem.campaign.spec``), ``folder`` (relative to the output folder);
* the varied keys (dotted names, e.g. ``bond.fn_c``: the resolved values), ``seed`` and
  ``replica`` (None without ``[replicas]``);
* ``status`` (``finished``, ``failed``, ``blown_up``, ``interrupted`` — an I/O fault: the
  next sweep resumes it —, ``running`` — killed or still running — or ``pending``: not
  started, or its ``case.json`` / ``summary.json`` were refused: the message says which and
  why, and the next sweep runs it), ``message``, ``wall_s`` (summed over the attempts: a
  resumed case counts the time of each), ``attempts``;
* the summary figures (``SUMMARY``; None where the case has no valid summary).

The state files are read back checked (``case.state``); a case folder that is a symbolic
link out of the output folder is not read (``pending``, the message says so).

A varied value that is not a number, a string or a boolean (a list of radii) is written as
its JSON text; so is a column whose values mix such types.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

from ..io import atomic_write
from ..validation import BondemInputError
from . import case as C
from .spec import Campaign

PARQUET = "results.parquet"
CSV = "results.csv"
MODES = ("tension", "compression", "shear", "moment", "mixed")
# column -> path in summary.json
SUMMARY = {
    "test": ("test",), "n_particles": ("n_particles",), "n_bonds": ("n_bonds",),
    "steps": ("steps",), "time_s": ("time_s",), "dt_s": ("dt_s",),
    "peak_stress_Pa": ("peak_stress_Pa",), "strain_at_peak": ("strain_at_peak",),
    "final_strain": ("final_strain",), "young_modulus_Pa": ("young_modulus_Pa",),
    "poisson_ratio": ("poisson_ratio",), "broken_fraction": ("broken_fraction",),
    **{f"broken_{m}": ("broken_bonds_by_mode", m) for m in MODES},
    "porosity": ("sample", "porosity"), "coordination_initial": ("sample",
                                                                 "coordination_initial"),
    "max_unbalanced_force_ratio": ("quasi_static", "max_unbalanced_force_ratio"),
    "max_inertial_number": ("quasi_static", "max_inertial_number"),
    "failure_seen": ("failure", "seen"),
}
INTS = {"case", "replica", "seed", "attempts", "n_particles", "n_bonds", "steps",
        *(f"broken_{m}" for m in MODES)}
STRINGS = {"key", "folder", "status", "message", "test"}
BOOLS = {"failure_seen"}
FIXED = ("case", "key", "folder", "seed", "replica", "status", "message", "wall_s",
         "attempts")


def rows(camp: Campaign, out: str | Path) -> list[dict[str, Any]]:
    """One dict per case, in campaign order (see the module's text)."""
    out = Path(out)
    varied = [k for k in camp.varied if k != "seed"]
    table = []
    for c in camp.cases:
        try:
            folder = C.case_folder(out, c.folder)
        except BondemInputError as e:
            status, rec, problem = None, None, str(e)
        else:
            status, rec, problem = C.state(folder, c.key)
        summ = C.read_summary(folder) if status in ("finished", "blown_up") else None
        rec = rec or {}
        row: dict[str, Any] = {"case": c.index, "key": c.key, "folder": c.folder}
        row.update({k: c.value(k) for k in varied})
        row.update(seed=c.seed, replica=c.replica, status=status or "pending",
                   message=problem or rec.get("message"), wall_s=rec.get("wall_s"),
                   attempts=rec.get("attempts", 0))
        for col, path in SUMMARY.items():
            row[col] = _get(summ, path) if status in ("finished", "blown_up") else None
        table.append(row)
    return table


def _get(d: Any, path: tuple[str, ...]) -> Any:
    if d is None:
        return None
    for p in path:
        if not isinstance(d, dict):
            return None
        d = d.get(p)
    return d


def write(camp: Campaign, out: str | Path) -> list[dict[str, Any]]:
    """Rebuild the table from the case folders and write it (Parquet and CSV)."""
    out = Path(out)
    table = rows(camp, out)
    columns = list(table[0]) if table else list(FIXED) + list(SUMMARY)
    cols = {k: [r[k] for r in table] for k in columns}
    atomic_write(out / PARQUET, _parquet(cols))
    atomic_write(out / CSV, _csv(columns, table))
    return table


def read(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``results.parquet`` (as written: lists of dicts)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def _parquet(cols: dict[str, list]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrays = {}
    for name, values in cols.items():
        if name in STRINGS:
            arrays[name] = pa.array([None if v is None else str(v) for v in values],
                                    pa.string())
        elif name in BOOLS:
            arrays[name] = pa.array([v if isinstance(v, bool) else None for v in values],
                                    pa.bool_())
        elif name in INTS and all(v is None or _is_int(v) for v in values):
            arrays[name] = pa.array(values, pa.int64())
        elif name in SUMMARY or name == "wall_s":
            arrays[name] = pa.array([_float(v) for v in values], pa.float64())
        else:
            arrays[name] = _varied(values)
    buf = io.BytesIO()
    pq.write_table(pa.table(arrays), buf)
    return buf.getvalue()


def _varied(values: list):
    import pyarrow as pa

    scalar = all(v is None or isinstance(v, bool | int | float | str) for v in values)
    if scalar:
        try:
            return pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            pass
    return pa.array([None if v is None else json.dumps(v) for v in values], pa.string())


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _float(v):
    if v is None or isinstance(v, bool) or not isinstance(v, int | float):
        return None
    return float(v)


def _csv(columns: list[str], table: list[dict]) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in table:
        w.writerow([_cell(r[k]) for k in columns])
    return buf.getvalue().encode()


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, list | dict):
        return json.dumps(v)
    return str(v)
