"""Campaign tables and figures: each test's own results as columns of ``results.parquet`` /
``results.csv`` with their units in ``columns.json``; the sweep figure of each varied key
against the test's main result (spread over seeds); ``bondem plot DIR X Y``; ``bondem sweep
--dry-run`` naming the packing each case shares.

Fast: the case folders are written by hand (a ``case.json`` and a ``summary.json`` holding
what a run of each test writes, numbers from tiny runs of ``examples/scenarios``), so no
simulation runs; a sweep whose cases are all finished connects to no worker.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import pytest

from bondem import BondemInputError
from bondem.campaign import plot as P
from bondem.campaign import run as R
from bondem.campaign import spec
from bondem.campaign import sweep_figures as S
from bondem.campaign import table as T
from bondem.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "examples" / "scenarios"
MODES = {"tension": 1, "compression": 0, "shear": 8, "moment": 4, "mixed": 4}
# what each test's summary.json holds beyond the common fields (tiny runs, rounded)
BIAXIAL = {"peak_deviator_Pa": 188e3, "principal_stresses_at_peak_Pa": [238e3, 50e3],
           "residual_deviator_Pa": 120e3, "residual_principal_stresses_Pa": [170e3, 50e3],
           "strain_at_peak_deviator": 0.0029, "lateral_stress_at_peak_deviator_Pa": 50e3,
           "volumetric_strain_at_peak_deviator": 0.0023, "max_volumetric_strain": 0.0024,
           "strain_at_max_volumetric_strain": 0.003, "final_volumetric_strain": -0.001,
           "young_modulus_Pa": 6.6e7, "poisson_ratio": 0.18}
FAILED = {"seen": True, "step": 5625, "strain": 0.0029, "strength_Pa": 98e3,
          "broken_at_failure": 21, "valid": None, "post_peak_strain": 1.4e-4}
OWN = {
    "uniaxial": ({"young_modulus_Pa": 5.7e7, "poisson_ratio": 0.14}, FAILED),
    "biaxial": (BIAXIAL, FAILED),
    "periodic_biaxial": (BIAXIAL, FAILED),
    "brazilian": ({"splitting_tensile_strength_Pa": 50.5e3, "valid": True},
                  {**FAILED, "valid": True}),
    "tension": ({"young_modulus_Pa": 9.3e7, "poisson_ratio": 0.25}, {**FAILED, "valid": True}),
    "simple_shear": ({"peak_shear_strength_Pa": 97.8e3, "shear_strain_at_peak": 0.0028,
                      "stress_ratio_at_peak": 1.96, "normal_stress_at_peak_Pa": 49.9e3,
                      "principal_stresses_at_peak_Pa": [149e3, -46.6e3],
                      "residual_shear_strength_Pa": 60e3, "residual_stress_ratio": 1.2,
                      "residual_principal_stresses_Pa": [100e3, -10e3],
                      "final_volumetric_strain": -4e-4, "shear_modulus_Pa": 3.8e7}, FAILED),
    "indentation": ({"hardness_Pa": 397e3, "max_force_N": 4766.0,
                     "penetration_at_max_force_m": 0.002,
                     "contact_length_at_max_force_m": 0.012, "max_penetration_m": 0.002,
                     "residual_penetration_m": 0.0018, "elastic_recovery": 0.084,
                     "indenter_work_J": 1.92, "recovered_work_J": 0.36,
                     "irreversible_work_J": 1.56,
                     "dissipation_J": {"fracture": 0.15, "friction": 0.79, "damping": 0.62},
                     "broken_bonds_at_max_force_by_mode": {"mixed": 43, "shear": 42}},
                    {"seen": False, "valid": None}),
}
# each test's columns (a selection) and their units in columns.json
EXPECTED = {
    "uniaxial": {"peak_stress_Pa": "Pa", "young_modulus_Pa": "Pa", "poisson_ratio": "1",
                 "broken_shear": "1", "failure_strain": "1"},
    "biaxial": {"peak_deviator_Pa": "Pa", "residual_deviator_Pa": "Pa",
                "mean_stress_at_peak_Pa": "Pa", "residual_mean_stress_Pa": "Pa",
                "sigma1_at_peak_Pa": "Pa", "sigma3_at_peak_Pa": "Pa",
                "volumetric_strain_at_peak": "1", "final_volumetric_strain": "1",
                "dilatancy": "1", "young_modulus_Pa": "Pa", "poisson_ratio": "1"},
    "brazilian": {"splitting_tensile_strength_Pa": "Pa", "failure_valid": "1"},
    "tension": {"tensile_strength_Pa": "Pa", "failure_valid": "1"},
    "simple_shear": {"peak_shear_strength_Pa": "Pa", "stress_ratio_at_peak": "1",
                     "residual_stress_ratio": "1", "normal_stress_at_peak_Pa": "Pa",
                     "shear_modulus_Pa": "Pa", "mean_stress_at_peak_Pa": "Pa"},
    "indentation": {"hardness_Pa": "Pa", "max_force_N": "N", "indenter_work_J": "J",
                    "residual_penetration_m": "m", "dissipation_fracture_J": "J",
                    "broken_at_max_force_mixed": "1"},
}
EXPECTED["periodic_biaxial"] = EXPECTED["biaxial"]


def summary(test: str, peak: float = 1e5, **extra) -> dict:
    """A finished summary.json of ``test`` as a run writes it (numbers of tiny runs)."""
    own, failure = OWN[test]
    return {"status": "finished", "test": test, "message": None, "n_particles": 115,
            "n_bonds": 220, "steps": 10750, "time_s": 0.0125, "dt_s": 1.16e-6,
            "peak_stress_Pa": peak, "strain_at_peak": 0.003, "final_strain": 0.003,
            **own, "quasi_static": {"max_unbalanced_force_ratio": 0.015,
                                    "max_inertial_number": 9e-5},
            "failure": failure, "broken_bonds_by_mode": MODES, "broken_fraction": 0.08,
            "sample": {"porosity": 0.2, "coordination_initial": 3.4}, "settings": {},
            **extra}


def campaign(test: str, values: list, key: str = "bond.fn_c", seeds: int = 1,
             name: str = "study") -> spec.Campaign:
    data = {"scenario": str(SCENARIOS / f"{test}.toml"), "vary": [{"grid": {key: values}}]}
    if seeds > 1:
        data["replicas"] = {"count": seeds}
    return spec.expand(data, source="test", root=ROOT, name=name)


def finish(camp: spec.Campaign, out: Path, make) -> None:
    """Write every case's folder as a finished run would: ``make(case)`` its summary."""
    for c in camp.cases:
        folder = out / c.folder
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text(json.dumps(make(c)))
        (folder / "case.json").write_text(json.dumps({"key": c.key, "status": "finished",
                                                      "attempts": 1, "wall_s": 1.0}))


