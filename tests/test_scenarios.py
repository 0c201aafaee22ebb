"""Scenario files, the built-in laboratory tests, their outputs, and bitwise resume."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from bondem import BondemInputError
from bondem.cli import main as cli
from bondem.scenarios import columns, out_folder, runner, schema

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
# a few hundred disks and a short strain: seconds per test, every stage exercised
SMALL = ["sample.width=0.012", "sample.height=0.024", "output.every=250",
         "output.vtk_every=500", "output.checkpoint_every=1000", "loading.max_strain=0.0015"]


def strict_json(path: Path):
    def refuse(c):
        raise ValueError(f"{path}: non-standard JSON constant {c}")
    return json.loads(path.read_text(), parse_constant=refuse)


def history(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(path.open()))
    # the file's headers carry units (axial_stress_Pa): read under the record names
    return {columns.internal_name(k): np.array([float(r[k]) for r in rows]) for k in rows[0]}


# ---------------------------------------------------------------- schema
@pytest.mark.parametrize("override,expected", [
    ("sample.colour=1", ["unknown key 'sample.colour'", "allowed here:", "width"]),
    ("loading.speed=1", ["unknown key 'loading.speed'", "strain_rate"]),
    ("sample.width=-0.1", ["sample.width=-0.1", "greater than 0", "[m]"]),
    ("bond.criterion='mohr'", ["bond.criterion='mohr'", "'paraboloid'"]),
    ("loading.max_strain='big'", ["loading.max_strain='big'", "valid number"]),
    ("contact.law='hertz'", ["needs young and poisson"]),
    ("output.every=0", ["output.every=0", "greater than or equal to 1"]),
    ("test='shear'", ["test='shear'", "'uniaxial'"]),
])
def test_schema_errors_name_the_key_the_value_and_what_is_allowed(override, expected):
    with pytest.raises(BondemInputError) as e:
        schema.load(SCENARIOS / "uniaxial.toml", [override])
    for text in expected:
        assert text in str(e.value)


def test_bad_files_and_overrides_are_clear_errors(tmp_path):
    with pytest.raises(BondemInputError, match="no such scenario file"):
        schema.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[sample\nwidth = 1")
    with pytest.raises(BondemInputError, match="not valid TOML"):
        schema.load(bad)
    with pytest.raises(BondemInputError, match="expected key=value"):
        schema.load(None, ["loading.max_strain"])
    with pytest.raises(BondemInputError, match="confining stress > 0"):
        from bondem.scenarios import lab
        lab.build(schema.load(None, ["test='biaxial'", "loading.confining_stress=0"]))


def test_overrides_are_read_as_toml_values():
    sc = schema.load(SCENARIOS / "uniaxial.toml", ["loading.max_strain=1e-3", "seed=7",
                                                   "output.plots=false", "bond.criterion=tension",
                                                   "bond.damage.softening_ratio=2.5"])
    assert sc.loading.max_strain == 1e-3 and sc.seed == 7 and sc.output.plots is False
    assert sc.bond.criterion == "tension"  # a bare word is a string
    assert sc.bond.damage.softening_ratio == 2.5


def test_every_built_in_scenario_file_is_valid():
    files = sorted(SCENARIOS.glob("*.toml"))
    assert {f.stem for f in files} == {"uniaxial", "tension", "brazilian", "biaxial",
                                      "periodic_biaxial", "simple_shear",
                                      "hertz_vs_linear_hertz", "hertz_vs_linear_linear",
                                      "indentation"}
    for f in files:
        assert cli(["check", str(f)]) == 0


def test_cli_reports_bad_input_without_a_traceback(tmp_path, capsys):
    code = cli(["run", str(SCENARIOS / "uniaxial.toml"), "--out", str(tmp_path),
                "--set", "bond.fn_c=-5"])
    assert code == 2
    err = capsys.readouterr().err
    assert "bond.fn_c=-5" in err and "Traceback" not in err
    assert not (tmp_path / "history.csv").exists()  # refused before any computation


# ---------------------------------------------------------------- built-in tests
@pytest.mark.parametrize("test,extra", [
    ("uniaxial", []),
    ("tension", []),
    ("brazilian", ["sample.width=0.016", "loading.max_strain=0.006", "output.every=100"]),
    ("biaxial", ["loading.confining_stress=2e4"]),
])
def test_built_in_scenario_runs_and_its_outputs_open(tmp_path, test, extra):
    sc = schema.load(SCENARIOS / f"{test}.toml", SMALL + extra)
    s = runner.run(sc, tmp_path, progress=False)
    assert strict_json(tmp_path / "summary.json") == json.loads(json.dumps(s))
    assert s["status"] == "finished" and s["test"] == test
    h = history(tmp_path / "history.csv")
    assert h["axial_strain"][-1] >= sc.loading.max_strain or s["broken_fraction"] > 0
    assert np.all(np.diff(h["step"]) > 0)
    # the sample carried load: the peak is well above the first row (zero, or σ3 in the
    # biaxial test) and above 1 kPa (strengths of 200 N per bond give ~1e5 Pa)
    assert s["peak_stress_Pa"] > 3 * abs(h["axial_stress"][0]) + 1e3
    breaks = list(csv.DictReader((tmp_path / "breaks.csv").open()))
    assert len(breaks) == sum(s["broken_bonds_by_mode"].values())
    for png in ("stress_strain.png", "broken_bonds.png", "sample.png"):
        assert (tmp_path / png).stat().st_size > 10_000  # a real picture
    # VTK: the last frame holds every particle and bond, readable by meshio
    frames = sorted((tmp_path / "vtk").glob("particles_*.vtu"))
    assert frames
    mesh = meshio.read(frames[-1])
    assert mesh.points.shape[0] == s["n_particles"]
    bonds = meshio.read(sorted((tmp_path / "vtk").glob("bonds_*.vtu"))[-1])
    assert sum(len(c.data) for c in bonds.cells) == s["n_bonds"]
    assert (tmp_path / "checkpoint.npz").exists()
    if test == "biaxial":  # the servo held the confining stress before failure (PI servo)
        pre = h["axial_strain"] <= s["strain_at_peak"]
        assert np.allclose(h["lateral_stress"][pre], 2e4, rtol=0.15)


def test_love_weber_stress_equals_the_platen_stress_when_quasi_static(tmp_path):
    """σ_yy A = Σ boundary x ⊗ f (the virial identity): the average stress of the contacts
    and bonds equals the platen force per width when inertia is negligible. The loading here
    is quasi-static (inertial number ~1e-4); 5 % covers the remaining inertia and the
    boundary disks that the bounding-box area counts."""
    sc = schema.load(SCENARIOS / "uniaxial.toml", SMALL + ["output.vtk_every=0",
                                                         "output.plots=false"])
    s = runner.run(sc, tmp_path, progress=False)
    h = history(tmp_path / "history.csv")
    branch = (h["axial_stress"] > 0.2 * s["peak_stress_Pa"]) & (
        h["axial_strain"] <= s["strain_at_peak"])
    assert branch.sum() >= 2
    assert np.allclose(-h["syy"][branch], h["axial_stress"][branch], rtol=0.05)


def test_outputs_hold_simulation_quantities_only(tmp_path):
    sc = schema.load(SCENARIOS / "tension.toml", SMALL + ["output.vtk_every=0",
                                                        "output.plots=false"])
    runner.run(sc, tmp_path, progress=False)
    text = (tmp_path / "summary.json").read_text() + (tmp_path / "history.csv").read_text()
    log = [json.loads(line) for line in (tmp_path / "run.log").read_text().splitlines()]
    assert {"start", "finished"} <= {e["event"] for e in log}
    assert all("host" in e and "date" in e for e in log)
    assert log[-1]["host"] not in text and "wall" not in text


# ---------------------------------------------------------------- resume
def test_resumed_run_is_bitwise_identical_to_an_uninterrupted_one(tmp_path):
    over = SMALL + ["output.checkpoint_every=750", "loading.max_strain=0.002"]
    sc = schema.load(SCENARIOS / "uniaxial.toml", over)
    ref = tmp_path / "ref"
    runner.run(sc, ref, progress=False)
    cut = tmp_path / "cut"
    with pytest.raises(runner.RunInterruptedError):
        runner.run(sc, cut, progress=False, stop_after=1000)
    assert strict_json(cut / "summary.json")["status"] == "interrupted"
    with pytest.raises(runner.RunInterruptedError):  # stop twice: resume of a resume
        runner.resume(cut, progress=False, stop_after=500)
    runner.resume(cut, progress=False)
    for name in ("history.csv", "breaks.csv", "summary.json", "vtk/sample_particles.pvd",
                 "vtk/sample_bonds.pvd", "vtk/particles_000003.vtu"):
        assert (ref / name).read_bytes() == (cut / name).read_bytes(), name
    a, b = np.load(ref / "checkpoint.npz"), np.load(cut / "checkpoint.npz")
    assert sorted(a.files) == sorted(b.files)
    for k in a.files:  # bitwise, NaN included
        assert a[k].dtype == b[k].dtype and a[k].tobytes() == b[k].tobytes(), k
    with pytest.raises(BondemInputError, match="has finished"):
        runner.resume(cut, progress=False)


# ---------------------------------------------------------------- output folders, keys
def test_out_folders_refuse_an_earlier_run_unless_forced_and_unwritable_ones(tmp_path, capsys):
    """A non-empty --out is refused (exit 2, one line, no traceback) unless --force, which
    clears only an earlier run's outputs; a file in the way, or a folder under a file, is
    bad input too (exit 2). The checks come before any computation (a bad scenario is
    refused before --force clears anything)."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "history.csv").write_text("old")
    (out / "vtk").mkdir()
    (out / "notes.txt").write_text("mine")
    assert cli(["run", str(SCENARIOS / "uniaxial.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not empty" in err and "--force" in err and "Traceback" not in err
    assert (out / "history.csv").exists()
    assert cli(["run", str(SCENARIOS / "uniaxial.toml"), "--out", str(out), "--force",
                "--set", "bond.fn_c=-5"]) == 2
    assert (out / "history.csv").exists()  # the scenario was refused first
    out_folder.prepare_out(out, force=True)  # what --force does before a valid run
    assert not (out / "history.csv").exists() and not (out / "vtk").exists()
    assert (out / "notes.txt").read_text() == "mine"
    blocker = tmp_path / "file"
    blocker.write_text("x")
    capsys.readouterr()
    for bad in (blocker, blocker / "sub"):
        assert cli(["run", str(SCENARIOS / "uniaxial.toml"), "--out", str(bad)]) == 2
        err = capsys.readouterr().err
        assert str(bad) in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_keys_lists_every_scenario_key_with_its_unit(capsys):
    from bondem.scenarios import keys

    rows = keys.rows()
    names = {r["key"] for r in rows}
    assert {"test", "seed", "loading.strain_rate", "bond.fn_c", "sample.width"} <= names
    by = {r["key"]: r for r in rows}
    assert by["loading.strain_rate"]["default"] == schema.Scenario().loading.strain_rate
    assert by["loading.strain_rate"]["range"] == "> 0" and "[1/s]" in by[
        "loading.strain_rate"]["description"]
    assert cli(["keys", "loading"]) == 0
    out = capsys.readouterr().out
    assert "loading.confining_stress" in out and "bond.fn_c" not in out
    assert cli(["keys", "nope"]) == 2
    with pytest.raises(SystemExit) as e:
        cli(["--version"])
    assert e.value.code == 0 and "bondem " in capsys.readouterr().out


def test_luding_contacts_in_a_scenario_file(tmp_path):
    """[contact] law = "luding" gives Luding's law (eq. 10) with the file's slopes; a
    sample compacted and loaded with it runs; wrong combinations are refused by name."""
    from bondem.contact import Luding
    from bondem.scenarios import lab

    over = SMALL + ["output.vtk_every=0", "output.plots=false", "contact.law='luding'",
                    "contact.kn=1e8", "contact.unloading_kn=3e8", "contact.adhesion_kn=2e7"]
    sc = schema.load(SCENARIOS / "uniaxial.toml", over)
    m = lab.contact_model(sc)
    assert isinstance(m, Luding)
    assert (m.k1, m.k2, m.kc, m.phi_f, m.kt) == (1e8, 3e8, 2e7, 0.0, 5e7)
    s = runner.run(sc, tmp_path / "run", progress=False)
    assert s["status"] == "finished" and s["settings"]["contact"]["law"] == "luding"
    for bad, msg in ((["contact.law='luding'"], "needs unloading_kn >= kn"),
                     (["contact.law='luding'", "contact.unloading_kn=1e9",
                       "contact.restitution=0.5"], "not restitution"),
                     (["contact.adhesion_kn=1e7"], "Luding's keys")):
        with pytest.raises(BondemInputError, match=msg):
            schema.load(SCENARIOS / "uniaxial.toml", bad)


def test_the_servo_reads_luding_walls_without_a_contact():
    """The biaxial servo's stiffness estimate on a Luding wall that touches nothing: one
    contact's un/reloading slope k2 (eq. 10; it once read the Hertz modulus, None here)."""
    import bondem
    from bondem.scenarios import lab

    sc = schema.load(SCENARIOS / "biaxial.toml", ["contact.law='luding'", "contact.kn=1e8",
                                                  "contact.unloading_kn=3e8"])
    sim = bondem.Simulation(contact=lab.contact_model(sc))
    sim.add_particles(x=[[0.0, 0.01]], radius=[1e-3], density=2600.0)
    wall = bondem.walls.Line(point=(0.0, 0.0), normal=(0.0, 1.0))
    sim.add_wall(wall)
    assert lab._wall_stiffness(sim, wall, sc) == 3e8  # exact: one slope, no arithmetic
