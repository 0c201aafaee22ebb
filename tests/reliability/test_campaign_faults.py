"""Faults of a campaign (``bondem sweep``): I/O errors in a case, the campaign's own files
unwritable, corrupt state files, a case folder linked out of ``--out``, and campaigns too
large to expand.

* I/O faults in a case (ENOSPC, EROFS, EIO) are injected by wrapping
  ``runner._save_checkpoint`` (called at every periodic checkpoint) so that it raises
  ``OSError(errno, ...)`` as a full disk would, and, where this machine lets the tests mount
  a tmpfs (root in a container that allows it), by filling a real tiny file system while the
  checkpoint is written. The case must be ``interrupted`` (not failed), keep its last
  checkpoint, resume from it on the next call (not restart) to a result bitwise that of an
  undisturbed case, and be ``failed`` with the errno after ``FAULT_ATTEMPTS`` interrupted
  attempts in a row; ``--retry-failed`` then resumes it from its checkpoint.
* The sweeps run in this process on a one-worker Dask cluster of threads (``processes=False``:
  the injected faults reach the worker) substituted for ``cluster.connect``; the exit codes
  go through ``bondem.cli.main``. A read-only ``--out`` is a real read-only tmpfs where one can
  be mounted (we run as root: ``chmod`` stops nothing), else an injected ``EROFS``.
* Each test asserts that what finished is not lost and that nothing outside ``--out`` is
  touched (a sibling folder is listed before and after).

A case: about 50 disks, 3600 steps, checkpoints every 500 (about a second).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from bondem import BondemInputError
from bondem.campaign import case as C
from bondem.campaign import run as R
from bondem.campaign import spec
from bondem.campaign import strength_campaign as S
from bondem.campaign import table as T
from bondem.cli import main as cli
from bondem.scenarios import runner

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
TWO = TINY + """
[[vary]]
grid = { "bond.fn_c" = [100.0, 200.0] }
"""
RESULTS = ("history.csv", "breaks.csv", "summary.json")  # bitwise those of a straight run
QUICK = ["--no-warmup", "--no-progress"]


def write_campaign(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "campaign.toml"
    path.write_text(text)
    return path


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (what must not change outside ``--out``)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def run_case(c: spec.Case, out: Path, retry: bool = False) -> dict:
    return C.run_case(R.task(c, out, None, retry))


def events(folder: Path) -> list[dict]:
    return [json.loads(line) for line in (folder / "run.log").read_text().splitlines()]


def fault_at(monkeypatch, code: int, calls: set[int] | None = None, folder: Path | None = None,
             action=None):
    """Make the periodic checkpoint (its ``calls``-th save, counted from 1; None: every one
    after the first) of the case in ``folder`` (None: any) raise ``OSError(code)`` — or run
    ``action(save)`` instead; returns the list of calls seen."""
    real = runner._save_checkpoint
    seen: list[int] = []

    def save(sim, state, lab):
        if folder is None or Path(state.out) == folder:
            seen.append(sim.step)
            k = len(seen)
            if (k > 1) if calls is None else (k in calls):
                if action is not None:
                    return action(lambda: real(sim, state, lab))
                raise OSError(code, os.strerror(code), str(state.out / runner.CHECKPOINT))
        return real(sim, state, lab)

    monkeypatch.setattr(runner, "_save_checkpoint", save)
    return seen


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """The TINY case run undisturbed: (campaign file, out, its folder)."""
    root = tmp_path_factory.mktemp("straight")
    path = write_campaign(root, TINY)
    camp = spec.load(path)
    out = root / "out"
    assert run_case(camp.cases[0], out)["status"] == "finished"
    return path, out, out / camp.cases[0].folder


def checkpoint_step(folder: Path) -> int:
    from bondem.io import checkpoint

    return checkpoint.load(folder / runner.CHECKPOINT)[0].step


# ---------------------------------------------------------------- I/O faults in a case
def test_enospc_interrupts_a_case_and_the_next_run_resumes_it_bitwise(straight, tmp_path,
                                                                       monkeypatch):
    path, _, ref = straight
    camp = spec.load(path)
    c, out = camp.cases[0], tmp_path / "out"
    folder = out / c.folder
    seen = fault_at(monkeypatch, errno.ENOSPC, calls={3})  # the 2nd periodic checkpoint
    rec = run_case(c, out)
    assert rec["status"] == "interrupted" and rec["fault"] == "ENOSPC"
    assert "ENOSPC" in rec["message"] and rec["faults"] == 1 and rec["attempts"] == 1
    assert C.read_record(folder) == rec  # on file
    kept = checkpoint_step(folder)
    assert kept == seen[1] > 0  # the last good checkpoint is kept
    assert R.to_run(camp, out) == [c]  # resumed without --retry-failed
    row = T.rows(camp, out)[0]
    assert row["status"] == "interrupted" and "ENOSPC" in row["message"]
    monkeypatch.undo()  # space freed
    rec = run_case(c, out)
    assert rec["status"] == "finished" and rec["attempts"] == 2 and rec["faults"] == 0
    resumed = [e for e in events(folder) if e["event"] == "resume"]
    assert [e["step"] for e in resumed] == [kept]  # resumed, not restarted
    for name in RESULTS:
        assert (folder / name).read_bytes() == (ref / name).read_bytes(), name
    assert R.to_run(camp, out) == []


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EIO])
def test_three_interrupted_attempts_fail_with_the_errno_and_retry_resumes(tmp_path,
                                                                          monkeypatch, code):
    camp = spec.load(write_campaign(tmp_path, TINY))
    c, out = camp.cases[0], tmp_path / "out"
    folder = out / c.folder
    name = errno.errorcode[code]
    fault_at(monkeypatch, code)  # every periodic checkpoint fails
    for attempt in range(1, C.FAULT_ATTEMPTS):
        rec = run_case(c, out)
        assert rec["status"] == "interrupted" and rec["faults"] == attempt, rec
        assert R.to_run(camp, out) == [c]
    rec = run_case(c, out)
    assert rec["status"] == "failed" and rec["fault"] == name and name in rec["message"]
    assert rec["attempts"] == C.FAULT_ATTEMPTS == 3
    assert R.to_run(camp, out) == []  # failed: only --retry-failed runs it
    assert T.rows(camp, out)[0]["status"] == "failed"
    assert (folder / runner.CHECKPOINT).exists()
    monkeypatch.undo()
    assert R.to_run(camp, out, retry_failed=True) == [c]
    rec = run_case(c, out, retry=True)
    assert rec["status"] == "finished" and rec["faults"] == 0 and rec["attempts"] == 4
    kinds = [e["event"] for e in events(folder)]
    assert kinds[0] == "start" and kinds.count("start") == 1  # from its checkpoint: kept


def test_other_errors_fail_a_case_at_once(tmp_path, monkeypatch):
    camp = spec.load(write_campaign(tmp_path, TINY + """
