"""Faults of a scenario run: signals and ``kill -9`` on a real ``bondem run``, blow-ups
injected into a run, comparable outputs, and determinism across thread counts.

* Signals: a ``bondem run`` subprocess (204 disks, 415 bonds, ~9500 steps, ~35 bond breaks)
  gets SIGTERM or SIGINT once its first periodic checkpoint is on disk (the folder is
  polled); it must exit with 128 + signal, say "interrupted" in summary.json and leave a
  readable checkpoint; ``bondem resume`` finishes the run, and every result (history,
  breaks, summary, VTK series and frames, the final checkpoint's arrays) is bitwise that of
  an uninterrupted run.
* ``kill -9``: the run is killed as soon as an atomic write is in progress (a temporary
  file appears: a checkpoint, a VTK frame, a table being written) or else after a periodic
  checkpoint; killed again during its resume; then resumed to the end. After each kill
  every file in the folder parses (strict JSON, CSV, the checkpoint, VTK XML), the
  checkpoint is the last periodic one (nothing older: at most the steps since it are lost);
  the resume removes the temporaries a kill left, and the result is bitwise that of an
  uninterrupted run.
* Blow-ups: each of the symptoms ``bondem.health.check`` detects (a NaN in the state, an
  overlap beyond the limit, kinetic energy without a source) and the engine's own BLOWUP
  status (an absurd displacement inside a chunk) is provoked in an in-process scenario run.
  The faults are injected by wrapping ``bondem.scenarios.lab.control`` (called before every
  chunk, with the simulation) with pytest's monkeypatch; from chunk ``AT`` on it
    - ``nan``: makes the next chunk return a NaN torque on one particle (a faulty kernel);
    - ``overlap``: drives the top platen at 200 m/s, ~10^5 x its speed (a unit error):
      disks are crushed into each other within a chunk;
    - ``energy``: multiplies the velocities by 1000 once (a corrupted state);
    - ``dt_mild``: sets the safety factor to 1.2 (dt 1.2 x the critical step): the
      integration is unstable and makes energy, which the dashpots dissipate;
    - ``dt_huge``: sets the safety factor to 5: a disk jumps absurdly far within the chunk
      (the engine stops; ``health.diagnose`` names the particles);
    - ``kick``: gives one disk 10^5 m/s: the same engine path, with a known culprit.
  Each must stop the run with ``BlowUpError`` whose message names the step, the particles
  and the likely cause, write a strict summary.json ("blown_up" and the message), keep the
  history and breaks up to the last good chunk and the last good checkpoint, from which the
  run then resumes (fault removed) to a result bitwise equal to the run that never failed.
  Through the CLI the exit code is 3 with the message and no traceback. ``health.check``
  and ``health.diagnose`` are also tried on a loaded checkpoint, corrupting each state
  array, a bond and a position behind a wall.
* A kill while the final outputs are written (after the final checkpoint, before
  summary.json): the resume writes them again without stepping past the end.
* Comparable outputs: two identical runs give byte-identical results (scenario, history,
  breaks, summary, every VTK file, the checkpoint's arrays); run.log differs and holds the
  machine facts (dates, host, wall time, speed), the results hold none of them.
* Threads: the same scenario on 1 and 2 threads gives bitwise-identical results.
"""

from __future__ import annotations

import csv
import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import numba
import numpy as np
import pytest

from bondem import health
from bondem.cli import main as cli
from bondem.io import checkpoint
from bondem.io.atomic import stale_temporaries
from bondem.scenarios import lab, runner, schema
from bondem.simulation import Simulation

ROOT = Path(__file__).resolve().parents[2]
UNIAXIAL = ROOT / "examples" / "scenarios" / "uniaxial.toml"
# the subprocess runs: 204 disks, 415 bonds; ~3 s; the run ends on the post-peak drop. One
# thread: so few disks gain nothing from two, which on a loaded 2-core machine can cost 10 x
# (the thread count does not change results: test_results_do_not_depend_on_the_thread_count)
CLI = ["sample.width=0.016", "sample.height=0.032", "output.every=250",
       "output.vtk_every=1000", "output.checkpoint_every=1000", "loading.max_strain=0.004",
       "output.plots=false", "threads=1"]
