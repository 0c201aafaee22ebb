"""One case, run by a worker into its own folder: locked, resumable, its status on file.

A case folder holds the ordinary outputs of ``bondem run`` (``scenario.json``,
``summary.json``, ``history.csv``, ``breaks.csv``, figures, ``checkpoint.npz``,
``run.log``) and ``case.json``, the campaign's record of the case, written atomically:
``{"key", "status", "message", "wall_s", "attempts", "faults", "fault", "values", "seed",
"replica", "worker": {...}}`` with ``status`` one of

* ``running``: a worker has it (or had it, when the campaign was killed);
* ``interrupted``: an I/O fault stopped it (``FAULTS``: a full disk, a read-only or failing
  file system; ``fault`` names the errno, the message says where): it keeps its last
  checkpoint and the next sweep resumes it from there (not within the same sweep);
  ``faults`` counts the interrupted attempts in a row, and the ``FAULT_ATTEMPTS``-th makes
  the case ``failed`` with that errno;
* ``finished``: ``summary.json`` is complete;
* ``blown_up``: the run blew up (``bondem.health``; the message says where and why);
* ``failed``: the schema refused the case, the test could not be built, the worker raised
  (the message is the error's), or I/O faults interrupted it ``FAULT_ATTEMPTS`` times.

State files are checked when read back (``load_record``, ``load_summary``): a ``case.json``
that is not an object, has a status not listed above, an ``attempts`` that is not an
integer >= 0 or another case's key, and a ``summary.json`` without its required fields
(``SUMMARY_FIELDS``), are refused: the case is not done, and its next run resumes it from its
checkpoint (or starts it) and writes them again, the message saying what was refused. A
case's files never stop the campaign.

While a worker writes the folder it holds an exclusive lock on ``.lock`` in it
(``fcntl.flock``: the kernel releases it when the process dies, ``kill -9`` included); a
worker that finds the lock taken leaves the case alone and reports it ``locked``. A case
that was ``running`` or ``interrupted`` is resumed from its checkpoint (``runner.resume``:
bitwise as if never stopped) or started again when it had none yet.
"""

from __future__ import annotations

import errno
import json
import math
import os
import platform
import time
from pathlib import Path
from typing import Any

from ..io import write_json
from ..io.atomic import remove_stale_temporaries
from ..io.lock import locked as _locked
from ..io.paths import no_link_out

RECORD = "case.json"
SUMMARY = "summary.json"
LOCK = ".lock"
STATUSES = ("running", "interrupted", "finished", "failed", "blown_up")
DONE = ("finished", "failed", "blown_up")  # final: a re-run skips these (retry: not failed)
# I/O faults: the case is interrupted (resumed by the next sweep), not failed
FAULTS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO, errno.EACCES})
FAULT_ATTEMPTS = 3  # interrupted attempts in a row after which the case is failed
# what a summary.json must hold (with these types) to count as one
SUMMARY_FIELDS = {"status": str, "test": str, "steps": int, "n_particles": int,
                  "n_bonds": int, "time_s": (int, float), "settings": dict}
SUMMARY_STATUSES = ("finished", "blown_up", "interrupted", "running")


def fault(e: BaseException | None) -> OSError | None:
    """The I/O fault (an ``OSError`` whose errno is in ``FAULTS``) that ``e`` is, or that
    caused it (``__cause__`` / ``__context__``); None if none."""
    seen: set[int] = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        if isinstance(e, OSError) and e.errno in FAULTS:
            return e
        e = e.__cause__ or e.__context__
    return None


def errno_name(e: OSError) -> str:
    """``ENOSPC`` for an ``OSError`` with that errno (its number if it has no name)."""
    return errno.errorcode.get(e.errno, str(e.errno)) if e.errno is not None else "OSError"