[[vary]]
grid = { "bond.fn_c" = [200.0, -5.0] }
"""))
    out = tmp_path / "out"
    good, bad = camp.cases
    assert run_case(bad, out)["status"] == "failed"  # the schema refused it
    fault_at(monkeypatch, errno.ENOENT)  # not an I/O fault: a bug, or a removed folder
    rec = run_case(good, out)
    assert rec["status"] == "failed" and "FileNotFoundError" in rec["message"]
    assert rec["faults"] == 0 and R.to_run(camp, out) == []


# ---------------------------------------------------------------- a real tiny file system
@contextmanager
def tmpfs(folder: Path, size: str = "64m"):
    """A tmpfs mounted on ``folder`` (skips the test where mounting is not allowed)."""
    folder.mkdir(parents=True, exist_ok=True)
    try:
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                            str(folder)], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as e:
        pytest.skip(f"cannot mount a tmpfs here: {e}")
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=True)


def fill(folder: Path) -> Path:
    """Fill the file system of ``folder`` to the last byte; returns the filler file."""
    filler = folder / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT, 0o600)
    try:
        for size in (1 << 20, 4096, 1):
            try:
                while True:
                    os.write(fd, b"\0" * size)
            except OSError as e:
                assert e.errno == errno.ENOSPC
    finally:
        os.close(fd)
    return filler


def test_a_full_tmpfs_interrupts_the_case_then_it_resumes(straight, tmp_path, monkeypatch):
    path, _, ref = straight
    camp = spec.load(path)
    c = camp.cases[0]
    with tmpfs(tmp_path / "fs") as fs:
        out = fs / "out"
        folder = out / c.folder

        def full(save):  # the disk fills up while the checkpoint is written, then frees
            filler = fill(fs)
            try:
                save()
            finally:
                filler.unlink()

        fault_at(monkeypatch, 0, calls={3}, action=full)
        rec = run_case(c, out)
        assert rec["status"] == "interrupted" and rec["fault"] == "ENOSPC", rec
        kept = checkpoint_step(folder)
        assert not [p for p in folder.iterdir() if "~bondem-" in p.name or
                    p.name.startswith(f".{runner.CHECKPOINT}")]  # no temporary left
        monkeypatch.undo()
        rec = run_case(c, out)
        assert rec["status"] == "finished", rec
        assert [e["step"] for e in events(folder) if e["event"] == "resume"] == [kept]
        for name in RESULTS:
            assert (folder / name).read_bytes() == (ref / name).read_bytes(), name


# ---------------------------------------------------------------- sweeps and exit codes
@contextmanager
def threads_cluster(options, out, echo=print):
    """``cluster.connect`` in this process: one worker thread (the faults reach it)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client, None