# the in-process runs (as tests/test_scenarios.py): 115 disks, 5750 steps, ~1 s
SMALL = ["sample.width=0.012", "sample.height=0.024", "output.every=250",
         "output.vtk_every=500", "output.checkpoint_every=1000", "loading.max_strain=0.0015",
         "output.plots=false", "threads=1"]
EVERY, CK_EVERY = 250, 1000
DEADLINE = 600.0  # s: generous, for a cold numba cache on a loaded machine
RESULTS = ["scenario.json", "history.csv", "breaks.csv", "summary.json"]


# ------------------------------------------------------------------ helpers
def strict_json(path: Path):
    def refuse(c):
        raise ValueError(f"{path}: non-standard JSON constant {c}")
    return json.loads(path.read_text(), parse_constant=refuse)


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows, f"{path}: empty"
    for r in rows[1:]:
        assert len(r) == len(rows[0]), f"{path}: ragged row {r}"
    return [dict(zip(rows[0], r, strict=True)) for r in rows[1:]]


def history_steps(out: Path) -> list[int]:
    return [int(float(r["step"])) for r in read_csv(out / "history.csv")]


def assert_readable(out: Path) -> list[Path]:
    """Every file of a run folder parses; returns the temporaries of interrupted atomic
    writes (a kill -9 may leave them; they are not results)."""
    temps = stale_temporaries(out) + stale_temporaries(out / "vtk")
    for p in sorted(out.rglob("*")):
        if p.is_dir() or p in temps:
            continue
        if p.suffix == ".json":
            strict_json(p)
        elif p.suffix == ".csv":
            read_csv(p)
        elif p.suffix == ".npz":
            checkpoint.load(p)
        elif p.suffix == ".pvd":
            for d in ET.parse(p).getroot().iter("DataSet"):
                assert (p.parent / d.get("file")).exists(), (p, d.get("file"))
        elif p.suffix == ".vtu":  # every frame, those with no cells too
            meshio.read(p)
        elif p.suffix == ".npy":
            np.load(p)
        elif p.suffix == ".pdf":
            data = p.read_bytes()
            assert data.startswith(b"%PDF") and data.rstrip().endswith(b"%%EOF"), p
        elif p.name == "run.log":
            for line in p.read_text().splitlines():
                json.loads(line)
        elif p.name == ".bondem-run.lock":  # the run lock (fcntl.flock): empty
            assert p.read_bytes() == b"", p
        else:
            raise AssertionError(f"unexpected file {p}")
    return temps


def result_files(out: Path) -> list[str]:
    vtk = sorted(f"vtk/{p.name}" for p in (out / "vtk").iterdir()) if (out / "vtk").exists() \
        else []
    return RESULTS + vtk


def assert_identical(ref: Path, out: Path, ignore_threads: bool = False) -> int:
    """The results of two runs are bitwise equal; returns the number of files compared."""
    assert sorted(p.name for p in ref.iterdir()) == sorted(p.name for p in out.iterdir())
    names = result_files(ref)
    assert names == result_files(out)
    for name in names:
        a, b = (ref / name).read_bytes(), (out / name).read_bytes()
        if ignore_threads and name in ("scenario.json", "summary.json"):
            a, b = (_without_threads(json.loads(x)) for x in (a, b))
        assert a == b, name
    with np.load(ref / "checkpoint.npz") as za, np.load(out / "checkpoint.npz") as zb:
        assert sorted(za.files) == sorted(zb.files)
        for k in za.files:  # bitwise, NaN included
            a, b = za[k], zb[k]
            if ignore_threads and k == "manifest":
                a, b = (_without_threads(json.loads(x.tobytes())) for x in (a, b))
                assert a == b
                continue
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), k
    return len(names) + 1


