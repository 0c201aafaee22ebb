"""The one table of every column bondem writes in a CSV (``history.csv``, ``breaks.csv`` of
a laboratory test; ``envelope.csv``, ``curves.csv`` of the bonded-pair envelope; a
campaign's ``results.csv``: ``RESULTS``, by header, with ``campaign.table``): internal
name (the key of ``lab.record``, ``sim.breaks``, the envelope's rows) → header in the file
(the name with its SI unit as suffix: ``axial_stress_Pa``, ``time_s``, ``moment_Nm``;
dimensionless columns keep their name), unit, sign convention, type (integer, number or
string, as Frictionless Table Schema names them) and meaning.

A run folder also holds ``columns.json``, a sidecar shaped as a Frictionless tabular data
package (``frictionless.Package("columns.json")`` reads it): for each CSV, every column
with its unit, its one sign convention and its meaning for that test. The CSVs themselves
keep a single header line, so ``pandas.read_csv``, ``numpy.genfromtxt(names=True)``,
``csv.DictReader`` and spreadsheets read them with a plain call. ``read_csv`` reads one back
under the internal names.

Bond loads follow the bond sign decision (README, "One sign convention"): ``fn`` = N =
∂U/∂δn [N], tension-positive; ``ft`` = T = ∂U/∂δt [N]; ``moment`` = M = ∂U/∂θ [N m] (the
moment on particle i is −M), the same as ``sim.bonds``, ``sim.breaks`` and the VTK arrays.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io import atomic_write

# the header suffix of each unit ("1": dimensionless, no suffix)
UNIT_SUFFIX = {"Pa": "Pa", "s": "s", "m": "m", "N": "N", "N m": "Nm", "J": "J",
               "rad": "rad", "1": ""}
MODES = ("tension", "compression", "shear", "moment", "mixed")

COMPRESSION = "compression-positive"
TENSION = "tension-positive"
EXTENSION = "extension-positive"


@dataclass(frozen=True)
class Column:
    """One column: internal ``name``, SI ``unit`` ("1": dimensionless), ``type``
    ("integer", "number", "string"), ``description``, ``sign`` (None: no sign to state,
    e.g. a count or a time) and ``file``, the name in the file where ``name`` would read
    as a unit (``kappa_m`` is not in metres: ``kappa_moment``)."""

    name: str
    unit: str
    type: str
    description: str
    sign: str | None = None
    file: str | None = None

    @property
    def header(self) -> str:
        """The column's name in the file: ``file``, or ``name`` + ``_`` + unit suffix."""
        if self.file:
            return self.file
        suffix = UNIT_SUFFIX[self.unit]
        return f"{self.name}_{suffix}" if suffix else self.name

    def field(self) -> dict:
        """The Frictionless Table Schema field (with ``unit``, ``sign`` and the internal
        ``bondem_name``)."""
        return {"name": self.header, "type": self.type, "unit": self.unit,
                "sign": self.sign, "description": self.description,
                "bondem_name": self.name}


def _c(name, unit, type_, description, sign=None, file=None) -> Column:
    return Column(name, unit, type_, description, sign, file)


# the terms of the criterion κ (eq. 8), dimensionless: named in full in the files
_KAPPA = {"kappa_n": "kappa_normal", "kappa_t": "kappa_tangential", "kappa_m": "kappa_moment"}