@pytest.fixture
def local(monkeypatch):
    monkeypatch.setattr(R.K, "connect", threads_cluster)


def sweep(path: Path, out: Path, *extra: str) -> int:
    return cli(["sweep", str(path), "--out", str(out), *QUICK, *extra])


def test_sweep_exits_4_with_an_interrupted_case_and_resumes_it_next(tmp_path, local,
                                                                     monkeypatch, capsys):
    path = write_campaign(tmp_path / "in", TWO)
    out, beside = tmp_path / "out", tmp_path / "in"
    before = snapshot(beside)
    camp = spec.load(path)
    folder = (out / camp.cases[1].folder).resolve()
    fault_at(monkeypatch, errno.ENOSPC, folder=folder)  # case 1 only, at every checkpoint
    assert sweep(path, out) == 4
    rows = T.read(out / T.PARQUET)
    assert [r["status"] for r in rows] == ["finished", "interrupted"]
    assert "ENOSPC" in rows[1]["message"] and rows[1]["attempts"] == 1  # once per sweep
    stamps = {p: p.stat().st_mtime_ns for p in (out / camp.cases[0].folder).iterdir()}
    monkeypatch.undo()  # space freed
    monkeypatch.setattr(R.K, "connect", threads_cluster)
    capsys.readouterr()
    assert sweep(path, out) == 0
    assert "1 to run" in capsys.readouterr().out
    rows = T.read(out / T.PARQUET)
    assert [r["status"] for r in rows] == ["finished", "finished"]
    assert {p: p.stat().st_mtime_ns for p in (out / camp.cases[0].folder).iterdir()} == stamps
    assert [e["event"] for e in events(folder)].count("start") == 1  # resumed
    assert snapshot(beside) == before


def test_a_packing_that_cannot_be_written_exits_5_and_the_cases_wait(tmp_path, local,
                                                                     monkeypatch, capsys):
    from bondem.scenarios import preparation

    path = write_campaign(tmp_path / "in", TINY)
    out = tmp_path / "out"

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(out / R.PACKINGS))

    monkeypatch.setattr(preparation, "prepare", full)
    assert sweep(path, out) == 5
    err = capsys.readouterr().err
    assert "packing" in err and "No space left" in err and "Traceback" not in err
    rows = T.read(out / T.PARQUET)
    assert rows[0]["status"] == "interrupted" and "ENOSPC" in rows[0]["message"]


def test_unwritable_campaign_files_exit_5_with_one_line(tmp_path, monkeypatch, capsys):
    path = write_campaign(tmp_path / "in", TINY)
    out = tmp_path / "out"

    def read_only(camp, out):
        raise OSError(errno.EROFS, "Read-only file system", str(out / "campaign.json"))

    monkeypatch.setattr(R, "write_index", read_only)
    assert sweep(path, out) == 5
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Read-only file system" in err
    assert "campaign.json" in err and "EROFS" in err
    monkeypatch.undo()
    # the final table cannot be written (a disk full at the end): 5, not 0
    assert sweep(path, out, "--dry-run") == 0
    calls = []
    real = T.write

    def table(camp, out):
        calls.append(1)
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device", str(out / T.PARQUET))
        return real(camp, out)

    camp = spec.load(path)
    assert run_case(camp.cases[0], out)["status"] == "finished"
    monkeypatch.setattr(T, "write", table)
    assert sweep(path, out) == 5 and len(calls) == 2
    assert "results table" in capsys.readouterr().err


