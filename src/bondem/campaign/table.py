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
* the summary figures (``SUMMARY``; None where the case has no valid summary);
* the results proper to the campaign's tests (``TESTS``: the columns of each test, from
  ``RESULT``: e.g. the biaxial peak and residual deviator, σ1, σ3 and the mean stress p at
  the peak, the volumetric strain and the dilatancy; the simple-shear τ_p and τ/σ_n; the
  Brazilian σ_t; the hardness), a column of another test's left empty in a row;
* ``OPTIONAL`` columns, only where a summary has them: the quasi-static verdict
  (``quasi_static_pass``) and its median unbalanced-force ratio, whether the packing was
  re-equilibrated under the test's law (``reequilibrated``), the ``packing_key``.

Every column has its unit, type and meaning in ``columns.json`` beside the table (a
Frictionless tabular data package: ``scenarios.columns.RESULTS``; a varied key: its unit
from the schema). New columns are only ever appended: a table of an older campaign reads
the same, under the same names.

The state files are read back checked (``case.state``); a case folder that is a symbolic
link out of the output folder is not read (``pending``, the message says so).

A varied value that is not a number, a string or a boolean (a list of radii) is written as
its JSON text; so is a column whose values mix such types.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import re
from pathlib import Path
from typing import Any

from ..io import atomic_write, write_json
from ..scenarios.columns import RESULTS as COLUMNS_TABLE
from ..scenarios.columns import package, resource
from ..validation import BondemInputError
from . import case as C
from .spec import Campaign

PARQUET = "results.parquet"
CSV = "results.csv"
COLUMNS = "columns.json"
MODES = ("tension", "compression", "shear", "moment", "mixed")
# column -> path in summary.json (every table has these, in this order)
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


def _item(path: tuple[str, ...], k: int):
    return lambda s: _num(_at(_get(s, path), k))


def _mean(path: tuple[str, ...]):
    return lambda s: _half_sum(_get(s, path))


def _dilatancy(s: dict):
    a, b = _num(_get(s, ("max_volumetric_strain",))), _num(_get(s, ("final_volumetric_strain",)))
    return None if a is None or b is None else a - b


_PEAK, _RESID = ("principal_stresses_at_peak_Pa",), ("residual_principal_stresses_Pa",)
# the results proper to a test: column -> path in summary.json, or a function of it
RESULT = {
    "failure_strain": ("failure", "strain"),
    "broken_at_failure": ("failure", "broken_at_failure"),
    "failure_valid": ("failure", "valid"),
    "post_peak_strain": ("failure", "post_peak_strain"),
    "tensile_strength_Pa": ("peak_stress_Pa",),
    "splitting_tensile_strength_Pa": ("splitting_tensile_strength_Pa",),
    "peak_deviator_Pa": ("peak_deviator_Pa",),
    "strain_at_peak_deviator": ("strain_at_peak_deviator",),
    "sigma1_at_peak_Pa": _item(_PEAK, 0), "sigma3_at_peak_Pa": _item(_PEAK, 1),
    "mean_stress_at_peak_Pa": _mean(_PEAK),
    "volumetric_strain_at_peak": ("volumetric_strain_at_peak_deviator",),
    "max_volumetric_strain": ("max_volumetric_strain",),
    "strain_at_max_volumetric_strain": ("strain_at_max_volumetric_strain",),
    "final_volumetric_strain": ("final_volumetric_strain",),
    "dilatancy": _dilatancy,
    "residual_deviator_Pa": ("residual_deviator_Pa",),
    "residual_sigma1_Pa": _item(_RESID, 0), "residual_sigma3_Pa": _item(_RESID, 1),
    "residual_mean_stress_Pa": _mean(_RESID),
    "peak_shear_strength_Pa": ("peak_shear_strength_Pa",),
    "shear_strain_at_peak": ("shear_strain_at_peak",),
    "stress_ratio_at_peak": ("stress_ratio_at_peak",),
    "normal_stress_at_peak_Pa": ("normal_stress_at_peak_Pa",),
    "residual_shear_strength_Pa": ("residual_shear_strength_Pa",),
    "residual_stress_ratio": ("residual_stress_ratio",),
    "shear_modulus_Pa": ("shear_modulus_Pa",),
    **{k: (k,) for k in ("hardness_Pa", "max_force_N", "penetration_at_max_force_m",
                         "contact_length_at_max_force_m", "max_penetration_m",
                         "residual_penetration_m", "elastic_recovery", "indenter_work_J",
                         "recovered_work_J", "irreversible_work_J")},
    **{f"dissipation_{k}_J": ("dissipation_J", k) for k in ("fracture", "friction",
                                                            "damping")},
    **{f"broken_at_max_force_{m}": ("broken_bonds_at_max_force_by_mode", m) for m in MODES},
}
_FAILURE = ("failure_strain", "broken_at_failure", "post_peak_strain")
_BIAXIAL = ("peak_deviator_Pa", "strain_at_peak_deviator", "sigma1_at_peak_Pa",
            "sigma3_at_peak_Pa", "mean_stress_at_peak_Pa", "volumetric_strain_at_peak",
            "max_volumetric_strain", "strain_at_max_volumetric_strain",
            "final_volumetric_strain", "dilatancy", "residual_deviator_Pa",
            "residual_sigma1_Pa", "residual_sigma3_Pa", "residual_mean_stress_Pa", *_FAILURE)