_SIGN_T = "positive with dt > 0 (elastic part)"
_SIGN_M = "positive with theta > 0 (elastic part)"
_LOVE_WEBER = "Love-Weber mean stress of the sample (contacts, bonds, walls)"
# every history column with its meaning common to all tests (``LAB`` refines the axial ones)
HISTORY = {c.name: c for c in [
    _c("step", "1", "integer", "time step index"),
    _c("time", "s", "number", "simulated time"),
    _c("axial_strain", "1", "number", "axial strain eps1 = shortening / initial height",
       COMPRESSION),
    _c("axial_stress", "Pa", "number", "axial stress sigma1 = platen force / (width t)",
       COMPRESSION),
    _c("lateral_strain", "1", "number", "lateral strain (width change / initial width)",
       EXTENSION),
    _c("lateral_stress", "Pa", "number", "lateral (confining) stress sigma3", COMPRESSION),
    _c("deviator", "Pa", "number", "deviator stress q = sigma1 - sigma3", COMPRESSION),
    _c("volumetric_strain", "1", "number", "volumetric strain eps_v = 1 - A/A0 "
       "(eps_v < 0: dilation)", COMPRESSION),
    _c("normal_stress", "Pa", "number", "normal stress sigma_n = -sigma_yy (servo-held)",
       COMPRESSION),
    _c("stress_ratio", "1", "number", "stress ratio tau / sigma_n (NaN while sigma_n <= 0)"),
    _c("penetration", "m", "number", "indentation: the indenter's displacement from first "
       "touch", "positive down"),
    _c("indenter_force", "N", "number", "indentation: the force of the sample on the "
       "indenter", "positive up (pushing the indenter out)"),
    _c("contact_length", "m", "number", "indentation: projected contact length (flat "
       "punch: its width; circle: the chord 2 sqrt(2 R h - h^2))"),
    _c("sxx", "Pa", "number", f"sigma_xx, {_LOVE_WEBER}", TENSION),
    _c("syy", "Pa", "number", f"sigma_yy, {_LOVE_WEBER}", TENSION),
    _c("sxy", "Pa", "number", f"sigma_xy, {_LOVE_WEBER}", TENSION),
    _c("sxx_kinetic", "Pa", "number", "kinetic part of sxx (periodic cell)", TENSION),
    _c("syy_kinetic", "Pa", "number", "kinetic part of syy (periodic cell)", TENSION),
    *[_c(f"broken_{m}", "1", "integer", f"bonds broken so far in mode {m} (count)")
      for m in MODES],
    _c("broken", "1", "integer", "bonds broken so far, all modes (count)"),
    _c("broken_fraction", "1", "number", "broken bonds / bonds"),
    _c("coordination", "1", "number", "mean number of interactions per particle"),
    _c("porosity", "1", "number", "porosity of the sample's rectangle (Brazilian: NaN, no "
       "rectangle to refer it to)"),
    *[_c(f"energy_{k}", "J", "number", f"energy: {k} (2D disks: cylinders of thickness t)")
      for k in ("kinetic", "elastic", "dissipated", "work", "balance", "work_cell")],
    _c("unbalanced_force_ratio", "1", "number", "mean |net force| of the free particles / "
       "mean interaction force (0: static equilibrium; 0 also in a state at rest that "
       "carries no force at all, e.g. the first row of an unloaded sample)"),
    _c("inertial_number", "1", "number", "inertial number I = |strain rate| d sqrt(rho/P)"),
]}

# the test-specific meaning and sign of the axial (and lateral) columns
LAB = {
    "tension": {
        "axial_strain": ("axial strain = gauge elongation / initial gauge length", TENSION),
        "axial_stress": ("tensile stress = grip force / (width t)", TENSION)},
    "brazilian": {
        "axial_strain": ("platen displacement / diameter D", "shortening-positive"),
        "axial_stress": ("splitting tensile stress 2F/(pi D t), F the platen force",
                         TENSION),
        "lateral_strain": ("0: no free sides to refer it to", None)},
    "periodic_biaxial": {
        "axial_strain": ("eps1 = -eps_yy of the cell, from the start of loading",
                         COMPRESSION),
        "axial_stress": ("sigma1 = -sigma_yy of the cell", COMPRESSION),
        "lateral_strain": ("eps_xx of the cell, from the start of loading", EXTENSION),
        "lateral_stress": ("sigma3 = -sigma_xx of the cell (servo-held)", COMPRESSION),
        "volumetric_strain": ("eps_v = 1 - A/A0 of the cell area (eps_v < 0: dilation)",
                              COMPRESSION)},
    "indentation": {
        "axial_strain": ("penetration / sample height", "positive down"),
        "axial_stress": ("mean contact pressure F / (L t), L the contact_length",
                         COMPRESSION)},
    "simple_shear": {
        "axial_strain": ("shear strain gamma = 2 eps_xy, from the start of loading", None),
        "axial_stress": ("shear stress tau = sigma_xy (symmetric part)", None),
        "lateral_strain": ("eps_yy of the cell, from the start of loading", EXTENSION),
        "lateral_stress": ("-sigma_xx of the cell", COMPRESSION),
        "volumetric_strain": ("eps_v = 1 - A/A0 of the cell area (eps_v < 0: dilation)",
                              COMPRESSION)},
}

