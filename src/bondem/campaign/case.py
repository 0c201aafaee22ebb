"""One case, run by a worker into its own folder: locked, resumable, its status on file.

A case folder holds the ordinary outputs of ``bondem run`` (``scenario.json``,
``summary.json``, ``history.csv``, ``breaks.csv``, figures, ``checkpoint.npz``,
``run.log``) and ``case.json``, the campaign's record of the case, written atomically:
``{"key", "status", "message", "wall_s", "attempts", "values", "seed", "replica",
"worker": {...}}`` with ``status`` one of

* ``running``: a worker has it (or had it, when the campaign was killed);
* ``finished``: ``summary.json`` is complete;
* ``blown_up``: the run blew up (``bondem.health``; the message says where and why);
* ``failed``: the schema refused the case, the test could not be built, or the worker
  raised (the message is the error's).

While a worker writes the folder it holds an exclusive lock on ``.lock`` in it
(``fcntl.flock``: the kernel releases it when the process dies, ``kill -9`` included); a
worker that finds the lock taken leaves the case alone and reports it ``locked``. A case
that was ``running`` is resumed from its checkpoint (``runner.resume``: bitwise as if never
stopped) or started again when it had none yet.
"""

from __future__ import annotations

import json
import os
import platform
import time
from contextlib import contextmanager
from pathlib import Path

from ..io import write_json
from ..io.atomic import remove_stale_temporaries

RECORD = "case.json"
LOCK = ".lock"
DONE = ("finished", "failed", "blown_up")  # final: a re-run skips these (retry: not failed)


def read_record(folder: str | Path) -> dict | None:
    """The case's ``case.json`` (None: none yet, or unreadable)."""
    path = Path(folder) / RECORD
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def read_summary(folder: str | Path) -> dict | None:
    try:
        return json.loads((Path(folder) / "summary.json").read_text())
    except (OSError, ValueError):
        return None