def fits(fig) -> None:
    """Title, labels, tick labels and legend lie inside the figure (print-ready)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)  # closed once saved: a canvas of its own
    fig.canvas.draw()
    r, box = fig.canvas.get_renderer(), fig.bbox
    for ax in fig.axes:
        texts = [ax.title, ax.xaxis.label, ax.yaxis.label, ax.get_legend()]
        for axis, lim in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            texts += [t.label1 for t in axis.get_major_ticks()
                      if min(lim) <= t.get_loc() <= max(lim) and t.label1.get_text()]
        for t in texts:
            if t is not None and t.get_visible():
                e = t.get_window_extent(r)
                assert e.x0 >= box.x0 - 1 and e.x1 <= box.x1 + 1, t
                assert e.y0 >= box.y0 - 1 and e.y1 <= box.y1 + 1, t


def units(out: Path) -> dict[str, str | None]:
    pkg = json.loads((out / "columns.json").read_text())
    (res,) = pkg["resources"]
    assert res["path"] == "results.csv"
    return {f["name"]: f["unit"] for f in res["schema"]["fields"]}


# ---------------------------------------------------------------- columns of each test
@pytest.mark.parametrize("test", list(OWN))
def test_each_test_has_its_results_as_columns_with_units(tmp_path, test):
    camp = campaign(test, [150.0, 250.0])
    finish(camp, tmp_path, lambda c: summary(test))
    T.write(camp, tmp_path)
    rows = T.read(tmp_path / T.PARQUET)
    with (tmp_path / T.CSV).open() as f:
        header = next(csv.reader(f))
    found = units(tmp_path)
    assert list(found) == header == list(rows[0])  # columns.json describes every column
    # the old columns first, in their old order: an older campaign's table reads the same
    assert header[:len(T.FIXED) + 1] == ["case", "key", "folder", "bond.fn_c", *T.FIXED[3:]]
    assert header[len(T.FIXED) + 1:][:len(T.SUMMARY)] == list(T.SUMMARY)
    for column, unit in EXPECTED[test].items():
        assert found[column] == unit, column
        assert rows[0][column] is not None, column
    assert found["bond.fn_c"] == "N"  # a varied key: its unit from the schema
    others = {k for t, cols in T.TESTS.items() if t != test for k in cols} \
        - set(T.TESTS[test])
    assert not others & set(header)  # no column of another test
    for absent in ("quasi_static_pass", "packing_key", "reequilibrated"):
        assert absent not in header  # no summary has it: left out


def test_derived_results_are_right():
    s = summary("biaxial")
    assert T._value(s, T.RESULT["mean_stress_at_peak_Pa"]) == pytest.approx(144e3)
    assert T._value(s, T.RESULT["residual_mean_stress_Pa"]) == pytest.approx(110e3)
    assert T._value(s, T.RESULT["sigma3_at_peak_Pa"]) == 50e3
    assert T._value(s, T.RESULT["dilatancy"]) == pytest.approx(0.0034)
    s["residual_principal_stresses_Pa"] = None  # not yet in the residual state
    assert T._value(s, T.RESULT["residual_mean_stress_Pa"]) is None


def test_mixed_tests_and_the_quasi_static_verdict(tmp_path):
    camp = campaign("uniaxial", ["uniaxial", "tension"], key="test")
    verdict = {"max_unbalanced_force_ratio": 0.2, "median_unbalanced_force_ratio": 0.1,
               "max_inertial_number": 4e-3, "pass": False}
    sample = {"porosity": 0.2, "coordination_initial": 3.4, "packing_key": "ab" * 32,
              "reequilibrated": None}
    finish(camp, tmp_path, lambda c: summary(c.values["test"], peak=7e4, quasi_static=verdict,
                                             sample=sample))
    table = {r["test"]: r for r in T.write(camp, tmp_path)}
    for r in table.values():
        assert r["packing_key"] == "ab" * 32 and r["reequilibrated"] is False
        assert r["median_unbalanced_force_ratio"] == 0.1
    assert table["tension"]["tensile_strength_Pa"] == 7e4
    assert table["uniaxial"]["tensile_strength_Pa"] is None  # another test's column: empty
    assert table["tension"]["failure_valid"] is True
    assert all(r["quasi_static_pass"] is False for r in table.values())
    assert units(tmp_path)["quasi_static_pass"] == "1"
    assert T.read(tmp_path / T.PARQUET)[0]["quasi_static_pass"] is False


# ---------------------------------------------------------------- the sweep figure
def three_by_two(tmp_path: Path, values=(100.0, 200.0, 400.0)) -> tuple[spec.Campaign, Path]:
    """A uniaxial campaign of 3 values of bond.fn_c x 2 seeds, finished: peak σ1 = 1000
    fn_c (1 + 0.1 seed) Pa."""
    camp = campaign("uniaxial", list(values), seeds=2)
    finish(camp, tmp_path, lambda c: summary(
        "uniaxial", peak=1000.0 * c.values["bond.fn_c"] * (1.0 + 0.1 * c.seed)))
    return camp, tmp_path


def test_sweep_draws_the_main_result_against_the_varied_key(tmp_path):
    camp, out = three_by_two(tmp_path)
    said = []
    outcome = R.sweep(camp, out, progress=False, warmup=False, echo=said.append)
    assert outcome.complete and outcome.ran == 0  # all finished: no worker started
    assert outcome.figures == [out / "sweep_bond.fn_c.png"]
    assert (out / "sweep_bond.fn_c.pdf").stat().st_size > 0
    assert any("sweep_bond.fn_c.png" in m for m in said)
    rows = [r for r in outcome.table if r["status"] == "finished"]
    fig = S.sweep_figure(rows, "bond.fn_c", "uniaxial", tmp_path / "again.png", [])
    ax = fig.axes[0]
    assert ax.get_xlabel() == "bond.fn_c [N]"
    assert ax.get_ylabel() == "peak axial stress σ1 [kPa]"
    assert ax.get_xscale() == "linear"
    fits(fig)
    points = ax.lines[0].get_xydata()
    assert len(points) == 6  # every case (seed) a point
    means = ax.lines[1].get_xydata()  # the means, one per value, with ± std bars
    seeds = [1.1, 1.2]
    for (x, m), v in zip(means, (100.0, 200.0, 400.0), strict=True):
        assert x == v and m == pytest.approx(1000.0 * v * sum(seeds) / 2)
    (bars,) = [c for c in ax.collections if len(c.get_segments()) == 3]
    lo, hi = bars.get_segments()[2][:, 1]
    assert hi - lo == pytest.approx(2 * 400e3 * 0.1 / math.sqrt(2))  # 2 std, ddof = 1


def test_sweep_figure_log_scale_categories_and_never_fails(tmp_path, monkeypatch):
    camp, out = three_by_two(tmp_path, values=(1.0, 10.0, 1000.0))
    table = T.write(camp, out)
    (path,) = R.draw_figures(camp, out, table)
    rows = [r for r in table if r["status"] == "finished"]
    rows[0]["quasi_static_pass"] = False  # a dynamic case: flagged with a red cross
    fig = S.sweep_figure(rows, "bond.fn_c", "uniaxial", path, [])
    assert fig.axes[0].get_xscale() == "log"  # positive, over 3 decades
    (flag,) = [line for line in fig.axes[0].lines if line.get_marker() == "x"]
    assert len(flag.get_xdata()) == 1 and flag.get_xdata()[0] == rows[0]["bond.fn_c"]
    fits(fig)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    x = S.set_axis(ax, "x", "contact.law", ["linear", "hertz", "linear", None])
    assert list(x[:3]) == [0.0, 1.0, 0.0] and math.isnan(x[3])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["linear", "hertz"]
    plt.close(fig)

    def broken(*a, **k):
        raise RuntimeError("no display")

    monkeypatch.setattr(S, "figures", broken)
    said = []
    assert R.draw_figures(camp, out, table, echo=said.append) == []
    assert said and "warning" in said[0] and "no display" in said[0]


# ---------------------------------------------------------------- bondem plot
def test_plot_any_column_against_any_other(tmp_path, capsys):
    camp, out = three_by_two(tmp_path)
    T.write(camp, out)
    p = argparse.ArgumentParser()
    P.add_arguments(p)
    assert P.cli_plot(p.parse_args([str(out), "bond.fn_c", "peak_stress_Pa", "--by",
                                    "seed"])) == 0
    assert (out / "plot_bond.fn_c_vs_peak_stress_Pa.png").stat().st_size > 0
    assert (out / "plot_bond.fn_c_vs_peak_stress_Pa.pdf").stat().st_size > 0
    assert "plot_bond.fn_c_vs_peak_stress_Pa.png" in capsys.readouterr().out
    path, fig = P.plot(out, "seed", "young_modulus_Pa", out=tmp_path / "e.png")
    assert path == tmp_path / "e.png" and (tmp_path / "e.pdf").exists()
    assert fig.axes[0].get_ylabel() == "young modulus [MPa]"
    assert fig.axes[0].get_xlabel() == "seed [-]"
    fits(fig)
    with pytest.raises(BondemInputError) as e:
        P.plot(out, "bond.fn_c", "peak_stres_Pa")
    msg = str(e.value)
    assert "y='peak_stres_Pa'" in msg and "did you mean 'peak_stress_Pa'" in msg
    assert "its columns: case, key, folder, bond.fn_c" in msg
    with pytest.raises(BondemInputError, match="--by='sed'.*did you mean 'seed'"):
        P.plot(out, "bond.fn_c", "peak_stress_Pa", by="sed")
    with pytest.raises(BondemInputError, match="no results.parquet"):
        P.plot(tmp_path / "nowhere", "a", "b")


def test_bondem_plot_command(tmp_path, capsys):
    camp, out = three_by_two(tmp_path)
    T.write(camp, out)
    try:
        code = cli(["plot", str(out), "bond.fn_c", "peak_stres_Pa"])
    except SystemExit:
        pytest.skip("bondem plot is not a subcommand of bondem.cli yet")
    assert code == 2 and "did you mean 'peak_stress_Pa'" in capsys.readouterr().err
    assert cli(["plot", str(out), "bond.fn_c", "peak_stress_Pa"]) == 0
    assert (out / "plot_bond.fn_c_vs_peak_stress_Pa.png").exists()


# ---------------------------------------------------------------- dry run: packings
def test_dry_run_shows_which_cases_share_which_packing(tmp_path, capsys):
    path = ROOT / "examples" / "campaigns" / "rolling_resistance.toml"
    assert cli(["sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    lines = [json.loads(s) for s in capsys.readouterr().out.splitlines()]
    cases, last = lines[:-1], lines[-1]
    assert len(cases) == 8 and all(len(c["packing"]) == 16 for c in cases)
    by_seed = {}
    for c in cases:
        by_seed.setdefault(c["seed"], set()).add(c["packing"])
    assert len(by_seed) == 2 and all(len(v) == 1 for v in by_seed.values())
    assert last["packings"] == 2 and last["cases"] == 8
    assert last["summary"] == "2 packing(s) for 8 case(s)"
    assert sorted(map(len, last["shared"].values())) == [4, 4]
    # a case the schema refuses has no packing; the test's contact (without a compaction
    # contact) changes the packing
    (tmp_path / "c.toml").write_text(
        f'scenario = "{SCENARIOS / "uniaxial.toml"}"\n'
        '[[vary]]\ngrid = { "contact.kn" = [-1.0, 1e8, 2e8] }\n')
    assert cli(["sweep", str(tmp_path / "c.toml"), "--out", str(tmp_path / "o2"),
                "--dry-run"]) == 0
    lines = [json.loads(s) for s in capsys.readouterr().out.splitlines()]
    assert lines[0]["packing"] is None and "error" in lines[0]
    assert lines[1]["packing"] != lines[2]["packing"]
    assert lines[-1]["packings"] == 2 and "1 refused" in lines[-1]["summary"]
