"""The examples run and write their figures (they are part of the documentation)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name,files", [
    ("glued_compression", ["stress_strain.png", "sample.png", "broken_bonds.png"]),
    ("tablet_compaction", ["tablet.png"]),
])
def test_example_writes_its_figures(tmp_path, name, files):
    load(name).main(tmp_path)
    for f in files:
        assert (tmp_path / f).stat().st_size > 10_000  # a real picture, not an empty file


def test_settle_pile_writes_results(tmp_path):
    import json

    run_demo = load("settle_pile").run_demo
    s = run_demo(tmp_path, n=300, steps=20_000, every=5_000)
    assert json.loads((tmp_path / "summary.json").read_text())["n_particles"] == 300
    assert (tmp_path / "history.csv").read_text().count("\n") == 6  # header + 5 rows
    assert (tmp_path / "pile.png").stat().st_size > 10_000
    # at 0.2 x the critical step, with the dashpot, slip and walls booked with the trapezoid
    # of the step's forces, the books close to 0.85 % of the work of gravity on this short
    # run (5.6 % when the dashpot took the end-of-step force alone, a first-order error)
    assert s["energy_balance_error_rel"] < 0.02