BREAKS = [
    _c("step", "1", "integer", "step of the break"),
    _c("time", "s", "number", "time of the break"),
    _c("bond", "1", "integer", "bond index (row of sim.bonds)"),
    _c("i", "1", "integer", "id of the bond's first particle"),
    _c("j", "1", "integer", "id of the bond's second particle"),
    _c("x", "m", "number", "x of the bond point (middle of I1, I2) at the break"),
    _c("y", "m", "number", "y of the bond point at the break"),
    _c("mode", "1", "string", f"failure mode: {', '.join(MODES)}"),
    _c("fn", "N", "number", "bond normal load N = dU/d(dn) at the break", TENSION),
    _c("ft", "N", "number", "bond tangential load T = dU/d(dt) at the break", _SIGN_T),
    _c("moment", "N m", "number", "bond moment M = dU/d(theta) at the break (the moment on "
       "particle i is -M)", _SIGN_M),
    _c("kappa_n", "1", "number", "normal term of the criterion kappa (eq. 8)",
       file=_KAPPA["kappa_n"]),
    _c("kappa_t", "1", "number", "tangential term of kappa", file=_KAPPA["kappa_t"]),
    _c("kappa_m", "1", "number", "moment term of kappa", file=_KAPPA["kappa_m"]),
]

# the bonded-pair envelope: envelope.csv (one row per path) and curves.csv (every record)
ENVELOPE = {c.name: c for c in [
    _c("path", "1", "string", "path name"),
    *[_c(f"dir_{k}", "1", "number", f"{k} component of the path's unit displacement "
         "direction (normalised)") for k in ("dn", "dt", "theta")],
    *[_c(f"dir_{k}", "1", "number", f"{k} component of the elastic load direction per "
         "unit lambda (normalised)") for k in ("fn", "ft", "M")],
    _c("failed", "1", "integer", "1 if the bond failed on this path, else 0"),
    _c("intact", "1", "integer", "1 while the bond is intact, else 0"),
    _c("mode", "1", "string", "failure mode (none: intact)"),
    _c("step", "1", "integer", "step (of the failure in envelope.csv)"),
    _c("lam", "1", "number", "load factor lambda (load / reference strengths)"),
    _c("fn", "N", "number", "bond normal load N", TENSION),
    _c("ft", "N", "number", "bond tangential load T", _SIGN_T),
    _c("M", "N m", "number", "bond moment M", _SIGN_M),
    _c("dn", "m", "number", "normal displacement dn = d - d0", "positive when the bond opens"),
    _c("dt", "m", "number", "tangential displacement dt"),
    _c("theta", "rad", "number", "relative rotation theta1 - theta2",
       "counter-clockwise-positive"),
    _c("kappa", "1", "number", "criterion value kappa (eq. 8; >= 0: failure)"),
    _c("kappa_n", "1", "number", "normal term of kappa", file=_KAPPA["kappa_n"]),
    _c("kappa_t", "1", "number", "tangential term of kappa", file=_KAPPA["kappa_t"]),
    _c("kappa_m", "1", "number", "moment term of kappa", file=_KAPPA["kappa_m"]),
    _c("pred_fn", "N", "number", "analytic failure N along the measured load direction",
       TENSION),
    _c("pred_ft", "N", "number", "analytic failure T along the measured load direction",
       _SIGN_T),
    _c("pred_M", "N m", "number", "analytic failure M along the measured load direction",
       _SIGN_M),
    _c("rel_error", "1", "number", "measured / analytic load factor - 1"),
    _c("path_lam", "1", "number", "analytic failure lambda of the prescribed path"),
    _c("path_pred_fn", "N", "number", "analytic failure N of the prescribed path", TENSION),
    _c("path_pred_ft", "N", "number", "analytic failure T of the prescribed path", _SIGN_T),
    _c("path_pred_M", "N m", "number", "analytic failure M of the prescribed path", _SIGN_M),
    _c("path_rel_error", "1", "number", "measured / analytic lambda of the path - 1"),
    _c("path_deviation", "1", "number", "largest normalised deviation of the measured "
       "displacements from the path"),
    _c("reached_load", "1", "number", "normalised load reached"),
    _c("stop", "1", "string", "why the drive stopped"),
    _c("status", "1", "string", "what happened on the path"),
    _c("x1", "m", "number", "x of particle 1's centre"),
    _c("y1", "m", "number", "y of particle 1's centre"),
    _c("phi1", "rad", "number", "rotation of particle 1", "counter-clockwise-positive"),
]}


