"""The indentation (hardness) test from a scenario file: a rigid indenter into a bonded
sample on a base, loading then unloading; hardness, recovery and works; resumable bitwise.
(The rigid bodies' contact law and energy: tests/physics/test_indenters.py.)"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from bondem.scenarios import columns, runner, schema
from bondem.scenarios.indentation import figures as indentation_figures
from bondem.validation import BondemInputError

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
# about 200 disks, 0.6 mm deep (about half a disk), the indenter at 10 mm/s: seconds a run
SMALL = ["sample.width=0.024", "sample.height=0.012", "sample.radius_min=0.6e-3",
         "sample.radius_max=1.0e-3", "indenter.size=0.004", "indenter.depth=0.6e-3",
         "loading.strain_rate=0.8", "output.every=500", "output.vtk_every=0",
         "output.checkpoint_every=4000"]


@pytest.mark.parametrize("shape", ["circle", "flat"])
def test_indentation_reports_hardness_recovery_and_works(tmp_path, shape):
    sc = schema.load(SCENARIOS / "indentation.toml", SMALL + [f"indenter.shape='{shape}'"])
    s = runner.run(sc, tmp_path, progress=False)
    assert s["status"] == "finished" and s["failure"]["kind"].startswith("not applicable")
    t = sc.sample.thickness
    h, r = s["penetration_at_max_force_m"], sc.indenter.size
    # the definition: H = F_max / (L t), L the punch width or the chord 2 sqrt(2 R h - h²)
    length = r if shape == "flat" else 2 * math.sqrt(2 * r * h - h * h)
    assert s["contact_length_at_max_force_m"] == pytest.approx(length, rel=1e-12)
    assert s["hardness_Pa"] == pytest.approx(s["max_force_N"] / (length * t), rel=1e-12)
    # the depth is reached, overshot by at most one control period's motion (v × 125 dt)
    v = sc.loading.strain_rate * s["sample"]["height_m"]
    period = sc.loading.control_every * s["dt_s"]
    assert 0.6e-3 <= s["max_penetration_m"] <= 0.6e-3 + 1.01 * v * period
    assert 0.0 <= s["elastic_recovery"] <= 1.0
    assert s["residual_penetration_m"] <= s["max_penetration_m"]
    assert 0.0 <= s["recovered_work_J"] < s["indenter_work_J"]
    # the cycle's work from the force-penetration series (trapezoid per control period)
    # against the engine's books of the walls' work (the base and sides are fixed: the
    # indenter's alone): the trapezoid of a force that jumps at breaks errs by at most
    # F_max × one period's motion per jump (measured 3e-4 with the circle; 1 % allowed)
    hist = columns.read_csv(tmp_path / "history.csv")
    assert s["irreversible_work_J"] == pytest.approx(hist["energy_work"][-1], rel=0.01)
    assert hist["indenter_force"][-1] <= 0.0  # over when the indenter carries nothing
    assert hist["penetration"].max() == pytest.approx(s["max_penetration_m"], rel=0.02)
    heads = (tmp_path / "history.csv").read_text().splitlines()[0].split(",")
    assert {"penetration_m", "indenter_force_N", "contact_length_m"} <= set(heads)
    for name in indentation_figures.FIGURES:  # PNG and PDF, cleared by --force
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
        assert (tmp_path / f"{name}.pdf").read_bytes()[:5] == b"%PDF-"
        assert f"{name}.png" in runner.OUTPUTS and f"{name}.pdf" in runner.OUTPUTS
    json.loads((tmp_path / "columns.json").read_text())  # self-describing, as every test


def test_indentation_resumes_bitwise(tmp_path):
    sc = schema.load(SCENARIOS / "indentation.toml", SMALL)
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    runner.run(sc, ref, progress=False)
    with pytest.raises(runner.RunInterruptedError):  # stopped while loading
        runner.run(sc, cut, progress=False, stop_after=6000)
    runner.resume(cut, progress=False)
    for name in ("history.csv", "breaks.csv", "summary.json"):
        assert (ref / name).read_bytes() == (cut / name).read_bytes(), name


def test_a_flat_punch_as_wide_as_the_sample_is_refused(tmp_path):
    sc = schema.load(SCENARIOS / "indentation.toml",
                     SMALL + ["indenter.shape='flat'", "indenter.size=0.03"])
    with pytest.raises(BondemInputError, match=r"indenter.size=0.03: the flat punch must "
                                               r"be narrower than the sample"):
        runner.run(sc, tmp_path, progress=False)