def _without_threads(doc):
    """A JSON document with the thread count (a setting that must not matter) removed."""
    if isinstance(doc, dict):
        return {k: _without_threads(v) for k, v in doc.items() if k != "threads"}
    if isinstance(doc, list):
        return [_without_threads(v) for v in doc]
    return doc


def checkpoint_step(out: Path) -> int:
    """Step of the checkpoint on disk (-1: none yet); reads the manifest only."""
    try:
        with np.load(out / "checkpoint.npz") as z:
            return int(json.loads(z["manifest"].tobytes())["simulation"]["state"]["step"])
    except FileNotFoundError:
        return -1


def start(args: list[str], out: Path) -> subprocess.Popen:
    """``bondem ARGS --no-progress`` in a subprocess; its output goes to ``proc.log``."""
    log = out.parent / f"{args[0]}-{next(_LOGS)}.txt"
    with log.open("w") as f:
        proc = subprocess.Popen([sys.executable, "-m", "bondem.cli", *args, "--no-progress"],
                                stdout=f, stderr=subprocess.STDOUT, cwd=ROOT)
    proc.log = log  # type: ignore[attr-defined]
    return proc


_LOGS = itertools.count()


def cli_run(out: Path) -> subprocess.Popen:
    sets = [a for s in CLI for a in ("--set", s)]
    return start(["run", str(UNIAXIAL), "--out", str(out), *sets], out)


def wait_until(proc: subprocess.Popen, ready, what: str) -> None:
    t0 = time.monotonic()
    while not ready():
        if proc.poll() is not None:
            pytest.fail(f"the run ended (rc {proc.returncode}) before {what}:\n"
                        + proc.log.read_text())
        if time.monotonic() - t0 > DEADLINE:
            proc.kill()
            pytest.fail(f"timed out waiting for {what}")
        time.sleep(0.001)


def finish(proc: subprocess.Popen) -> int:
    return proc.wait(timeout=DEADLINE)


@pytest.fixture(scope="module")
def reference_cli(tmp_path_factory) -> Path:
    """The uninterrupted run of the subprocess scenario (in-process: same code, same result;
    it also warms numba's cache for the subprocesses)."""
    out = tmp_path_factory.mktemp("ref_cli")
    s = runner.run(schema.load(UNIAXIAL, CLI), out, progress=False)
    assert s["status"] == "finished" and s["steps"] > 5 * CK_EVERY
    assert sum(s["broken_bonds_by_mode"].values()) > 0  # breaks.csv is not empty
    return out