def _count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def record_problem(rec: Any, key: str | None = None) -> str | None:
    """What is wrong with a ``case.json``'s content (None: nothing); ``key``: the case's."""
    if not isinstance(rec, dict):
        return f"expected a JSON object, found {type(rec).__name__}"
    status = rec.get("status")
    if status not in STATUSES:
        return f"status={status!r}: expected one of {', '.join(STATUSES)}"
    if key is not None and rec.get("key") != key:
        return f"key={rec.get('key')!r}: not this case's key ({key[:16]}...)"
    for name in ("attempts", "faults"):
        if not _count(rec.get(name, 0)):
            return f"{name}={rec.get(name)!r}: expected an integer >= 0"
    w = rec.get("wall_s")
    if w is not None and (isinstance(w, bool) or not isinstance(w, int | float)
                          or not math.isfinite(w) or w < 0):
        return f"wall_s={w!r}: expected a number >= 0"
    for name in ("message", "fault"):
        if rec.get(name) is not None and not isinstance(rec.get(name), str):
            return f"{name}={rec.get(name)!r}: expected a string"
    return None


def summary_problem(summ: Any) -> str | None:
    """What is wrong with a ``summary.json``'s content (None: nothing)."""
    if not isinstance(summ, dict):
        return f"expected a JSON object, found {type(summ).__name__}"
    for name, kind in SUMMARY_FIELDS.items():
        v = summ.get(name)
        if name not in summ or isinstance(v, bool) or not isinstance(v, kind):
            return f"{name}={v!r}: missing or not a {getattr(kind, '__name__', 'number')}"
    if summ["status"] not in SUMMARY_STATUSES:
        return f"status={summ['status']!r}: expected one of {', '.join(SUMMARY_STATUSES)}"
    return None


def _load(path: Path, check, *args) -> tuple[Any, str | None]:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None, None
    except (OSError, ValueError) as e:
        return None, f"{path.name}: unreadable ({type(e).__name__}: {e})"
    problem = check(data, *args)
    return (None, f"{path.name} refused: {problem}") if problem else (data, None)


def load_record(folder: str | Path, key: str | None = None) -> tuple[dict | None, str | None]:
    """``(record, problem)``: the case's ``case.json`` if there and valid (``record_problem``;
    ``key``: the case's, checked), else None and what was wrong (None: no file)."""
    return _load(Path(folder) / RECORD, record_problem, key)


def load_summary(folder: str | Path) -> tuple[dict | None, str | None]:
    """``(summary, problem)``: the case's ``summary.json`` if there and valid
    (``summary_problem``), else None and what was wrong (None: no file)."""
    return _load(Path(folder) / SUMMARY, summary_problem)


def read_record(folder: str | Path) -> dict | None:
    """The case's ``case.json`` (None: none yet, unreadable or invalid)."""
    return load_record(folder)[0]


def read_summary(folder: str | Path) -> dict | None:
    """The case's ``summary.json`` (None: none yet, unreadable or without its fields)."""
    return load_summary(folder)[0]


def case_folder(out: str | Path, folder: str, what: str = "case folder") -> Path:
    """``out / folder`` (a case's folder, relative), refused (``BondemInputError``) when it is
    a symbolic link or resolves outside ``out``: bondem writes only inside its output."""
    return no_link_out(out, folder, what)


def state(folder: str | Path, key: str) -> tuple[str | None, dict | None, str | None]:
    """``(status, record, problem)`` of the case in ``folder``: its status as the campaign
    counts it (None: not started, or its files were refused: ``problem`` says why); a
    ``finished`` record counts only with a valid finished ``summary.json``."""
    rec, problem = load_record(folder, key)
    if rec is None:
        return None, None, problem
    if rec["status"] == "finished":
        summ, bad = load_summary(folder)
        if summ is None or summ["status"] != "finished":
            bad = bad or (f"{SUMMARY}: missing" if summ is None
                          else f"{SUMMARY}: status {summ['status']!r}")
            return None, rec, f"recorded finished but {bad}"
    return rec["status"], rec, None


