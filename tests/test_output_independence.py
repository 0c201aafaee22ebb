"""Outputs never change the physics (issue #17, point 2): the history period, the VTK and
checkpoint periods change only what is written. The same scenario with different output
settings gives bitwise the same trajectory (a digest of the final particle state), the
same end step, the same peak and failure (tracked every control period, not read from the
sampled rows) and the same rows where both sample; an interruption in the middle of a
control period resumes bitwise."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from bondem import state
from bondem.io import checkpoint
from bondem.scenarios import runner, schema

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
# 115 disks, ~14 000 steps (the post-peak drop ends it): ~2 s a run
BASE = ["sample.width=0.012", "sample.height=0.024", "loading.max_strain=0.006",
        "output.plots=false", "threads=1"]
OUTPUTS = {  # (output.every, vtk_every, checkpoint_every): none a multiple of another
    "rows_250": ["output.every=250", "output.vtk_every=0", "output.checkpoint_every=1000"],
    "rows_50": ["output.every=50", "output.vtk_every=300", "output.checkpoint_every=0"],
    "rows_500": ["output.every=500", "output.vtk_every=0", "output.checkpoint_every=333"],
}


def history(path: Path) -> dict[int, list[str]]:
    rows = list(csv.reader(path.open()))
    return {int(float(r[0])): r for r in rows[1:]}


def final_state(out: Path) -> int:
    sim, _ = checkpoint.load(out / "checkpoint.npz")
    p = sim.particles
    return state.digest([p.x, p.v, p.theta, p.omega])


@pytest.fixture(scope="module")
def uniaxial_runs(tmp_path_factory) -> dict[str, tuple[Path, dict]]:
    runs = {}
    for name, outputs in OUTPUTS.items():
        out = tmp_path_factory.mktemp(name)
        runs[name] = out, runner.run(schema.load(SCENARIOS / "uniaxial.toml",
                                                 BASE + outputs), out, progress=False)
    return runs


def test_three_output_settings_give_the_same_trajectory_and_peak(uniaxial_runs):
    (ref, s_ref), *others = uniaxial_runs.values()
    h_ref = history(ref / "history.csv")
    assert s_ref["steps"] % 125 == 0  # the end is decided on control-period steps
    assert s_ref["failure"]["seen"]  # the peak and the first drop were passed
    for out, s in others:
        assert final_state(out) == final_state(ref)
        for key in ("steps", "peak_stress_Pa", "strain_at_peak", "failure",
                    "broken_bonds_by_mode", "young_modulus_Pa", "quasi_static"):
            assert s[key] == s_ref[key], key
        h = history(out / "history.csv")
        common = sorted(set(h) & set(h_ref))
        assert len(common) >= 5 and max(common) == s["steps"]  # a row at the last step too
        for step in common:
            assert h[step] == h_ref[step], step
    # the peak is not read from the rows: their maximum depends on the sampling (rows
    # every 50 steps also see the steps between two control periods), the peak does not
    row_max = {name: max(float(r[3]) for r in history(out / "history.csv").values())
               for name, (out, _) in uniaxial_runs.items()}
    assert len(set(row_max.values())) > 1
    assert row_max["rows_250"] <= s_ref["peak_stress_Pa"]  # rows on control steps
    assert row_max["rows_500"] <= s_ref["peak_stress_Pa"]


def test_an_interruption_inside_a_control_period_resumes_bitwise(tmp_path, uniaxial_runs):
    ref, s_ref = uniaxial_runs["rows_50"]
    sc = schema.load(SCENARIOS / "uniaxial.toml", BASE + OUTPUTS["rows_50"])
    with pytest.raises(runner.RunInterruptedError):
        runner.run(sc, tmp_path, progress=False, stop_after=1050)  # 1050 = 8.4 periods
    assert checkpoint.load(tmp_path / "checkpoint.npz")[0].step == 1050
    s = runner.resume(tmp_path, progress=False)
    assert final_state(tmp_path) == final_state(ref)
    assert s == s_ref
    assert (tmp_path / "history.csv").read_bytes() == (ref / "history.csv").read_bytes()


def test_the_biaxial_servo_does_not_depend_on_the_outputs(tmp_path):
    """The servo feeds back (wall velocities from the measured stress) and the loading
    starts when the consolidation is reached: both on control-period steps."""
    outs = []
    for k, outputs in enumerate([OUTPUTS["rows_250"], ["output.every=77",
                                                       "output.vtk_every=0",
                                                       "output.checkpoint_every=0"]]):
        out = tmp_path / str(k)
        sc = schema.load(SCENARIOS / "biaxial.toml",
                         BASE + outputs + ["loading.confining_stress=2e4",
                                           "loading.max_strain=0.002"])
        outs.append((out, runner.run(sc, out, progress=False)))
    (a, sa), (b, sb) = outs
    assert final_state(a) == final_state(b)
    for key in ("steps", "peak_stress_Pa", "peak_deviator_Pa", "max_volumetric_strain",
                "failure"):
        assert sa[key] == sb[key], key
    ha, hb = history(a / "history.csv"), history(b / "history.csv")
    assert min(ha) == min(hb)  # the loading started on the same step
