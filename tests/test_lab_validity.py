"""Valid laboratory tests (issue #17, point 1): the Brazilian test fails by the diametral
crack and says when it did not (crushing at a platen), with no modulus; the biaxial test
reports the deviator q = σ1 − σ3 and the volumetric strain; every summary says which
failure it saw.

The Brazilian runs are a small sibling of examples/scenarios/brazilian.toml (D = 30 mm,
251 disks instead of 1071; the shipped one takes about 10 s): the same loading arcs, bonds
and rule."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from bondem.scenarios import columns, failure, lab, runner, schema

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
QUIET = ["output.vtk_every=0", "output.checkpoint_every=0", "threads=1"]
BRAZILIAN = ["sample.width=0.03", "output.plots=false", *QUIET]
SMALL = ["sample.width=0.012", "sample.height=0.024", "loading.max_strain=0.003", *QUIET]


def history(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(path.open()))
    # the file's headers carry units (axial_stress_Pa): read under the record names
    return {columns.internal_name(k): np.array([float(r[k]) for r in rows]) for k in rows[0]}


def strict_json(path: Path):
    def refuse(c):
        raise ValueError(f"{path}: non-standard JSON constant {c}")
    return json.loads(path.read_text(), parse_constant=refuse)


# ---------------------------------------------------------------- the rule itself
def test_brazilian_rule_from_break_positions():
    """The zones of failure.describe on made-up break logs (D = 1, centre (0, 0))."""
    sc = schema.load(SCENARIOS / "brazilian.toml")
    lab_state = {"centre": [0.0, 0.0], "diameter": 1.0}
    mon = {"failure": {"step": 10, "strain": 1e-3, "load": 0.7, "strength": 1.0,
                       "strain_at_strength": 9e-4, "step_at_strength": 8, "broken": 5}}

    def verdict(points, late=()):
        pts = list(points) + list(late)
        steps = [5] * len(points) + [20] * len(late)  # after the failure step: not counted
        log = {"step": np.array(steps), "x": np.array([p[0] for p in pts], float),
               "y": np.array([p[1] for p in pts], float),
               "mode": np.array(["tension"] * len(pts), object)}
        return failure.describe(sc, lab_state, mon, log, finished=True)

    f = verdict([(0.0, 0.0), (0.1, 0.2), (-0.15, -0.3), (0.0, 0.45)], late=[(0, 0.49)] * 9)
    assert f["valid"] is True and f["kind"].startswith("diametral splitting")
    assert f["zones"] == {"central_band": 3, "platen_zones": 1, "elsewhere": 0}
    assert f["broken_at_failure"] == 4 and f["strength_Pa"] == 1.0
    f = verdict([(0.0, 0.45), (0.05, -0.4), (0.0, 0.0)])
    assert f["valid"] is False and f["kind"].startswith("crushing at a platen")
    f = verdict([(0.3, 0.0), (-0.3, 0.1), (0.0, 0.0)])
    assert f["valid"] is False and f["kind"].startswith("off-centre fracture")
    f = verdict([(0.0, 0.0), (0.3, 0.0)])  # a tie is not "most"
    assert f["valid"] is False
    none = failure.describe(sc, lab_state, {"failure": None}, {}, finished=True)
    assert none["seen"] is False and none["valid"] is None and none["kind"].startswith("none")


# ---------------------------------------------------------------- Brazilian runs
def test_brazilian_fails_by_the_central_crack_and_reports_no_modulus(tmp_path):
    sc = schema.load(SCENARIOS / "brazilian.toml", BRAZILIAN)
    s = runner.run(sc, tmp_path, progress=False)
    assert strict_json(tmp_path / "summary.json") == json.loads(json.dumps(s))
    f = s["failure"]
    assert f["seen"] and f["valid"] is True and s["valid"] is True, f
    assert f["kind"].startswith("diametral splitting")
    z = f["zones"]
    assert z["central_band"] > 0.5 * f["broken_at_failure"] > 0
    assert "young_modulus_Pa" not in s and "poisson_ratio" not in s
    # the splitting stress is the largest platen force before failure, tracked every
    # control period: at least every sampled row before failure, and the overall peak
    h = history(tmp_path / "history.csv")
    assert s["splitting_tensile_strength_Pa"] == f["strength_Pa"] == s["peak_stress_Pa"]
    before = h["step"] <= f["step"]
    assert h["axial_stress"][before].max() <= f["strength_Pa"]
    assert f["load_at_failure_Pa"] <= (1 - sc.loading.failure_drop) * f["strength_Pa"]
    assert 1e4 < f["strength_Pa"] < 2e5  # 200 N bonds of ~1.6 mm disks: tens of kPa
    # the loading arcs never lose the disc before failure (the platen force of a flat wall
    # on a ragged flat fell to exactly 0)
    loaded = before & (h["step"] > 0)
    assert (h["axial_stress"][loaded] > 0).all()
    assert (np.diff(h["axial_stress"][loaded & (h["broken"] == 0)]) > 0).all()


def test_brazilian_crushed_at_a_platen_is_flagged_invalid(tmp_path, monkeypatch):
    """Bonds next to the loading arcs 10 x weaker: the platen zones crush first."""
    real = lab.build

    def weak_platen_zones(sc, prepared=None):
        sim, state = real(sc, prepared)
        (xc, yc), d = state["centre"], state["diameter"]
        p, b = sim.particles, sim.bonds
        mid = 0.5 * (p.x[b.i] + p.x[b.j])
        near = (np.abs(mid[:, 1] - yc) > 0.36 * d) & (np.abs(mid[:, 0] - xc) < d / 4)
        assert near.sum() > 20
        sim.bonds.strength[near] *= 0.1
        return sim, state
    monkeypatch.setattr(lab, "build", weak_platen_zones)
    s = runner.run(schema.load(SCENARIOS / "brazilian.toml", BRAZILIAN), tmp_path,
                   progress=False)
    f = s["failure"]
    assert f["seen"] and f["valid"] is False and s["valid"] is False, f
    assert f["kind"].startswith("crushing at a platen")
    assert f["zones"]["platen_zones"] > f["zones"]["central_band"]


# ---------------------------------------------------------------- biaxial, every test
def test_biaxial_reports_the_deviator_and_the_volumetric_strain(tmp_path):
    sc = schema.load(SCENARIOS / "biaxial.toml", SMALL + ["loading.confining_stress=2e4"])
    s = runner.run(sc, tmp_path, progress=False)
    h = history(tmp_path / "history.csv")
    # compression-positive: q = σ1 − σ3 exactly, ε_v = 1 − A/A0 = ε1 + ε3 − ε1 ε3
    assert (h["deviator"] == h["axial_stress"] - h["lateral_stress"]).all()
    e1, e3 = h["axial_strain"], -h["lateral_strain"]
    assert np.allclose(h["volumetric_strain"], e1 + e3 - e1 * e3, rtol=0, atol=1e-12)
    assert h["volumetric_strain"][0] == 0.0 and h["axial_stress"][0] > 0  # σ3 at the start
    assert s["peak_deviator_Pa"] >= h["deviator"].max() > 3 * abs(h["deviator"][0])
    # the lateral servo holds σ3 near its target while the deviator peaks (measured 0.75 %
    # off on this small sample; 2 % is the servo's stated band with margin)
    assert np.isclose(s["lateral_stress_at_peak_deviator_Pa"], 2e4, rtol=0.02)
    assert s["max_volumetric_strain"] >= h["volumetric_strain"].max()
    assert s["final_volumetric_strain"] == h["volumetric_strain"][-1]
    assert "compression-positive" in s["conventions"] and "tension-positive" in s[
        "conventions"]
    assert s["failure"]["rule"].startswith("failure: the first drop of the deviator")
    assert (tmp_path / "stress_strain.png").stat().st_size > 10_000


@pytest.mark.parametrize("test", ["uniaxial", "tension"])
def test_every_summary_says_which_failure_it_saw(tmp_path, test):
    s = runner.run(schema.load(SCENARIOS / f"{test}.toml", SMALL + ["output.plots=false"]),
                   tmp_path, progress=False)
    f = s["failure"]
    assert f["kind"] and f["rule"] and isinstance(f["seen"], bool)
    if f["seen"]:
        assert f["broken_at_failure"] > 0 and f["strength_Pa"] == s["peak_stress_Pa"]
    if test == "tension":
        assert f["seen"] and f["valid"] is True and f["kind"] == \
            "a crack across the gauge length"


def test_a_drop_of_the_isotropic_start_s_noise_is_no_failure():
    """Seen on a Hertz periodic biaxial at σ3 = 400 kPa: q peaked at 0.066 Pa, fell to −53 Pa
    as 34 bonds broke, and a 'failure' at strain 4e-6 was reported. Under confinement the
    maximum must first exceed failure_drop × σ3 (here 80 kPa); a real peak still fails."""
    from bondem.scenarios import monitor

    sc = schema.load(SCENARIOS / "biaxial.toml", ["loading.confining_stress=4e5"])
    mon = monitor.new()

    def period(step, q, broken):
        m = {"axial_stress": 4e5 + q, "axial_strain": step * 4e-9, "broken": broken,
             "deviator": q}
        monitor.update(mon, m, sc, step)

    period(250, 0.066, 0)
    period(1125, -52.7, 34)  # the noise's drop, with bonds broken: not a failure
    assert mon["failure"] is None
    period(1250, 0.5 * 0.2 * 4e5, 34)  # 40 kPa: still below the 80 kPa floor
    period(1375, 0.0, 35)
    assert mon["failure"] is None
    period(2000, 6e5, 40)  # a peak of 600 kPa, then a drop of exactly 20 %: failure
    period(2125, 0.8 * 6e5, 50)
    assert mon["failure"]["strength"] == 6e5 and mon["failure"]["step"] == 2125
    # unconfined: no floor (σ1 from 0), the rule as before
    assert monitor.failure_floor(schema.load(SCENARIOS / "uniaxial.toml")) == 0.0