def locked(folder: str | Path, wait: bool = False):
    """Hold the case folder's lock (``bondem.io.lock.locked`` on ``LOCK``): a context that
    yields False (and holds nothing) when another process holds it, or with ``wait``
    waits for it."""
    return _locked(folder, LOCK, wait)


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
    case again), ``packings`` (the campaign's folder of prepared packings, or None), ``out``
    (the campaign's folder: ``folder`` must be a real folder inside it; optional);
    ``packing``: the key of the case's packing, once ``prepare_packing`` made it (Dask passes
    the result of that task). Returns the case's record; never raises for a case's own
    failure. An I/O fault (``FAULTS``) returns it ``interrupted`` (on file when the record
    could still be written)."""
    from ..validation import BondemInputError

    folder = Path(task["folder"])
    try:
        if task.get("out"):
            case_folder(task["out"], folder.relative_to(task["out"]))
    except (BondemInputError, ValueError) as e:
        return {"key": task["key"], "status": "failed", "message": str(e)}
    try:
        with locked(folder) as got:
            if not got:
                return {"key": task["key"], "status": "locked",
                        "message": f"{folder}: locked by another process"}
            return _run_locked(task, folder)
    except OSError as e:  # the record itself could not be written (or the lock)
        if fault(e) is None:
            raise
        return {"key": task["key"], "status": "interrupted", "fault": errno_name(e),
                "message": f"interrupted: {errno_name(e)}: {e} (case.json not written)"}


def _run_locked(task: dict, folder: Path) -> dict:
    status, old, problem = state(folder, task["key"])
    old = old or {}
    if status == "finished" or (status in DONE and not task.get("retry")):
        return old  # another campaign finished it meanwhile
    retry = bool(task.get("retry")) and status in ("failed", "blown_up")
    record = {"key": task["key"], "status": "running", "message": None,
              "wall_s": float(old.get("wall_s") or 0.0),
              "attempts": int(old.get("attempts") or 0) + 1,
              "faults": 0 if retry else int(old.get("faults") or 0), "fault": None,
              "values": task["values"], "seed": task["seed"], "replica": task["replica"],
              "worker": None}
    if task.get("error"):  # refused by the schema: recorded, nothing to run
        record.update(status="failed", message=task["error"])
        return write_record(folder, record)
    facts = record["worker"] = worker_facts()
    # a case failed by I/O faults resumes from its checkpoint; others start again
    fresh = retry and not (status == "failed" and old.get("fault"))
    write_record(folder, record)
    t0 = time.perf_counter()
    try:
        status, message = _execute(task, folder, facts, fresh=fresh)
    except OSError as e:  # an I/O fault (others are failures: see _execute)
        faulted(record, e)
    else:
        if problem and status == "finished" and message is None:
            message = f"{problem}: ran again"
        record.update(status=status, message=message, faults=0)
    record["wall_s"] += time.perf_counter() - t0
    return write_record(folder, record)


def faulted(record: dict, e: OSError) -> dict:
    """``record`` (updated) after the I/O fault ``e`` stopped an attempt: ``interrupted``,
    or ``failed`` at the ``FAULT_ATTEMPTS``-th in a row (``faults`` counts them)."""
    n, name = int(record.get("faults") or 0) + 1, errno_name(e)
    record.update(status="interrupted", faults=n, fault=name,
                  message=f"interrupted: {name}: {e} (attempt {n} of {FAULT_ATTEMPTS}; the "
                          "next sweep resumes it from its checkpoint)")
    if n >= FAULT_ATTEMPTS:
        record.update(status="failed",
                      message=f"failed: {name} in {n} attempts in a row (the last: {e}); its "
                              "checkpoint is kept: `bondem sweep --retry-failed` resumes it")
    return record


def _execute(task: dict, folder: Path, facts: dict, fresh: bool) -> tuple[str, str | None]:
    """Run or resume the case's scenario in ``folder``: (status, message). Raises the
    ``OSError`` of an I/O fault (``FAULTS``), whatever raised it. A refused summary.json is
    removed: the run (a resume, from a finished checkpoint too) writes it again."""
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
        summary, bad = load_summary(folder)
        if bad is not None:  # garbage or incomplete: the run writes it again
            (folder / SUMMARY).unlink(missing_ok=True)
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
    except runner.RunInterruptedError as e:
        return "running", f"interrupted: {e}"
    except Exception as e:  # noqa: BLE001 - a case's failure is recorded, the others go on
        io = fault(e)
        if io is not None:
            raise io from None
        if isinstance(e, BlowUpError | FloatingPointError):
            return "blown_up", str(e)
        if isinstance(e, BondemInputError):
            return "failed", str(e)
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
