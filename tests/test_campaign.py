"""Campaigns (``bondem sweep``): expansion of campaign files, case keys, and real sweeps on
a 2-worker Dask LocalCluster — the table, skipping finished cases, ``kill -9`` of the whole
process group and resume, failed and locked cases, one numba thread per worker.

The sweeps run ``python -m bondem.cli sweep`` in a subprocess: its workers are spawned
processes whose numba must load with ``NUMBA_NUM_THREADS=1``, which this test process (numba
loaded already) must not have in its own environment. A tiny case: about 50 disks, 3600
steps (about a second).
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bondem import BondemInputError
from bondem.campaign import spec
from bondem.campaign import table as T
from bondem.cli import main as cli

TINY = """
name = "tiny"
[set]
sample.width = 0.008
sample.height = 0.016
loading.max_strain = 0.001
output.vtk_every = 0
output.plots = false
output.checkpoint_every = 500
"""
FOUR = TINY + """
[[vary]]
grid = { "bond.fn_c" = [100.0, 200.0] }
[replicas]
count = 2
"""
IGNORED = ("wall_s", "attempts", "message")  # differ between a resumed and a straight run
QUICK = ("--no-warmup", "--dashboard", "none")  # the reference sweep has both


def campaign(folder: Path, text: str, name: str = "campaign.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def sweep_cmd(path: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "bondem.cli", "sweep", str(path), "--out", str(out),
            "--workers", "2", "--no-progress", *extra]


def sweep(path: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(sweep_cmd(path, out, *extra), capture_output=True, text=True,
                          timeout=300)


def records(out: Path) -> dict[str, dict]:
    found = {}
    for f in out.glob("cases/*/case.json"):
        try:
            found[f.parent.name] = json.loads(f.read_text())
        except (OSError, ValueError):  # being replaced right now
            pass
    return found


def comparable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in IGNORED} for r in rows]


# ---------------------------------------------------------------- campaign files
def test_campaign_file_expands_into_keyed_cases(tmp_path):
    text = TINY + """
[[vary]]
grid = { "bond.fn_c" = [100.0, 200], contact = { friction = [0.3, 0.6] } }
[[vary]]
zip = { "bond.ft_c" = [50.0, 60.0, 70.0], "bond.m_c" = [0.01, 0.02, 0.03] }
[replicas]
count = 2
"""
    camp = spec.load(campaign(tmp_path, text))
    assert len(camp.cases) == 2 * 2 * 3 * 2
    assert camp.varied == ["bond.fn_c", "contact.friction", "bond.ft_c", "bond.m_c"]
    c = camp.cases[0]
    assert c.values == {"bond.fn_c": 100.0, "contact.friction": 0.3, "bond.ft_c": 50.0,
                        "bond.m_c": 0.01, "seed": 1}
    assert [x.seed for x in camp.cases[:2]] == [1, 2] and camp.cases[1].replica == 1
    assert c.scenario["sample"]["width"] == 0.008 and c.scenario["threads"] is None
    assert len({x.key for x in camp.cases}) == len(camp.cases)
    # the key is the resolved scenario's: 200 and 200.0 are one value; keys that change no
    # result (output-only, threads) are not in it
    base = camp.base
    a = spec.resolve(base, {"bond.fn_c": 200})
    assert a.key == spec.resolve(base, {"bond.fn_c": 200.0}).key
    assert a.key == spec.resolve(base, {"bond.fn_c": 200.0, "output.vtk_every": 7,
                                        "output.plots": True}).key
    assert a.key != spec.resolve(base, {"bond.fn_c": 200.0, "output.every": 125}).key
    assert a.folder == f"cases/{a.key[:16]}"
    # the same file expands to the same keys
    assert [x.key for x in spec.load(tmp_path / "campaign.toml").cases] == \
        [x.key for x in camp.cases]


def test_sobol_and_latin_hypercube_draws_stay_in_their_bounds(tmp_path):
    text = TINY + """
[[vary]]
sobol = 8
bounds = { "bond.fn_c" = [50.0, 500.0], "contact.friction" = [0.1, 0.9] }
log = ["bond.fn_c"]
[[vary]]
lhs = 3
bounds = { "output.every" = [100, 400] }
seed = 4
"""
    camp = spec.load(campaign(tmp_path, text))
    assert len(camp.cases) == 24
    fn = [c.values["bond.fn_c"] for c in camp.cases]
    assert all(50.0 <= v <= 500.0 for v in fn) and len(set(fn)) == 8
    every = {c.values["output.every"] for c in camp.cases}
    assert len(every) == 3 and all(isinstance(v, int) and 100 <= v <= 400 for v in every)
    assert [c.key for c in spec.load(tmp_path / "campaign.toml").cases] == \
        [c.key for c in camp.cases]  # the draws are seeded


def test_explicit_cases_bad_values_and_duplicates(tmp_path):
    text = TINY + """