# the columns of each test's own results (a campaign's table has those of its tests)
TESTS = {
    "uniaxial": _FAILURE,
    "biaxial": _BIAXIAL,
    "periodic_biaxial": _BIAXIAL,
    "brazilian": ("splitting_tensile_strength_Pa", "failure_valid", "failure_strain",
                  "broken_at_failure"),
    "tension": ("tensile_strength_Pa", "failure_valid", "failure_strain",
                "broken_at_failure"),
    "simple_shear": ("peak_shear_strength_Pa", "shear_strain_at_peak", "stress_ratio_at_peak",
                     "normal_stress_at_peak_Pa", "sigma1_at_peak_Pa", "sigma3_at_peak_Pa",
                     "mean_stress_at_peak_Pa", "final_volumetric_strain",
                     "residual_shear_strength_Pa", "residual_stress_ratio",
                     "residual_sigma1_Pa", "residual_sigma3_Pa", "residual_mean_stress_Pa",
                     "shear_modulus_Pa", *_FAILURE),
    "indentation": tuple(k for k in RESULT if k.startswith(("hardness", "max_", "penetration",
                                                            "contact_length", "residual_pen",
                                                            "elastic_rec", "indenter_",
                                                            "recovered_", "irreversible",
                                                            "dissipation_",
                                                            "broken_at_max"))),
}


def _first(*paths: tuple[str, ...]):
    return lambda s: next((v for p in paths if (v := _get(s, p)) is not None), None)


def _reequilibrated(sample) -> bool | None:
    if not isinstance(sample, dict) or "reequilibrated" not in sample:
        return None
    return sample["reequilibrated"] is not None


# columns only where a summary has them (a table of runs that do not write them: left out)
OPTIONAL = {
    "quasi_static_pass": ("quasi_static", "pass"),
    "median_unbalanced_force_ratio": ("quasi_static", "median_unbalanced_force_ratio"),
    "reequilibrated": lambda s: _reequilibrated(s.get("sample")),
    "packing_key": _first(("packing_key",), ("sample", "packing_key"),
                          ("preparation", "packing_key")),
}
FIXED = ("case", "key", "folder", "seed", "replica", "status", "message", "wall_s",
         "attempts")
INTS = {h for h, c in COLUMNS_TABLE.items() if c.type == "integer"}
STRINGS = {h for h, c in COLUMNS_TABLE.items() if c.type == "string"}
BOOLS = {h for h, c in COLUMNS_TABLE.items() if c.type == "boolean"}


def tests_of(camp: Campaign) -> list[str]:
    """The tests of the campaign's cases (refused ones: their assigned ``test``), in
    ``TESTS`` order."""
    found = {c.scenario["test"] if c.scenario is not None else c.values.get("test")
             for c in camp.cases}
    if camp.base.get("test") is not None and any(c.scenario is None for c in camp.cases):
        found.add(camp.base["test"])
    return [t for t in TESTS if t in found]


def result_columns(tests: list[str]) -> list[str]:
    """The test-specific columns of a table of ``tests``, in ``RESULT`` order."""
    wanted = {k for t in tests for k in TESTS.get(t, ())}
    return [k for k in RESULT if k in wanted]


def rows(camp: Campaign, out: str | Path) -> list[dict[str, Any]]:
    """One dict per case, in campaign order (see the module's text)."""
    out = Path(out)
    varied = [k for k in camp.varied if k != "seed"]
    own = result_columns(tests_of(camp))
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
        mine = set(TESTS.get(summ.get("test"), ())) if summ is not None else set()
        for col in own:  # another test's column: empty in this row
            row[col] = _value(summ, RESULT[col]) if col in mine else None
        for col, path in OPTIONAL.items():
            row[col] = _value(summ, path)
        table.append(row)
    for col in OPTIONAL:  # left out where no summary has it
        if all(r[col] is None for r in table):
            for r in table:
                del r[col]
    return table


def _value(summ: dict | None, how) -> Any:
    """The value of a column in a summary: ``how`` a path in it or a function of it."""
    if summ is None:
        return None
    return how(summ) if callable(how) else _get(summ, how)


def _num(v) -> float | None:
    return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None


def _at(v, k: int):
    return v[k] if isinstance(v, list) and len(v) > k else None


def _half_sum(v) -> float | None:
    a, b = _num(_at(v, 0)), _num(_at(v, 1))
    return None if a is None or b is None else 0.5 * (a + b)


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
    write_json(out / COLUMNS, describe(camp, cols))
    return table


def key_unit(key: str) -> str | None:
    """The unit of a scenario key (dotted), from its description in the schema (the last
    ``[...]`` of it: ``contact.rolling_stiffness`` → ``N m/rad``); None if it states none."""
    return _key_units().get(key)


@functools.cache
def _key_units() -> dict[str, str]:
    from ..scenarios import keys

    found = {}
    for r in keys.rows():
        units = re.findall(r"\[([^\[\]]+)\]", r["description"])
        if units:
            found[r["key"]] = units[-1]
    return found


def field(name: str, values: list | None = None) -> dict:
    """The Frictionless field of a table column: its unit, type and meaning (a varied key:
    its unit from the schema, its type from ``values``)."""
    c = COLUMNS_TABLE.get(name)
    if c is not None:
        return c.field()
    vals = [v for v in values or [] if v is not None]
    kind = ("boolean" if vals and all(isinstance(v, bool) for v in vals) else
            "integer" if vals and all(_is_int(v) for v in vals) else
            "number" if vals and all(_float(v) is not None for v in vals) else "string")
    return {"name": name, "type": kind, "unit": key_unit(name), "sign": None,
            "description": f"the varied scenario key {name}", "bondem_name": name}


def describe(camp: Campaign, cols: dict[str, list]) -> dict:
    """``columns.json`` of a campaign's table: every column of results.csv with its unit,
    type and meaning (a Frictionless tabular data package)."""
    res = resource("results", [])
    res["schema"]["fields"] = [field(k, v) for k, v in cols.items()]
    return package([res], campaign=camp.name, tests=tests_of(camp),
                   parquet=PARQUET)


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
        elif name in COLUMNS_TABLE:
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