def test_a_read_only_out_exits_5(tmp_path, capsys):
    path = write_campaign(tmp_path / "in", TINY)
    with tmpfs(tmp_path / "fs", "4m") as fs:
        subprocess.run(["mount", "-o", "remount,ro", str(fs)], check=True)
        assert sweep(path, fs / "out") == 5
        err = capsys.readouterr().err
        assert "Read-only file system" in err and "Traceback" not in err


# ---------------------------------------------------------------- corrupt state files
CORRUPT_RECORDS = {
    "a JSON string": '"finished"',
    "a list": "[]",
    "not JSON": "{garbage",
    "attempts abc": None,  # the case's record with attempts = "abc"
    "an unknown status": None,
    "another case's key": None,
}


@pytest.mark.parametrize("what", list(CORRUPT_RECORDS))
def test_a_corrupt_case_json_reruns_that_case_only(straight, tmp_path, what):
    path, ref_out, _ = straight
    out = tmp_path / "out"
    shutil.copytree(ref_out, out)
    camp = spec.load(path)
    c = camp.cases[0]
    folder = out / c.folder
    rec = json.loads((folder / C.RECORD).read_text())
    text = CORRUPT_RECORDS[what]
    if text is None:
        rec.update({"attempts abc": {"attempts": "abc"},
                    "an unknown status": {"status": "done"},
                    "another case's key": {"key": "0" * 64}}[what])
        text = json.dumps(rec)
    (folder / C.RECORD).write_text(text)
    history = (folder / "history.csv").stat().st_mtime_ns
    assert R.to_run(camp, out) == [c] and R.to_run(camp, out, retry_failed=True) == [c]
    row = T.rows(camp, out)[0]
    assert row["status"] == "pending" and "case.json" in row["message"]
    assert row["peak_stress_Pa"] is None  # no figures from an unchecked case
    rec = run_case(c, out, retry=True)
    assert rec["status"] == "finished" and "case.json" in rec["message"]
    assert C.record_problem(C.read_record(folder), c.key) is None  # written again
    assert (folder / "history.csv").stat().st_mtime_ns == history  # nothing ran again
    assert T.rows(camp, out)[0]["peak_stress_Pa"] > 0


@pytest.mark.parametrize("text", ["garbage", "[]", "{}", '"finished"',
                                  '{"status": "finished"}', '{"status": "finished", '
                                  '"test": "uniaxial", "steps": "many"}'])
def test_a_summary_without_its_fields_is_not_finished(straight, tmp_path, text):
    path, ref_out, ref = straight
    out = tmp_path / "out"
    shutil.copytree(ref_out, out)
    camp = spec.load(path)
    c = camp.cases[0]
    folder = out / c.folder
    (folder / "summary.json").write_text(text)
    assert R.to_run(camp, out) == [c]
    row = T.rows(camp, out)[0]
    assert row["status"] == "pending" and "summary.json" in row["message"]
    assert row["steps"] is None
    rec = run_case(c, out)  # resumes the finished checkpoint: writes the summary again
    assert rec["status"] == "finished"
    assert (folder / "summary.json").read_bytes() == (ref / "summary.json").read_bytes()
    assert T.rows(camp, out)[0]["status"] == "finished"


def test_a_corrupt_case_never_stops_the_sweep(straight, tmp_path, local):
    path = write_campaign(tmp_path / "in", TWO)
    out = tmp_path / "out"
    camp = spec.load(path)
    for c in camp.cases:
        (out / c.folder).mkdir(parents=True)
    (out / camp.cases[0].folder / C.RECORD).write_text('"a string"')
    (out / camp.cases[1].folder / C.RECORD).write_text(
        json.dumps({"key": camp.cases[1].key, "status": "failed", "attempts": "abc"}))
    assert sweep(path, out, "--retry-failed") == 0
    assert [r["status"] for r in T.read(out / T.PARQUET)] == ["finished", "finished"]


