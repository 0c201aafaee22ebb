"""Self-describing outputs and figures fit for a paper (issue 17, points 4 and 6): every
output CSV's header carries units, ``columns.json`` states one unit, sign and type per
column, integer columns are integers, the first history row has no NaN where it has a value,
and every figure is a PNG of at least 200 dpi with a PDF beside it."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bondem.bonds import BondModel, LinearElastic, Thresholds
from bondem.io.atomic import MIN_DPI
from bondem.scenarios import bonded_pair as bp
from bondem.scenarios import columns, report, runner, schema

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
SMALL = ["sample.width=0.012", "sample.height=0.024", "loading.max_strain=0.003",
         "output.vtk_every=0", "output.checkpoint_every=0", "threads=1"]
SUFFIXES = {s: u for u, s in columns.UNIT_SUFFIX.items() if s}


def assert_self_describing(folder: Path, tables: list[str]) -> dict[str, list[dict]]:
    """Every CSV of ``tables`` in ``folder``: its header is the fields of columns.json in
    order; each column either ends with the suffix of its unit or is dimensionless (unit
    "1"); integer columns hold integers; every column has a type and a sign entry."""
    pkg = json.loads((folder / "columns.json").read_text())
    assert pkg["profile"] == "tabular-data-package"
    res = {r["path"]: r["schema"]["fields"] for r in pkg["resources"]}
    assert sorted(res) == sorted(tables)
    for name in tables:
        with (folder / name).open(newline="") as f:
            rows = list(csv.reader(f))
        header, body = rows[0], rows[1:]
        fields = res[name]
        assert header == [x["name"] for x in fields], name
        for k, x in enumerate(fields):
            suffix = x["name"].rsplit("_", 1)[-1] if "_" in x["name"] else ""
            if x["unit"] == "1":  # dimensionless: no unit suffix in the name
                assert suffix not in SUFFIXES, (name, x["name"])
            else:
                assert SUFFIXES.get(suffix) == x["unit"], (name, x["name"], x["unit"])
            assert x["type"] in ("integer", "number", "string") and "sign" in x
            assert x["description"] and columns.internal_name(x["name"]) == x["bondem_name"]
            if x["type"] == "integer":
                assert all(r[k] == "" or r[k].lstrip("-").isdigit() for r in body), x["name"]
    return res


@pytest.fixture(scope="module")
def uniaxial(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("uniaxial")
    s = runner.run(schema.load(SCENARIOS / "uniaxial.toml", SMALL), out, progress=False)
    return out, s


def test_every_output_csv_header_has_units_and_one_convention_per_column(uniaxial):
    out, s = uniaxial
    fields = assert_self_describing(out, ["history.csv", "breaks.csv"])
    by = {x["bondem_name"]: x for x in fields["history.csv"]}
    assert by["axial_stress"]["name"] == "axial_stress_Pa"
    assert by["axial_stress"]["sign"] == "compression-positive"
    assert by["syy"]["name"] == "syy_Pa" and by["syy"]["sign"] == "tension-positive"
    assert by["time"]["name"] == "time_s" and by["energy_work"]["unit"] == "J"
    breaks = {x["bondem_name"]: x for x in fields["breaks.csv"]}
    assert breaks["fn"]["name"] == "fn_N" and breaks["fn"]["sign"] == "tension-positive"
    assert breaks["moment"]["name"] == "moment_Nm"  # the bond sign decision: N, T, M
    pkg = json.loads((out / "columns.json").read_text())
    assert pkg["test"] == "uniaxial" and pkg["conventions"] == s["conventions"]


def test_csvs_read_with_plain_calls_and_back_under_record_names(uniaxial):
    out, s = uniaxial
    h = np.genfromtxt(out / "history.csv", delimiter=",", names=True)  # no comment lines
    assert h["axial_stress_Pa"].max() == pytest.approx(s["peak_stress_Pa"], rel=0.2)  # rows
    # are sampled every output.every steps, the peak every control period: 20 % covers it
    back = columns.read_csv(out / "history.csv")
    assert back["step"].dtype == np.int64 and back["broken"][-1] == sum(
        s["broken_bonds_by_mode"].values())
    b = columns.read_csv(out / "breaks.csv")
    assert b["bond"].dtype == np.int64 and len(b["mode"]) == back["broken"][-1]
    # the first row, before loading: every number has a value (no NaN; a force-free state
    # at rest writes an unbalanced-force ratio of 0, see the last test)
    first = list(csv.DictReader((out / "history.csv").open()))[0]
    assert first["step"] == "0" and all(math.isfinite(float(v)) for v in first.values())


def test_every_figure_is_a_png_of_200_dpi_with_a_pdf_beside_it(uniaxial):
    out, _ = uniaxial
    for name in report.FIGURES:
        png = out / f"{name}.png"
        dpi = Image.open(png).info["dpi"]
        assert min(dpi) >= MIN_DPI - 0.5, (name, dpi)  # pHYs stores dots per metre: rounding
        assert (out / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
        assert f"{name}.png" in runner.OUTPUTS and f"{name}.pdf" in runner.OUTPUTS
    assert "columns.json" in runner.OUTPUTS


def test_envelope_csvs_are_self_describing(tmp_path):
    m = BondModel(law=LinearElastic(kn=1e6, kt=5e5, kr=1e-2),
                  criterion=Thresholds(2.0, 20.0, 1.0, 4e-4))
    bp.write_envelope(tmp_path, m, paths=[("tension", (1.0, 0.0, 0.0)),
                                          ("shear", (0.0, 1.0, 0.0))], steps=50)
    fields = assert_self_describing(tmp_path, ["envelope.csv", "curves.csv"])
    names = [x["name"] for x in fields["envelope.csv"]]
    assert {"fn_N", "M_Nm", "dn_m", "theta_rad", "kappa"} <= set(names)
    for name in ("envelope", "curves"):
        assert Image.open(tmp_path / f"{name}.png").info["dpi"][0] >= MIN_DPI - 0.5
        assert (tmp_path / f"{name}.pdf").exists()


def test_stress_axes_use_si_prefixes():
    assert report.stress_unit(np.array([0.0, 2e5])) == (1e3, "kPa")
    assert report.stress_unit(np.array([-3.1e6, 1.0])) == (1e6, "MPa")
    assert report.stress_unit(np.array([12.0])) == (1.0, "Pa")
    assert report.si_text(6.98e7, "Pa") == "69.8 MPa"


def test_unbalanced_ratio_of_a_force_free_state_is_zero_not_nan():
    """Two disks apart and at rest: no interaction, no net force, nothing unbalanced (0, so
    the first history row has its value); with gravity the net forces have nothing to be
    compared with (NaN)."""
    from bondem import Simulation, measure
    from bondem.contact import Linear

    for gravity, expect in (((0.0, 0.0), 0.0), ((0.0, -9.81), None)):
        sim = Simulation(contact=Linear(kn=1e6), gravity=gravity)
        sim.add_particles(x=[[0.0, 0.0], [0.01, 0.0]], radius=[1e-3, 1e-3], density=2500.0)
        sim.compute_forces()
        u = measure.unbalanced_force_ratio(sim)
        assert (u == expect) if expect is not None else math.isnan(u)