_AT_PEAK = "at the peak of the test's load (biaxial: of q; simple shear: of tau)"
_RES = "residual state: the mean over the last 10 % of the strain reached, once it is twice "\
       "the strain at the peak (empty before)"
# a campaign's results table (results.parquet / results.csv, ``campaign.table``): every
# column but the varied keys, by header (the name in the table)
RESULTS = {c.header: c for c in [
    _c("case", "1", "integer", "the case's index in the campaign"),
    _c("key", "1", "string", "SHA-256 of the case's resolved scenario"),
    _c("folder", "1", "string", "the case's folder, relative to the campaign's folder"),
    _c("seed", "1", "integer", "the scenario's seed (the packing's random draw)"),
    _c("replica", "1", "integer", "the replica's index (empty without [replicas])"),
    _c("status", "1", "string", "finished, failed, blown_up, interrupted, running or "
       "pending"),
    _c("message", "1", "string", "why a case did not finish"),
    _c("wall", "s", "number", "wall time, summed over the attempts"),
    _c("attempts", "1", "integer", "how many times the case was started"),
    _c("test", "1", "string", "the laboratory test"),
    _c("n_particles", "1", "integer", "disks in the sample"),
    _c("n_bonds", "1", "integer", "bonds made"),
    _c("steps", "1", "integer", "time steps run"),
    _c("time", "s", "number", "simulated time"),
    _c("dt", "s", "number", "time step"),
    _c("peak_stress", "Pa", "number", "peak of the test's axial stress (uniaxial, biaxial: "
       "sigma1; Brazilian: 2F/(pi D t); tension: tensile stress; simple shear: tau; "
       "indentation: mean contact pressure)", "as the test's axial_stress"),
    _c("strain_at_peak", "1", "number", "axial strain at peak_stress"),
    _c("final_strain", "1", "number", "axial strain at the end"),
    _c("young_modulus", "Pa", "number", "Young's modulus E of the loading branch (10-50 % "
       "of the peak)"),
    _c("poisson_ratio", "1", "number", "Poisson's ratio of the loading branch"),
    _c("broken_fraction", "1", "number", "broken bonds / bonds at the end"),
    *[_c(f"broken_{m}", "1", "integer", f"bonds broken in mode {m} by the end (count)")
      for m in MODES],
    _c("porosity", "1", "number", "porosity of the bonded sample"),
    _c("coordination_initial", "1", "number", "mean coordination of the bonded sample"),
    _c("max_unbalanced_force_ratio", "1", "number", "largest unbalanced-force ratio on the "
       "loading branch (10 % of the peak to the peak)"),
    _c("max_inertial_number", "1", "number", "largest inertial number on the loading "
       "branch"),
    _c("failure_seen", "1", "boolean", "a failure (drop of the load) was seen"),
    # test-specific results (``campaign.table.TESTS``)
    _c("failure_strain", "1", "number", "axial strain at the failure (the drop)"),
    _c("broken_at_failure", "1", "integer", "bonds broken up to the failure (count)"),
    _c("failure_valid", "1", "boolean", "Brazilian: the crack started in the central band; "
       "tension: it crossed the gauge length"),
    _c("post_peak_strain", "1", "number", "strain from the peak to the failure"),
    _c("tensile_strength", "Pa", "number", "tensile strength: the peak tensile stress",
       TENSION),
    _c("splitting_tensile_strength", "Pa", "number", "Brazilian splitting tensile strength "
       "sigma_t = 2 F_max/(pi D t)", TENSION),
    _c("peak_deviator", "Pa", "number", "peak deviator q = sigma1 - sigma3", COMPRESSION),
    _c("strain_at_peak_deviator", "1", "number", "axial strain at the peak deviator"),
    _c("sigma1_at_peak", "Pa", "number", f"major principal stress sigma1 {_AT_PEAK}",
       COMPRESSION),
    _c("sigma3_at_peak", "Pa", "number", f"minor principal stress sigma3 {_AT_PEAK}",
       COMPRESSION),
    _c("mean_stress_at_peak", "Pa", "number", f"mean stress p = (sigma1 + sigma3)/2 "
       f"{_AT_PEAK}", COMPRESSION),
    _c("volumetric_strain_at_peak", "1", "number", "volumetric strain eps_v = 1 - A/A0 at "
       "the peak deviator (eps_v < 0: dilation)", COMPRESSION),
    _c("max_volumetric_strain", "1", "number", "largest volumetric strain (the most "
       "compacted state)", COMPRESSION),
    _c("strain_at_max_volumetric_strain", "1", "number", "axial strain at the most "
       "compacted state"),
    _c("final_volumetric_strain", "1", "number", "volumetric strain at the end",
       COMPRESSION),
    _c("dilatancy", "1", "number", "dilation since the most compacted state: "
       "max_volumetric_strain - final_volumetric_strain (0: contracting to the end)"),
    _c("residual_deviator", "Pa", "number", f"residual deviator q; {_RES}", COMPRESSION),
    _c("residual_sigma1", "Pa", "number", f"residual sigma1; {_RES}", COMPRESSION),
    _c("residual_sigma3", "Pa", "number", f"residual sigma3; {_RES}", COMPRESSION),
    _c("residual_mean_stress", "Pa", "number", f"residual mean stress p; {_RES}",
       COMPRESSION),
    _c("peak_shear_strength", "Pa", "number", "simple shear: peak shear strength tau_p"),
    _c("shear_strain_at_peak", "1", "number", "shear strain gamma at tau_p"),
    _c("stress_ratio_at_peak", "1", "number", "tau / sigma_n at tau_p"),
    _c("normal_stress_at_peak", "Pa", "number", "normal stress sigma_n at tau_p",
       COMPRESSION),
    _c("residual_shear_strength", "Pa", "number", f"residual tau; {_RES}"),
    _c("residual_stress_ratio", "1", "number", f"residual tau / sigma_n; {_RES}"),
    _c("shear_modulus", "Pa", "number", "shear modulus G, slope of tau(gamma) on the "
       "loading branch"),
    _c("hardness", "Pa", "number", "indentation hardness H = F_max / (L t)"),
    _c("max_force", "N", "number", "largest indenter force F_max"),
    _c("penetration_at_max_force", "m", "number", "penetration at F_max", "positive down"),
    _c("contact_length_at_max_force", "m", "number", "projected contact length L at F_max"),
    _c("max_penetration", "m", "number", "largest penetration", "positive down"),
    _c("residual_penetration", "m", "number", "penetration where the force returns to 0 "
       "on unloading", "positive down"),
    _c("elastic_recovery", "1", "number", "(max - residual penetration) / max penetration"),
    _c("indenter_work", "J", "number", "work of the indenter on loading"),
    _c("recovered_work", "J", "number", "work given back on unloading"),
    _c("irreversible_work", "J", "number", "indenter_work - recovered_work"),
    *[_c(f"dissipation_{k}", "J", "number", f"energy dissipated by {k} over the cycle")
      for k in ("fracture", "friction", "damping")],
    *[_c(f"broken_at_max_force_{m}", "1", "integer", f"bonds broken in mode {m} up to "
         "F_max (count)") for m in MODES],
    # present only where the summaries have them
    _c("quasi_static_pass", "1", "boolean", "the quasi-static verdict of the run "
       "(summary's quasi_static.pass)"),
    _c("median_unbalanced_force_ratio", "1", "number", "median unbalanced-force ratio on "
       "the loading branch (the quasi-static verdict's)"),
    _c("reequilibrated", "1", "boolean", "the packing was re-equilibrated under the test's "
       "contact law before bonding (its stiffness differs from the compaction's)"),
    _c("packing_key", "1", "string", "the hash of the case's packing "
       "(preparation.packing_key): cases with the same one share a sample"),
]}