@contextmanager
def locked(folder: str | Path, wait: bool = False):
    """Hold the case folder's lock; yields False (and holds nothing) when another process
    holds it, or with ``wait`` waits for it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        import fcntl
    except ImportError:  # not POSIX: no locking
        yield True
        return
    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


def worker_facts() -> dict:
    """What the worker process runs with (recorded in every case.json)."""
    import numba

    from .. import parallel

    return {"host": platform.node(), "pid": os.getpid(),
            "numba_threads": int(numba.config.NUMBA_NUM_THREADS),
            "numba_get_num_threads": int(numba.get_num_threads()),
            "NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS"),
            "threading_layer": parallel.info().get("threading_layer")}


def write_record(folder: str | Path, record: dict) -> dict:
    return write_json(Path(folder) / RECORD, record)


def run_case(task: dict, packing: str | None = None) -> dict:
    """Run one case (a worker's task). ``task``: ``folder`` (absolute), ``key``, ``values``,
    ``seed``, ``replica``, ``scenario`` (resolved) or ``error``, ``threads`` (the numba
    threads the worker must have, or None: not checked), ``retry`` (run a failed or blown-up
    case again), ``packings`` (the campaign's folder of prepared packings, or None);
    ``packing``: the key of the case's packing, once ``prepare_packing`` made it (Dask passes
    the result of that task). Returns the case's record; never raises for a case's own
    failure."""
    folder = Path(task["folder"])
    with locked(folder) as got:
        if not got:
            return {"key": task["key"], "status": "locked",
                    "message": f"{folder}: locked by another process"}
        return _run_locked(task, folder)


def _run_locked(task: dict, folder: Path) -> dict:
    old = read_record(folder) or {}
    if old.get("status") == "finished" or (old.get("status") in DONE
                                           and not task.get("retry")):
        return old  # another campaign finished it meanwhile
    record = {"key": task["key"], "status": "running", "message": None,
              "wall_s": float(old.get("wall_s") or 0.0),
              "attempts": int(old.get("attempts") or 0) + 1,
              "values": task["values"], "seed": task["seed"], "replica": task["replica"],
              "worker": None}
    if task.get("error"):  # refused by the schema: recorded, nothing to run
        record.update(status="failed", message=task["error"])
        return write_record(folder, record)
    facts = record["worker"] = worker_facts()
    retry = task.get("retry") and old.get("status") in ("failed", "blown_up")
    write_record(folder, record)
    t0 = time.perf_counter()
    status, message = _execute(task, folder, facts, fresh=retry)
    record.update(status=status, message=message,
                  wall_s=record["wall_s"] + time.perf_counter() - t0)
    return write_record(folder, record)


def _execute(task: dict, folder: Path, facts: dict, fresh: bool) -> tuple[str, str | None]:
    """Run or resume the case's scenario in ``folder``: (status, message)."""
    from ..health import BlowUpError
    from ..scenarios import runner, schema
    from ..validation import BondemInputError

    want = task.get("threads")
    if want is not None and facts["numba_threads"] != want:
        return "failed", (f"this worker runs numba with {facts['numba_threads']} threads, the "
                          f"campaign asked for {want}: NUMBA_NUM_THREADS was not set before "
                          "numba loaded in the worker")
    try:
        if fresh:
            _clear(folder)
        summary = read_summary(folder)
        if summary is not None and summary.get("status") == "finished":
            return "finished", None  # killed after the run, before case.json was written
        if summary is not None and summary.get("status") == "blown_up" and not fresh:
            return "blown_up", summary.get("message")
        remove_stale_temporaries(folder)  # a kill -9 during an atomic write
        if (folder / runner.CHECKPOINT).exists() and (folder / "scenario.json").exists():
            summary = runner.resume(folder, progress=False)
        else:
            sc = schema.validate(task["scenario"], f"case {task['key'][:16]}")
            summary = runner.run(sc, folder, progress=False, packings=task.get("packings"))
        return summary.get("status", "finished"), summary.get("message")
    except (BlowUpError, FloatingPointError) as e:
        return "blown_up", str(e)
    except BondemInputError as e:
        return "failed", str(e)
    except runner.RunInterruptedError as e:
        return "running", f"interrupted: {e}"
    except Exception as e:  # noqa: BLE001 - a case's failure is recorded, the others go on
        return "failed", f"{type(e).__name__}: {e}"


def prepare_packing(scenario: dict, packings: str) -> str:
    """Compact the packing of ``scenario`` (resolved) into the folder ``packings`` unless it
    is there; returns its key. The compaction checkpoints into ``packings/KEY.work`` (held
    locked), so a killed worker's successor resumes it; the task's wall time goes to
    ``packings/KEY.task.json`` (not into the packing's own files)."""
    import shutil

    from ..scenarios import lab, preparation, schema

    t0 = time.perf_counter()
    sc = schema.validate(scenario, "packing")
    cache, key = Path(packings), preparation.packing_key(sc)
    if preparation.read(cache, key) is not None:
        return key
    work = cache / f"{key}.work"
    with locked(work, wait=True):
        if preparation.read(cache, key) is None:  # not made meanwhile by another process
            remove_stale_temporaries(work)
            prep = preparation.prepare(sc, lab.compaction_model(sc), out=work, cache=cache)
            # the task's wall time (this attempt's), apart from the packing: KEY.task.json
            write_json(cache / f"{key}.task.json", {
                "key": key, "source": prep.source, "compaction_s": prep.wall_s,
                "wall_s": time.perf_counter() - t0, "worker": worker_facts()})
    shutil.rmtree(work, ignore_errors=True)
    return key


def _clear(folder: Path) -> None:
    """Remove a case's outputs (to run a failed case again from its start)."""
    import shutil

    for p in folder.iterdir():
        if p.name in (LOCK, RECORD):
            continue
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()


def warm_up(scenarios: list[dict]) -> dict:
    """Compile (or load from numba's cache) what the cases use: run each scenario, shrunk to
    a few dozen disks, for one output chunk in a temporary folder. Returns
    ``{"host", "wall_s", "errors"}``; a scenario that cannot be shrunk is skipped."""
    import tempfile

    from ..scenarios import runner, schema

    t0 = time.perf_counter()
    errors = []
    with tempfile.TemporaryDirectory(prefix="bondem-warmup-") as tmp:
        for k, data in enumerate(scenarios):
            try:
                sc = schema.validate(shrunk(data), "warm-up")
                runner.run(sc, Path(tmp) / str(k), progress=False, stop_after=1)
            except runner.RunInterruptedError:
                pass
            except Exception as e:  # noqa: BLE001 - the campaign itself reports real errors
                errors.append(f"{type(e).__name__}: {e}")
    return {"host": platform.node(), "wall_s": time.perf_counter() - t0, "errors": errors}


def shrunk(scenario: dict) -> dict:
    """A scenario with a sample of about 10 x 20 largest diameters (same kinds of physics)
    and no outputs beyond the tables."""
    import copy

    d = copy.deepcopy(scenario)
    s = d["sample"]
    sizes = [s.get("radius_max"), s.get("radius_median")] + list(s.get("radii") or [])
    r = max(x for x in sizes if x)
    s["width"] = min(s["width"], 20.0 * r)
    s["height"] = min(s["height"], 40.0 * r)
    d["output"].update(vtk_every=0, plots=False, checkpoint_every=0)
    return d