# ---------------------------------------------------------------- folders linked out of --out
def test_a_case_folder_linked_out_of_out_is_refused(tmp_path, capsys):
    path = write_campaign(tmp_path / "in", TINY)
    camp = spec.load(path)
    out, victim = tmp_path / "out", tmp_path / "victim"
    victim.mkdir()
    (victim / "mine.txt").write_text("keep")
    (out / "cases").mkdir(parents=True)
    (out / camp.cases[0].folder).symlink_to(victim, target_is_directory=True)
    assert sweep(path, out) == 2
    err = capsys.readouterr().err
    assert "symbolic link" in err and "case 0" in err
    assert sweep(path, out, "--dry-run") == 2
    rec = run_case(camp.cases[0], out)  # a worker given it anyway
    assert rec["status"] == "failed" and "symbolic link" in rec["message"]
    assert T.rows(camp, out)[0]["status"] == "pending"
    assert snapshot(victim) == {"mine.txt": b"keep"}
    (out / camp.cases[0].folder).unlink()
    (out / "cases").rmdir()
    (out / "cases").symlink_to(victim, target_is_directory=True)  # the folder above
    with pytest.raises(BondemInputError, match="out/cases is a symbolic link"):
        R.check_folders(camp, out)
    with pytest.raises(BondemInputError, match="outside"):
        C.case_folder(out, camp.cases[0].folder)
    assert run_case(camp.cases[0], out)["status"] == "failed"
    assert snapshot(victim) == {"mine.txt": b"keep"}


# ---------------------------------------------------------------- campaigns too large
HUGE = {
    "grid": "[[vary]]\ngrid = { " + ", ".join(f"k{i} = [{', '.join(map(str, range(10)))}]"
                                           for i in range(9)) + " }",
    "replicas": "[replicas]\ncount = 1000000000",
    "sobol": "[[vary]]\nsobol = 1000000000\nbounds = { 'bond.fn_c' = [1.0, 2.0] }",
    "lhs x grid": "[[vary]]\nlhs = 100000\nbounds = { 'bond.fn_c' = [1.0, 2.0] }\n"
                  "[[vary]]\ngrid = { 'bond.ft_c' = [1.0, 2.0] }",
}


@pytest.mark.parametrize("what", list(HUGE))
def test_a_huge_campaign_is_refused_before_it_is_expanded(tmp_path, what, capsys):
    path = write_campaign(tmp_path, TINY + HUGE[what])
    t0 = time.perf_counter()
    with pytest.raises(BondemInputError, match="more than --max-cases 100,000") as e:
        spec.load(path)
    assert time.perf_counter() - t0 < 5.0  # counted, not expanded
    count = {"grid": "1,000,000,000", "replicas": "1,000,000,000",
             "sobol": "1,000,000,000", "lhs x grid": "200,000"}[what]
    assert f"{count} cases" in str(e.value)
    assert sweep(path, tmp_path / "out") == 2
    assert "cases" in capsys.readouterr().err and not (tmp_path / "out").exists()


@pytest.mark.parametrize("block,key", [
    ("[replicas]\ncount = 1e9", "replicas.count=1000000000.0"),
    ("[replicas]\ncount = true", "replicas.count=True"),
    ("[[vary]]\nsobol = 'abc'\nbounds = { 'bond.fn_c' = [1.0, 2.0] }", "sobol='abc'"),
    ("[[vary]]\nlhs = 2.5\nbounds = { 'bond.fn_c' = [1.0, 2.0] }", "lhs=2.5"),
    ("[[vary]]\nsobol = true\nbounds = { 'bond.fn_c' = [1.0, 2.0] }", "sobol=True"),
])
def test_counts_must_be_integers(tmp_path, block, key):
    with pytest.raises(BondemInputError, match="integer") as e:
        spec.load(write_campaign(tmp_path, TINY + block))
    assert key in str(e.value)


def test_max_cases_option(tmp_path, capsys):
    path = write_campaign(tmp_path, TWO + "[replicas]\ncount = 2\n")
    out = tmp_path / "out"
    assert sweep(path, out, "--max-cases", "3", "--dry-run") == 2
    assert "4 cases" in capsys.readouterr().err
    assert sweep(path, out, "--max-cases", "4", "--dry-run") == 0
    assert sweep(path, out, "--max-cases", "0", "--dry-run") == 2
    strength = write_campaign(tmp_path / "s", "confining_stress = [1e5, 2e5]\nseeds = "
                              "1000000000\n[tests.biaxial]\n")
    with pytest.raises(BondemInputError, match="more than --max-cases"):
        S.load(strength)