def history_columns(test: str, names: list[str]) -> list[Column]:
    """The columns of ``history.csv`` of test ``test`` for the record keys ``names`` (in
    order), with the test's own meaning and sign of the axial columns."""
    out = []
    for n in names:
        c = HISTORY[n]
        if n in LAB.get(test, {}):
            d, s = LAB[test][n]
            c = Column(n, c.unit, c.type, d, s, c.file)
        out.append(c)
    return out


def envelope_columns(names) -> list[Column]:
    """The columns of envelope.csv / curves.csv for the row keys ``names`` (in order)."""
    return [ENVELOPE[n] for n in names]


def _cell(col: Column, v):
    if col.type == "integer":  # NaN (a failure step of a path that did not fail): empty
        return int(v) if not (isinstance(v, float | np.floating) and math.isnan(v)) else ""
    if isinstance(v, float | np.floating):
        return repr(float(v))  # round-trip exact
    return v


def csv_bytes(columns: list[Column], rows) -> bytes:
    """A CSV: one header line (``Column.header``), integer columns as integers (a missing
    one, NaN, as an empty field), floats with repr (round-trip exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([c.header for c in columns])
    for row in rows:
        w.writerow([_cell(c, v) for c, v in zip(columns, row, strict=True)])
    return buf.getvalue().encode()


def write_csv(path: Path, columns: list[Column], rows) -> None:
    """``csv_bytes`` written atomically to ``path``."""
    atomic_write(path, csv_bytes(columns, rows))


def write_tables(out: Path, test: str, names: list[str], rows: list[list[float]],
                 breaks: dict[str, np.ndarray], until: int | None = None) -> None:
    """A run's tables into folder ``out``: history.csv (record keys ``names``, ``rows``),
    breaks.csv (``sim.breaks``, the breaks up to step ``until`` if given) and columns.json
    (every column's unit, sign and meaning in test ``test``, and the test's conventions)."""
    from ..io import write_json
    from .results import CONVENTIONS

    hist = history_columns(test, names)
    write_csv(out / "history.csv", hist, rows)
    if until is not None:
        keep = breaks["step"] <= until
        breaks = {k: v[keep] for k, v in breaks.items()}
    write_csv(out / "breaks.csv", BREAKS,
              zip(*(breaks[c.name].tolist() for c in BREAKS), strict=True))
    write_json(out / "columns.json", package(
        [resource("history", hist), resource("breaks", BREAKS)], test=test,
        conventions=CONVENTIONS[test]))


def resource(name: str, columns: list[Column]) -> dict:
    """A Frictionless tabular data resource ``name``.csv with its schema."""
    return {"name": name, "path": f"{name}.csv", "profile": "tabular-data-resource",
            "format": "csv", "encoding": "utf-8",
            "schema": {"fields": [c.field() for c in columns]}}


def package(resources: list[dict], **extra) -> dict:
    """The ``columns.json`` sidecar: a Frictionless tabular data package of ``resources``
    (``extra``: more top-level entries, e.g. the test's ``conventions``)."""
    return {"profile": "tabular-data-package", "name": "bondem-outputs", **extra,
            "resources": resources}


_BY_HEADER = {c.header: c for c in [*HISTORY.values(), *BREAKS, *ENVELOPE.values()]}


def internal_name(header: str) -> str:
    """The internal name of a column header (``axial_stress_Pa`` → ``axial_stress``); an
    unknown header is returned as it is."""
    c = _BY_HEADER.get(header)
    return c.name if c is not None else header


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """A bondem CSV as arrays by internal name (integer columns as int64, or float with NaN
    where one is missing; text as str)."""
    with Path(path).open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    out = {}
    for k, h in enumerate(rows[0]):
        c = _BY_HEADER.get(h)
        vals = [r[k] for r in rows[1:]]
        if c is not None and c.type == "string":
            out[internal_name(h)] = np.array(vals, dtype=str)
        elif c is not None and c.type == "integer" and all(vals):
            out[internal_name(h)] = np.array([int(v) for v in vals], dtype=np.int64)
        else:
            out[internal_name(h)] = np.array([float(v) if v else math.nan for v in vals])
    return out


__all__ = ["BREAKS", "ENVELOPE", "HISTORY", "LAB", "RESULTS", "Column", "csv_bytes",
           "envelope_columns", "history_columns",
           "internal_name", "package", "read_csv", "resource", "write_csv",
           "write_tables"]