[[vary]]
cases = [{ "bond.fn_c" = 300.0 }, { "bond.fn_c" = -5.0 }, { bond = { fn_c = 300.0 } },
         { "bond.criterion" = "tension" }]
"""
    camp = spec.load(campaign(tmp_path, text))
    assert camp.duplicates == 1 and len(camp.cases) == 3
    bad = camp.cases[1]
    assert bad.scenario is None and "bond.fn_c=-5.0" in bad.error
    assert camp.cases[2].scenario["bond"]["criterion"] == "tension"


@pytest.mark.parametrize("text,expected", [
    ("[[vary]]\ngrid = { 'bond.strength' = [1.0] }",
     ["unknown scenario key 'bond.strength'", "allowed in [bond]", "fn_c"]),
    ("[set]\nsample.colour = 1", ["unknown scenario key 'sample.colour'"]),
    ("speed = 1", ["unknown key 'speed'", "vary"]),
    ("[[vary]]\nzip = { 'bond.fn_c' = [1.0, 2.0], 'bond.ft_c' = [1.0] }", ["one length"]),
    ("[[vary]]\nsobol = 4", ["bounds", "key = [low, high]"]),
    ("[[vary]]\nlhs = 4\nbounds = { 'bond.fn_c' = [5.0, 1.0] }", ["low < high"]),
    ("[[vary]]\ngrid = { 'bond.fn_c' = [1.0] }\nzip = { 'bond.ft_c' = [1.0] }",
     ["exactly one of"]),
    ("[[vary]]\ngrid = { threads = [1, 2] }", ["'threads' is the campaign's"]),
    ("[[vary]]\ngrid = { seed = [1, 2] }\n[replicas]\ncount = 2", ["'seed' is varied"]),
    ("scenario = 'missing.toml'", ["no such scenario file"]),
])
def test_campaign_errors_name_the_key(tmp_path, text, expected):
    with pytest.raises(BondemInputError) as e:
        spec.load(campaign(tmp_path, text))
    for t in expected:
        assert t in str(e.value)


def test_slurm_and_pbs_job_scripts(tmp_path, capsys):
    import psutil

    lo = next(n for n, addrs in psutil.net_if_addrs().items()
              if any(a.address == "127.0.0.1" for a in addrs))
    path = campaign(tmp_path, FOUR)
    code = cli(["sweep", str(path), "--out", str(tmp_path / "out"), "--cluster", "slurm",
                "--queue", "short", "--account", "geo42", "--walltime", "02:00:00",
                "--processes-per-job", "4", "--threads-per-worker", "2", "--interface", lo,
                "--print-job"])
    job = capsys.readouterr().out
    assert code == 0
    for line in ("#SBATCH -p short", "#SBATCH -A geo42", "#SBATCH -t 02:00:00",
                 "#SBATCH --cpus-per-task=8", "export NUMBA_NUM_THREADS=2",
                 "--nthreads 1", "--nworkers 4", "tls://SCHEDULER:8786",
                 f"--interface {lo}", "--protocol tls://", "--tls-key", "--no-dashboard"):
        assert line in job
    assert "0.0.0.0" not in job and "tcp://" not in job
    assert cli(["sweep", str(path), "--out", str(tmp_path / "out"), "--cluster", "pbs",
                "--interface", lo, "--print-job"]) == 0
    job = capsys.readouterr().out
    assert "#PBS -l select=1:ncpus=1" in job and "export NUMBA_NUM_THREADS=1" in job
    assert "--tls-cert" in job and "0.0.0.0" not in job


# ---------------------------------------------------------------- sweeps
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 4-case campaign run straight through: (campaign file, output folder, output)."""
    root = tmp_path_factory.mktemp("reference")
    path = campaign(root, FOUR)
    r = sweep(path, root / "out", "--dashboard", "127.0.0.1:0")
    assert r.returncode == 0, r.stdout + r.stderr
    return path, root / "out", r.stdout


