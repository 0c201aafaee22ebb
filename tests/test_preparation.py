"""Sample preparation like a run (issue 17, point 3) and the packing cache (issue 18): a
cached or resumed packing gives bitwise the run a fresh one gives, a compaction killed with
SIGKILL resumes, an impossible sample is refused before bonding with its cause, and
``bondem check`` validates against the machine and estimates the cost."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from bondem import BondemInputError
from bondem.cli import main as cli
from bondem.generation import Packing
from bondem.scenarios import estimate, lab, preparation, runner, schema

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
# ~180 disks, a short strain: a few seconds a run
SMALL = ["sample.width=0.012", "sample.height=0.024", "output.every=250",
         "output.vtk_every=0", "output.plots=false", "loading.max_strain=0.0015"]


def events(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "run.log").read_text().splitlines()]


def test_a_cached_packing_gives_bitwise_the_run_a_fresh_one_gives(tmp_path):
    sc = schema.load(SCENARIOS / "uniaxial.toml", SMALL)
    cache = tmp_path / "packings"
    runner.run(sc, tmp_path / "fresh", progress=False)
    runner.run(sc, tmp_path / "stored", progress=False, packings=cache)
    # another test on the same [sample], contact law and seed: the same packing
    other = schema.load(SCENARIOS / "uniaxial.toml", SMALL + ["bond.fn_c=150.0"])
    assert preparation.packing_key(other) == preparation.packing_key(sc)
    runner.run(sc, tmp_path / "cached", progress=False, packings=cache)
    sources = [next(e["source"] for e in events(tmp_path / d) if e["event"] == "prepared")
               for d in ("fresh", "stored", "cached")]
    assert sources == ["compacted", "compacted", "cache"]
    assert len(list(cache.glob("*.json"))) == 1
    for name in ("history.csv", "breaks.csv", "summary.json", "packing.csv"):
        ref = (tmp_path / "fresh" / name).read_bytes()
        assert ref == (tmp_path / "cached" / name).read_bytes(), name
    # what the key holds: the sample, the compaction's contact law, the seed, the domain
    for change in ("seed=2", "sample.compaction_pressure=1e5", "contact.kn=2e8",
                   "test='brazilian'", "test='periodic_biaxial'"):
        assert preparation.packing_key(schema.load(SCENARIOS / "uniaxial.toml",
                                                   SMALL + [change])) != \
            preparation.packing_key(sc), change
    for same in ("contact.friction=0.3", "test='tension'", "loading.strain_rate=0.5",
                 "threads=1"):
        assert preparation.packing_key(schema.load(SCENARIOS / "uniaxial.toml",
                                                   SMALL + [same])) == \
            preparation.packing_key(sc), same
    # the packing file is exact: read back, the same floats
    got, rng = preparation.read(cache, preparation.packing_key(sc))
    a = np.loadtxt(tmp_path / "fresh" / "packing.csv", delimiter=",", skiprows=1)
    assert np.array_equal(got.x, a[:, :2]) and np.array_equal(got.radius, a[:, 2])


@pytest.mark.parametrize("name", ["uniaxial", "periodic_biaxial"])
def test_an_interrupted_compaction_resumes_bitwise(tmp_path, name):
    """Walls and cell: stopped twice (a checkpoint each time), resumed, the same packing
    and generator as one uninterrupted compaction."""
    over = ["sample.width=0.01", "sample.height=0.01", "output.checkpoint_every=1000"]
    sc = schema.load(SCENARIOS / f"{name}.toml", over)
    contact = lab.contact_model(sc)
    ref = preparation.prepare(sc, contact)
    calls = {"n": 0}

    def stop_at(k):
        def should_stop():
            calls["n"] += 1
            return calls["n"] == k
        return should_stop

    out = tmp_path / "run"
    assert preparation.prepare(sc, contact, out, should_stop=stop_at(3)) is None
    assert preparation.prepare(sc, contact, out, should_stop=stop_at(6)) is None
    got = preparation.prepare(sc, contact, out)
    assert got.source == "resumed"
    assert np.array_equal(got.packing.x, ref.packing.x)
    assert got.packing.steps == ref.packing.steps and got.packing.pressure == ref.packing.pressure
    assert got.rng.random() == ref.rng.random()


def test_a_compaction_killed_by_sigkill_resumes_with_bondem_resume(tmp_path):
    over = SMALL + ["output.checkpoint_every=1000"]
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "bondem.cli", "run", str(SCENARIOS / "uniaxial.toml"),
           "--out", str(out), "--no-progress"] + [a for o in over for a in ("--set", o)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "NUMBA_NUM_THREADS": "1"})
    ck = out / preparation.CHECKPOINT
    t0 = time.monotonic()
    while not ck.exists() and proc.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    assert ck.exists(), proc.stderr.read().decode() if proc.poll() is not None else "timeout"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / runner.CHECKPOINT).exists()  # killed while compacting
    s = runner.resume(out, progress=False)
    assert s["status"] == "finished"
    assert [e["source"] for e in events(out) if e["event"] == "prepared"] == ["resumed"]
    assert not ck.exists()  # the run's own checkpoint replaced it
    ref = tmp_path / "ref"
    runner.run(schema.load(SCENARIOS / "uniaxial.toml", over), ref, progress=False)
    for name in ("packing.csv", "history.csv", "breaks.csv"):
        assert (ref / name).read_bytes() == (out / name).read_bytes(), name


def test_an_impossible_sample_is_refused_before_bonding_with_its_cause(tmp_path):
    # Hertz disks 1 m thick at E = 1e7 Pa under 2e5 Pa: overlaps of the order of the radius
    sc = schema.load(SCENARIOS / "uniaxial.toml",
                     SMALL + ["contact.law='hertz'", "contact.young=1e7",
                              "contact.poisson=0.3"])
    with pytest.raises(BondemInputError, match=r"overlaps beyond 10% of the radii.*"
                       r"contact\.young = 1e\+07 Pa.*too low.*compaction_pressure"):
        runner.run(sc, tmp_path / "run", progress=False)
    assert not (tmp_path / "run" / runner.CHECKPOINT).exists()  # nothing was bonded
    r = np.full(4, 1e-3)
    bad = Packing(x=np.zeros((4, 2)), radius=r, box=(0, 1e-3, 0, 1e-3), pressure=2e5,
                  porosity=-0.5, coordination=6.0, stages=1, steps=1,
                  info={"max_overlap": 0.6, "unbalanced_force_ratio": 1e-3})
    with pytest.raises(BondemInputError, match=r"porosity -0\.500 is not in \(0, 1\)"):
        preparation.check(bad, sc)
    bad.porosity = 0.2
    with pytest.raises(BondemInputError, match=r"largest overlap is 60\.0%"):
        preparation.check(bad, sc)
    bad.info["max_overlap"] = 0.01
    bad.info["unbalanced_force_ratio"] = 0.5
    with pytest.raises(BondemInputError, match="not in equilibrium"):
        preparation.check(bad, sc)


def test_check_validates_threads_and_estimates_the_run(tmp_path, capsys):
    f = SCENARIOS / "uniaxial.toml"
    assert cli(["check", str(f), "--set", "threads=100000"]) == 2
    assert "threads=100000: this machine runs numba with at most" in capsys.readouterr().err
    over = SMALL + ["loading.stop_drop=0.99", "loading.max_strain=0.001"]
    assert cli(["check", str(f)] + [a for o in over for a in ("--set", o)]) == 0
    text = capsys.readouterr().out
    assert "valid (uniaxial test)" in text and "up to" in text and "ns a bonded disk-step" in text
    sc = schema.load(f, over)
    e = estimate.estimate(sc)
    s = runner.run(sc, tmp_path / "run", progress=False)
    # the disk count follows the generator's own rule: exact
    assert e["disks"] == s["n_particles"]
    # the step from the smallest drawn disk (the sample's smallest may be a little larger)
    assert 0.9 * s["dt_s"] <= e["dt_s"] <= s["dt_s"]
    # a run that goes to max_strain: its loading steps are the estimate's bound, to 5 %
    # (the sample's dt and the rounding of the last control period)
    assert s["final_strain"] >= 0.001
    loading = s["steps"]
    assert 0.95 * e["loading_steps_at_most"] <= loading <= 1.05 * e["loading_steps_at_most"]
    # the compaction is a rule of thumb (1.1-1.3 times the growth phase): within 40 %
    comp = s["sample"]["compaction_steps"]
    assert 0.6 * comp <= e["compaction_steps"] <= 1.4 * comp, (e["compaction_steps"], comp)