@pytest.fixture(scope="module")
def reference_small(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ref_small")
    runner.run(schema.load(UNIAXIAL, SMALL), out, progress=False)
    return out


# ------------------------------------------------------------------ signals
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_writes_a_checkpoint_and_resume_is_bitwise(tmp_path, reference_cli, sig):
    out = tmp_path / "run"
    proc = cli_run(out)
    wait_until(proc, lambda: checkpoint_step(out) >= CK_EVERY, "the first periodic checkpoint")
    proc.send_signal(sig)
    rc = finish(proc)
    text = proc.log.read_text()
    assert rc == 128 + sig, text
    assert f"bondem resume {out}" in text and "Traceback" not in text
    s = strict_json(out / "summary.json")
    assert s["status"] == "interrupted"
    sim, _ = checkpoint.load(out / "checkpoint.npz")
    assert sim.step == s["steps"] >= CK_EVERY
    assert history_steps(out)[-1] == sim.step  # the outputs are flushed up to the stop
    assert s["steps"] < strict_json(reference_cli / "summary.json")["steps"]  # mid-run
    assert not assert_readable(out)
    resumed = start(["resume", str(out)], out)
    assert finish(resumed) == 0, resumed.log.read_text()
    assert assert_identical(reference_cli, out) >= 10


def test_kill_9_loses_at_most_the_steps_since_the_last_checkpoint(tmp_path, reference_cli):
    out = tmp_path / "run"
    report = []
    proc = cli_run(out)
    last_good = -1
    for kill in range(2):
        seen = [max(checkpoint_step(out), last_good)]
        # the first kill aims at a checkpoint being written, the second at any write
        aim = ".checkpoint.npz." if kill == 0 else "."

        def writing_or_later(seen=seen, last_good=last_good, aim=aim):
            """A write in progress once this process has a checkpoint, or else (a write
            lasts a few ms: the poll may miss it) two periodic checkpoints later."""
            s = checkpoint_step(out)
            seen[0] = max(seen[0], s)
            if s < 0 or s <= last_good:
                return False
            temps = stale_temporaries(out) + stale_temporaries(out / "vtk")
            return any(t.name.startswith(aim) for t in temps) \
                or s >= last_good + 2 * CK_EVERY
        wait_until(proc, writing_or_later, f"kill {kill}: a write in progress")
        proc.kill()
        assert finish(proc) == -signal.SIGKILL
        temps = assert_readable(out)  # nothing corrupt; temporaries are not results
        step = checkpoint_step(out)
        # the checkpoint is the last one written before the kill: never an older one
        assert step >= seen[0] and step % CK_EVERY == 0
        h = history_steps(out) if (out / "history.csv").exists() else [0]
        assert step <= h[-1] <= step + CK_EVERY  # tables: written just before a checkpoint
        report.append((kill, step, [p.name for p in temps]))
        last_good = step
        proc = start(["resume", str(out)], out)
    assert finish(proc) == 0, proc.log.read_text()
    assert not stale_temporaries(out) and not stale_temporaries(out / "vtk")
    assert assert_identical(reference_cli, out) >= 10
    print("kill -9 (kill, checkpoint step, temporaries left):", report)


# ------------------------------------------------------------------ blow-ups
AT = 6  # the fault hits chunk 6 (steps 1500-1750): the last good step is 1500, the last
# good checkpoint 1000


def _nan(sim, k):
    if k == AT:
        def run_once(steps):  # the next chunk's kernel "returns" a NaN torque on disk 17
            del sim.run
            Simulation.run(sim, steps)
            sim.particles.torque[17] = np.nan
        sim.run = run_once


_nan.at_end = True  # the torque is an output: the next period would recompute it


def _overlap(sim, k):
    if k >= AT:
        sim.walls[1].set_velocity((0.0, -200.0))


def _energy(sim, k):
    if k == AT:
        sim.particles.v *= 1e3


def _safety(factor):
    def fault(sim, k):
        if k >= AT:
            sim.safety = factor
    return fault


def _kick(sim, k):
    if k == AT:
        sim.particles.v[7] = (1e5, 0.0)


FAULTS = {  # name: (fault, text in the message, particles that must be named)
    "nan": (_nan, "NaN or Inf in the state of particles", [17]),
    "overlap": (_overlap, "overlap|behind wall", []),  # whichever the platen makes first
    "energy": (_energy, "grew without a source", []),
    "dt_mild": (_safety(1.2), "grew without a source", []),
    "dt_huge": (_safety(5.0), "the run blew up", []),  # the engine's own message
    "kick": (_kick, "the run blew up", [7]),
}


def inject(monkeypatch, fault) -> None:
    real = lab.control
    count = [0]

    at_end = getattr(fault, "at_end", False)

    def control(sim, sc, lab_state, steps):  # called every loading.control_every steps
        real(sim, sc, lab_state, steps)
        # once per chunk k = step // EVERY: at its first control period, or at its last for
        # a fault that the following periods would overwrite (an output array)
        edge = (count[0] + steps) % EVERY == 0 if at_end else count[0] % EVERY == 0
        if edge:
            fault(sim, count[0] // EVERY)
        count[0] += steps
    monkeypatch.setattr(lab, "control", control)


@pytest.mark.parametrize("name", list(FAULTS))
def test_blow_up_stops_with_a_diagnosis_and_keeps_the_last_good_state(
        tmp_path, monkeypatch, reference_small, name):
    fault, symptom, culprits = FAULTS[name]
    sc = schema.load(UNIAXIAL, SMALL)
    inject(monkeypatch, fault)
    with pytest.raises(health.BlowUpError) as info:
        runner.run(sc, tmp_path, progress=False)
    err = info.value
    msg = str(err)
    good = AT * EVERY
    assert good <= err.step <= good + EVERY  # the engine stops inside the step after
    assert f"step {err.step}" in msg and re.search(symptom, msg)
    assert err.particles and str(err.particles) in msg
    assert set(culprits) <= set(err.particles)
    assert "x the critical step" in msg and "likely cause" in msg
    if name.startswith("dt"):
        assert {"dt_mild": "1.20", "dt_huge": "5.00"}[name] + " x the critical step" in msg
        assert "dt too large" in msg
    else:
        assert "0.20 x the critical step" in msg and "stiffness mismatch" in msg
    s = strict_json(tmp_path / "summary.json")
    assert s["status"] == "blown_up" and s["message"] == msg and s["steps"] == err.step
    steps = history_steps(tmp_path)
    assert steps == list(range(0, good + 1, EVERY))  # every row up to the last good chunk
    assert all(int(r["step"]) <= good for r in read_csv(tmp_path / "breaks.csv"))
    assert json.loads((tmp_path / "run.log").read_text().splitlines()[-1])["event"] \
        == "blown_up"
    assert not assert_readable(tmp_path)
    sim, _ = checkpoint.load(tmp_path / "checkpoint.npz")
    assert sim.step == good // CK_EVERY * CK_EVERY  # the last good checkpoint
    monkeypatch.undo()  # the fault is gone: resume finishes as if nothing had happened
    assert runner.resume(tmp_path, progress=False)["status"] == "finished"
    assert_identical(reference_small, tmp_path)


def test_cli_reports_a_blow_up_with_exit_code_3_and_no_traceback(tmp_path, monkeypatch,
                                                                 capsys):
    inject(monkeypatch, _safety(5.0))
    sets = [a for s in SMALL for a in ("--set", s)]
    code = cli(["run", str(UNIAXIAL), "--out", str(tmp_path), "--no-progress", *sets])
    err = capsys.readouterr().err
    assert code == 3, err
    assert "Traceback" not in err
    s = strict_json(tmp_path / "summary.json")
    assert s["status"] == "blown_up" and s["message"] in err
    assert f"step {s['steps']}" in err and "particles involved" in err
    assert "5.00 x the critical step" in err and "dt too large" in err
    assert "checkpoint" in err


def test_health_flags_each_symptom_on_a_plain_simulation(reference_small):
    """health.check on its own (no runner), from a good state: it passes, then each
    corruption is named, and diagnose() explains an engine error."""
    sim, extra = checkpoint.load(reference_small / "checkpoint.npz")
    ref = json.loads(extra["energy0"])
    health.check(sim, reference=ref)
    p = sim.particles
    for attr, index in (("x", (3, 1)), ("v", (4, 0)), ("force", (5, 1)), ("theta", 6),
                        ("omega", 7), ("torque", 8)):
        a = getattr(p, attr)
        old = a[index]
        a[index] = np.inf if attr == "x" else np.nan
        with pytest.raises(health.BlowUpError, match="NaN or Inf") as e:
            health.check(sim, reference=ref)
        assert e.value.particles == [index[0] if isinstance(index, tuple) else index]
        a[index] = old
    sim.bonds.state[2, 0] = np.nan
    with pytest.raises(health.BlowUpError, match=r"state of bonds \[2\]") as e:
        health.check(sim, reference=ref)
    assert e.value.particles == sorted([int(sim.bonds.i[2]), int(sim.bonds.j[2])])
    sim.bonds.state[2, 0] = 0.0
    y = p.x[9, 1]
    p.x[9, 1] = sim.walls[0].point[1] - p.radius[9]  # centre a radius behind the bottom platen
    with pytest.raises(health.BlowUpError, match="particle 9 overlaps wall 0 by 2.00"):
        health.check(sim, reference=ref)
    p.x[9, 1] = y
    err = health.diagnose(sim, FloatingPointError("step 1: the engine stopped"))
    assert isinstance(err, health.BlowUpError) and err.step == sim.step
    assert str(err).startswith("step 1: the engine stopped; particles involved")


# ------------------------------------------------------------------ comparable outputs
def test_two_runs_give_byte_identical_outputs_and_the_log_holds_the_machine_facts(
        tmp_path, reference_small):
    runner.run(schema.load(UNIAXIAL, SMALL), tmp_path, progress=False)
    assert assert_identical(reference_small, tmp_path) >= 10
    logs = [(d / "run.log").read_text() for d in (reference_small, tmp_path)]
    assert logs[0] != logs[1]  # wall time (and dates) differ
    events = [json.loads(line) for line in logs[1].splitlines()]
    assert [e["event"] for e in events] == ["start", "prepared", "finished"]
    assert all({"date", "host", "bondem"} <= set(e) for e in events)
    assert events[-1]["wall_s"] > 0 and events[-1]["particle_steps_per_s"] > 0
    # the wall time of each phase; the loading's steps/s leaves out compaction and compiling
    end = events[-1]
    phases = ("preparation_s", "bonding_s", "loading_s", "outputs_s")
    assert all(end[k] >= 0 for k in phases) and sum(end[k] for k in phases) <= end["wall_s"]
    assert events[1]["source"] == "compacted" and events[1]["wall_s"] == end["preparation_s"]
    results = "".join((tmp_path / n).read_text() for n in RESULTS)
    assert events[0]["host"] not in results and events[0]["date"][:10] not in results
    assert "wall" not in results and "per_s" not in results


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_results_do_not_depend_on_the_thread_count(tmp_path, reference_small):
    out = tmp_path / "threads2"  # the reference ran on one thread
    runner.run(schema.load(UNIAXIAL, SMALL + ["threads=2"]), out, progress=False)
    assert strict_json(reference_small / "scenario.json")["threads"] == 1
    assert strict_json(out / "scenario.json")["threads"] == 2
    assert_identical(reference_small, out, ignore_threads=True)


def test_resume_without_a_checkpoint_is_a_clear_error(tmp_path):
    from bondem import BondemInputError

    runner.run(schema.load(UNIAXIAL, SMALL + ["loading.max_strain=1e-5"]), tmp_path,
               progress=False)
    os.remove(tmp_path / "checkpoint.npz")
    (tmp_path / "summary.json").unlink()
    with pytest.raises(BondemInputError, match="no checkpoint.npz"):
        runner.resume(tmp_path, progress=False)


def test_killed_while_writing_the_final_outputs_resumes_without_running_on(
        tmp_path, monkeypatch, reference_small):
    """A kill after the final checkpoint but before summary.json: resume only writes the
    outputs again (the checkpoint is marked finished), it does not step past the end."""
    class Killed(BaseException):
        pass

    def killed(*args, **kwargs):
        raise Killed
    monkeypatch.setattr(runner.run_summary, "write", killed)  # dies in the final writes
    with pytest.raises(Killed):
        runner.run(schema.load(UNIAXIAL, SMALL), tmp_path, progress=False)
    assert not (tmp_path / "summary.json").exists()
    monkeypatch.undo()
    s = runner.resume(tmp_path, progress=False)
    assert s["status"] == "finished"
    assert_identical(reference_small, tmp_path)