def test_sweep_runs_four_cases_on_two_workers_then_none(reference):
    path, out, stdout = reference
    assert "4 to run" in stdout and "dashboard: http://127.0.0.1:" in stdout
    assert "2 worker(s)" in stdout and "numba threads per worker: 1" in stdout
    rows = T.read(out / T.PARQUET)
    assert len(rows) == 4
    camp = spec.load(path)
    assert [r["key"] for r in rows] == [c.key for c in camp.cases]
    assert [(r["bond.fn_c"], r["seed"], r["replica"]) for r in rows] == [
        (100.0, 1, 0), (100.0, 2, 1), (200.0, 1, 0), (200.0, 2, 1)]
    for r in rows:
        assert r["status"] == "finished" and r["wall_s"] > 0 and r["message"] is None
        assert r["n_particles"] > 20 and r["peak_stress_Pa"] > 0 and r["steps"] > 1000
        assert (out / r["folder"] / "summary.json").exists()
        assert (out / r["folder"] / "history.csv").exists()
    with (out / T.CSV).open() as f:
        as_csv = list(csv.DictReader(f))
    assert [float(r["peak_stress_Pa"]) for r in as_csv] == [r["peak_stress_Pa"] for r in rows]
    # one numba thread in every worker, as the worker itself saw it
    recs = records(out)
    assert len(recs) == 4
    for rec in recs.values():
        w = rec["worker"]
        assert w["numba_threads"] == 1 and w["numba_get_num_threads"] == 1
        assert w["NUMBA_NUM_THREADS"] == "1" and w["pid"] != os.getpid()
    # again: nothing runs, no case folder is touched
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("cases/*/*")}
    again = sweep(path, out)
    assert again.returncode == 0, again.stderr
    assert "0 to run" in again.stdout and "dashboard" not in again.stdout
    assert {p: p.stat().st_mtime_ns for p in out.glob("cases/*/*")} == stamps
    assert T.read(out / T.PARQUET) == rows


def test_campaign_killed_with_its_workers_completes_with_the_same_rows(reference, tmp_path):
    path, ref_out, _ = reference
    out = tmp_path / "out"
    with (tmp_path / "log").open("w") as log:
        p = subprocess.Popen(sweep_cmd(path, out, *QUICK), stdout=log,
                             stderr=subprocess.STDOUT, start_new_session=True)
        try:
            t0 = time.monotonic()
            while "finished" not in [r["status"] for r in records(out).values()]:
                assert p.poll() is None, (tmp_path / "log").read_text()
                assert time.monotonic() - t0 < 240
                time.sleep(0.02)
        finally:
            os.killpg(p.pid, signal.SIGKILL)  # the sweep, its scheduler and its workers
            p.wait()
    t0 = time.monotonic()
    while True:  # every process of the group is gone
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        assert time.monotonic() - t0 < 30, "worker processes survived the kill"
        time.sleep(0.05)
    killed = [r["status"] for r in records(out).values()]
    assert 1 <= killed.count("finished") < 4
    r = sweep(path, out, *QUICK)
    assert r.returncode == 0, r.stdout + r.stderr
    ran = 4 - killed.count("finished")
    assert f"{ran} to run" in r.stdout
    rows = T.read(out / T.PARQUET)
    assert comparable(rows) == comparable(T.read(ref_out / T.PARQUET))


def test_failed_case_is_recorded_and_a_locked_case_left_alone(tmp_path):
    import fcntl

    path = campaign(tmp_path, TINY + """
[[vary]]
grid = { "bond.fn_c" = [200.0, -5.0, 300.0] }
""")
    out = tmp_path / "out"
    camp = spec.load(path)
    held = out / camp.cases[2].folder
    held.mkdir(parents=True)
    fd = os.open(held / ".lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # as a worker of another campaign would
        r = sweep(path, out, *QUICK, "--workers", "1")
    finally:
        os.close(fd)
    assert r.returncode == 4, r.stdout + r.stderr
    assert "locked by another process" in r.stdout
    rows = T.read(out / T.PARQUET)
    assert [x["status"] for x in rows] == ["finished", "failed", "pending"]
    assert "bond.fn_c=-5.0" in rows[1]["message"] and "greater than 0" in rows[1]["message"]
    assert not (held / "case.json").exists()
    # the lock released: the next run does that case only (a failed case stays failed)
    r = sweep(path, out, *QUICK, "--workers", "1")
    assert r.returncode == 4 and "1 to run" in r.stdout, r.stdout + r.stderr
    rows = T.read(out / T.PARQUET)
    assert [x["status"] for x in rows] == ["finished", "failed", "finished"]
    assert rows[2]["peak_stress_Pa"] > 0
