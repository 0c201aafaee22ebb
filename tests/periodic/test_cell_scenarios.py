"""The periodic laboratory tests (issue 16 c): ``periodic_biaxial`` and ``simple_shear`` run
from their scenario files, their outputs open, and a resumed run is bitwise the same."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import meshio
import numpy as np
import pytest

from bondem.scenarios import columns, runner, schema

SCENARIOS = Path(__file__).resolve().parents[2] / "examples" / "scenarios"
# ~100 disks (the cell stays over 3 search reaches wide), a short test: seconds each
SMALL = ["sample.width=0.016", "sample.height=0.016", "output.every=250",
         "output.vtk_every=1000", "output.checkpoint_every=1000"]


def _history(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(path.open()))
    # the file's headers carry units (axial_stress_Pa): read under the record names
    return {columns.internal_name(k): np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("test,extra", [
    ("periodic_biaxial", ["loading.max_strain=0.004"]),
    ("simple_shear", ["loading.max_strain=0.02"]),
])
def test_periodic_scenario_runs_and_its_outputs_open(tmp_path, test, extra):
    sc = schema.load(SCENARIOS / f"{test}.toml", SMALL + extra)
    s = runner.run(sc, tmp_path, progress=False)
    assert s["status"] == "finished" and s["test"] == test
    h = _history(tmp_path / "history.csv")
    assert h["axial_strain"][-1] >= sc.loading.max_strain or s["broken_fraction"] > 0
    sigma = sc.loading.confining_stress
    held = h["lateral_stress"] if test == "periodic_biaxial" else h["normal_stress"]
    # the servo holds the confinement within 0.5 % until the first break (measured 0.1 %
    # but on the first rows, in the ramp), and within 10 % through the break events up to
    # the peak (~100 bonded disks: one break is a large event; the 1 % through the events
    # is test_servo.py's, on 400 disks)
    pre = (h["axial_strain"] > 1e-4) & (h["axial_strain"] <= s["strain_at_peak"])
    intact = pre & (h["broken"] == 0)
    assert intact.sum() >= 3 and np.abs(held[intact] / sigma - 1.0).max() < 0.005
    assert np.abs(held[pre] / sigma - 1.0).max() < 0.10
    assert s["peak_stress_Pa"] > 0.2 * sigma  # the sample carried load
    if test == "simple_shear":
        assert s["stress_ratio_at_peak"] > 0.2
        assert s["shear_modulus_Pa"] > 0
        # ε_xx = 0: the area changes with the height alone, ε_v = -ε_yy (to round-off)
        assert np.abs(h["volumetric_strain"] + h["lateral_strain"]).max() < 1e-12
        assert np.abs(h["lateral_strain"]).max() > 1e-5  # ... which moved (dilatancy)
    else:
        assert s["peak_deviator_Pa"] > 0 and s["young_modulus_Pa"] > 0
    for png in ("stress_strain.png", "broken_bonds.png", "sample.png"):
        assert (tmp_path / png).stat().st_size > 10_000
    # VTK: the particles with the images of those across the sides, the cell's outline
    vtk = tmp_path / "vtk"
    mesh = meshio.read(sorted(vtk.glob("particles_*.vtu"))[-1])
    image = mesh.point_data["image"]
    assert (image == 0).sum() == s["n_particles"] and (image == 1).sum() > 0
    ids = mesh.point_data["id"]
    assert set(ids[image == 1]) <= set(ids[image == 0])
    outline = meshio.read(sorted(vtk.glob("cell_*.vtu"))[-1])
    assert outline.points.shape == (4, 3) and len(outline.cells[0].data) == 4
    bonds = meshio.read(sorted(vtk.glob("bonds_*.vtu"))[-1])
    seg = bonds.points[bonds.cells[0].data]
    length = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1)
    assert length.max() < 0.25 * sc.sample.width  # to the nearest image: never across
    assert (vtk / "sample_cell.pvd").exists()


def test_periodic_run_resumes_bitwise_with_its_servo(tmp_path):
    """The cell (h, L, F), the servo's state (its integral terms) and the image codes are
    in the checkpoint: a run stopped and resumed twice ends bitwise as one that was not."""
    sc = schema.load(SCENARIOS / "periodic_biaxial.toml",
                     SMALL + ["loading.max_strain=0.003", "output.checkpoint_every=750",
                              "output.vtk_every=0", "output.plots=false"])
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    runner.run(sc, ref, progress=False)
    with pytest.raises(runner.RunInterruptedError):
        runner.run(sc, cut, progress=False, stop_after=1500)
    with pytest.raises(runner.RunInterruptedError):
        runner.resume(cut, progress=False, stop_after=750)
    runner.resume(cut, progress=False)
    for name in ("history.csv", "breaks.csv", "summary.json"):
        assert (ref / name).read_bytes() == (cut / name).read_bytes(), name
    a, b = np.load(ref / "checkpoint.npz"), np.load(cut / "checkpoint.npz")
    for k in a.files:
        assert a[k].tobytes() == b[k].tobytes(), k
    summary = json.loads((ref / "summary.json").read_text())
    assert summary["steps"] > 3000
