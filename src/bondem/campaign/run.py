"""Run a campaign: skip what is done, submit the rest to Dask, gather, record, tabulate.

``sweep(camp, out, options)``:

1. writes ``campaign.json`` (the cases: index, key, folder, values, seed, replica) in
   ``out`` and records at once, as failed, the cases the schema refused;
2. reads every case's ``case.json`` (``case.state``: checked, a refused one is a case to
   run): ``finished``, ``failed`` and ``blown_up`` cases are skipped (``retry_failed``: the
   last two run again: from their start, except a case failed by I/O faults, which resumes
   from its checkpoint); ``running`` ones (a killed campaign), ``interrupted`` ones (an I/O
   fault in the last sweep) and new ones are run, each resuming from its checkpoint;
3. if anything is left: connects to the workers (``bondem.campaign.cluster``), prints the
   Dask dashboard's address, compiles once per host, submits one task per case
   (``case.run_case``) and gathers them as they complete (``distributed.as_completed``),
   with a progress bar over cases (done, running, failed, ETA);
4. rebuilds the results table (``bondem.campaign.table``) from the case folders at the
   start, at most every ``TABLE_EVERY`` seconds while cases complete, and at the end;
5. draws each varied key against the test's main result (``sweep_figures``: a figure that
   cannot be drawn is a warning, never the sweep's failure).

A worker that dies under a case (killed, out of memory) is replaced by Dask and the case
given to another worker, which resumes it; after Dask's retries it is recorded as failed
(with Dask's message) and the others go on. An I/O fault (``case.FAULTS``) in a case, or in
the packing it waits for, makes it ``interrupted``: each case is submitted once per sweep,
so it resumes on the next one.

Every case folder (and ``packings``) must be a real folder inside ``out``: a symbolic link
out of it refuses the sweep (``BondemInputError``) before anything is written. The
campaign's own files (``campaign.json``, the table, the ``cases`` and ``packings``
folders) that cannot be written raise ``CampaignWriteError`` (an ``OSError``: ``bondem
sweep`` exits 5); a table that cannot be written while cases complete is written again
later, and always when the sweep ends.
"""

from __future__ import annotations

import contextlib
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..io import write_json
from ..io.paths import no_link_out
from . import case as C
from . import cluster as K
from . import table as T
from .spec import KEY_CHARS, Campaign, Case

TABLE_EVERY = 5.0  # [s] the least time between two writes of the table during a campaign


@dataclass
class Outcome:
    """What a sweep did: the number of cases by status at the end, and how many it ran."""

    counts: dict[str, int] = field(default_factory=dict)
    ran: int = 0
    skipped: int = 0
    table: list[dict] = field(default_factory=list)
    write_error: str | None = None  # the campaign's own files (a packing) not written
    figures: list[Path] = field(default_factory=list)  # the sweep figures drawn

    @property
    def complete(self) -> bool:
        return self.counts.get("finished", 0) == sum(self.counts.values())


PACKINGS = "packings"  # the campaign's prepared packings (``scenarios.preparation``)


class CampaignWriteError(OSError):
    """The campaign's own files (``campaign.json``, the table, its folders) cannot be
    written; the message says which and why (``bondem sweep`` exits 5)."""


def own(what: str, fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, an ``OSError`` turned into ``CampaignWriteError`` naming
    ``what``."""
    try:
        return fn(*args, **kwargs)
    except CampaignWriteError:
        raise
    except OSError as e:
        raise CampaignWriteError(e.errno, f"cannot write {what}: {C.errno_name(e)}: "
                                 f"{e.strerror or e}"
                                 + (f" ({e.filename})" if e.filename else "")) from e


def task(c: Case, out: Path, threads: int | None, retry: bool) -> dict:
    root = out.resolve()  # the case folder itself not resolved: run_case checks it
    return {"folder": str(root / c.folder), "key": c.key, "values": c.values,
            "seed": c.seed, "replica": c.replica, "scenario": c.scenario, "error": c.error,
            "threads": threads, "retry": retry, "packings": str(root / PACKINGS),
            "out": str(root)}


def check_folders(camp: Campaign, out: Path) -> None:
    """Refuse (``BondemInputError``) a case folder or ``packings`` that is a symbolic link,
    or lies outside ``out``."""
    no_link_out(out, PACKINGS, "packings folder")
    no_link_out(out, "cases", "cases folder")
    for c in camp.cases:
        C.case_folder(out, c.folder, f"case {c.index}")


def _packings(cases: list[Case], out: Path) -> dict[int, str]:
    """The packing key of each case that will compact (no checkpoint of its own yet and its
    packing not in the campaign's folder): case index -> key."""
    from ..scenarios import preparation, schema
    from ..scenarios.runner import CHECKPOINT

    need = {}
    for c in cases:
        if (out / c.folder / CHECKPOINT).exists():
            continue
        key = preparation.packing_key(schema.validate(c.scenario, f"case {c.index}"))
        if preparation.read(out / PACKINGS, key) is None:
            need[c.index] = key
    return need


def to_run(camp: Campaign, out: Path, retry_failed: bool = False) -> list[Case]:
    """The cases that are not done (see the module's text)."""
    todo = []
    for c in camp.cases:
        status = C.state(out / c.folder, c.key)[0]
        if status == "finished" or (status in C.DONE and not retry_failed):
            continue
        todo.append(c)
    return todo


def write_index(camp: Campaign, out: Path) -> None:
    write_json(out / "campaign.json", {
        "name": camp.name, "source": camp.source, "varied": camp.varied,
        "duplicates": camp.duplicates,
        "cases": [{"case": c.index, "key": c.key, "folder": c.folder, "values": c.values,
                   "seed": c.seed, "replica": c.replica, "error": c.error}
                  for c in camp.cases]})


def sweep(camp: Campaign, out: str | Path, options: K.Options | None = None,
          retry_failed: bool = False, progress: bool = True, warmup: bool = True,
          echo=print) -> Outcome:
    """Run the campaign ``camp`` into ``out`` (the module's text); returns the outcome."""
    options = options or K.Options()
    options.check()
    out = Path(out)
    check_folders(camp, out)  # before anything is written
    table = f"the results table ({out / T.PARQUET})"
    result = Outcome()
    try:
        _sweep(camp, out, options, retry_failed, progress, warmup, echo, result, table)
    except BaseException:  # the table is written again on every exit (where it can be)
        with contextlib.suppress(OSError):
            T.write(camp, out)
        raise
    result.table = own(table, T.write, camp, out)
    for r in result.table:
        result.counts[r["status"]] = result.counts.get(r["status"], 0) + 1
    echo(f"campaign {camp.name}: " + ", ".join(f"{n} {s}" for s, n in
                                              sorted(result.counts.items()))
         + f"; table: {out / T.PARQUET}, {out / T.CSV}")
    result.figures = draw_figures(camp, out, result.table, echo)
    return result


def draw_figures(camp: Campaign, out: Path, table: list[dict], echo=print) -> list[Path]:
    """Draw the sweep's figures (``campaign.sweep_figures``) from ``table``; a figure that
    cannot be drawn or written is a warning (``echo``), never the sweep's failure."""
    try:
        from . import sweep_figures as F

        made = F.figures(table, out, camp.varied, camp.name,
                         warn=lambda m: echo(f"warning: {m}"))
    except Exception as e:  # noqa: BLE001 - a figure never fails a sweep
        echo(f"warning: the sweep figures could not be drawn ({type(e).__name__}: {e})")
        return []
    if made:
        echo("sweep figures: " + ", ".join(p.name for p in made) + f" (and .pdf) in {out}")
    return made


def _sweep(camp: Campaign, out: Path, options: K.Options, retry_failed: bool,
           progress: bool, warmup: bool, echo, result: Outcome, table: str) -> None:
    own(f"the folder {out / 'cases'}", (out / "cases").mkdir, parents=True, exist_ok=True)
    own(f"the folder {out / PACKINGS}", (out / PACKINGS).mkdir, exist_ok=True)
    own(f"{out / 'campaign.json'}", write_index, camp, out)
    todo = to_run(camp, out, retry_failed)
    for c in [c for c in todo if c.error is not None]:  # nothing to compute: record them
        C.run_case(task(c, out, None, retry_failed))
    runnable = [c for c in todo if c.error is None]
    result.skipped = len(camp.cases) - len(todo)
    done = len(camp.cases) - len(runnable)
    dup = f", {camp.duplicates} duplicates dropped" if camp.duplicates else ""
    echo(f"campaign {camp.name}: {len(camp.cases)} cases ({done} done or refused, "
         f"{len(runnable)} to run{dup}) -> {out}")
    own(table, T.write, camp, out)
    if runnable:
        result.ran = _submit(camp, runnable, out, options, retry_failed, progress, warmup,
                             echo, result)


def _warm_scenarios(cases: list[Case], most: int = 6) -> list[dict]:
    """One scenario per kind of physics among ``cases`` (what compiles differently)."""
    kinds: dict[tuple, dict] = {}
    for c in cases:
        s = c.scenario
        b = s["bond"]
        kind = (s["test"], s["contact"]["law"], b["criterion"], b["damage"] is None,
                b["plasticity"] is None, b["binder_young"] is None,
                s["sample"]["distribution"])
        kinds.setdefault(kind, s)
    return list(kinds.values())[:most]


def _submit(camp: Campaign, cases: list[Case], out: Path, options: K.Options,
            retry: bool, progress: bool, warmup: bool, echo, result: Outcome) -> int:
    from distributed import as_completed

    with K.connect(options, out, echo) as (client, threads):
        echo(f"dashboard: {client.dashboard_link if options.dashboard else 'off'}")
        info = K.facts(client)
        counts = sorted({f["numba_threads"] for f in info.values()})
        echo(f"{len(info)} worker(s) on {len({f['host'] for f in info.values()})} host(s), "
             f"numba threads per worker: {', '.join(map(str, counts))}")
        if warmup:
            K.warm_up(client, _warm_scenarios(cases), echo)
        # cases that share a packing wait for one task that compacts it (run first)
        need = _packings(cases, out)
        by_index = {c.index: c for c in cases}
        preps = {}
        for index, key in need.items():
            if key not in preps:
                preps[key] = client.submit(C.prepare_packing, by_index[index].scenario,
                                           str((out / PACKINGS).resolve()), pure=False,
                                           key=f"packing-{key[:KEY_CHARS]}", priority=1)
        if preps:
            echo(f"{len(preps)} packing(s) to prepare, shared by {len(need)} case(s)")
        futures = {}
        for c in cases:
            deps = [preps[need[c.index]]] if c.index in need else []
            f = client.submit(C.run_case, task(c, out, threads, retry), *deps, pure=False,
                              key=f"case-{c.key[:KEY_CHARS]}", priority=-c.index)
            futures[f] = c
        bar = _bar(progress, len(cases), min(len(info), len(cases)))
        tally = {"done": 0, "failed": 0}
        last = time.monotonic()
        try:
            for f in as_completed(futures):
                c = futures[f]
                dep = preps.get(need.get(c.index, ""))
                rec = _result(f, c, out, dep)
                if (dep is not None and dep.status == "error"
                        and C.fault(dep.exception()) is not None):
                    result.write_error = (f"the packing of case {c.index} could not be "
                                          f"written in {out / PACKINGS}: {dep.exception()}")
                tally["done"] += 1
                if rec.get("status") != "finished":
                    tally["failed"] += 1
                n_workers = max(1, len(K.workers(client)))
                running = min(n_workers, len(cases) - tally["done"])
                if bar is not None:
                    bar.set_postfix(running=running, failed=tally["failed"], refresh=False)
                    bar.update(1)
                else:
                    msg = f": {rec['message']}" if rec.get("message") else ""
                    echo(f"[{tally['done']}/{len(cases)}] case {c.index} {c.key[:KEY_CHARS]} "
                         f"{rec.get('status')} ({rec.get('wall_s') or 0.0:.1f} s){msg}")
                if time.monotonic() - last > TABLE_EVERY:
                    try:
                        T.write(camp, out)
                    except OSError as e:  # written again at the end (or the sweep exits 5)
                        echo(f"the results table could not be written ({e}); trying again")
                    last = time.monotonic()
        finally:
            if bar is not None:
                bar.close()
    return len(cases)



def _result(f, c: Case, out: Path, dep=None) -> dict:
    """The record a task returned; a task that raised (its worker died, a Dask error) is
    recorded as failed with that message, or as interrupted (``case.faulted``) when the
    error is an I/O fault (in the case, or in ``dep``: the packing it waited for)."""
    try:
        return f.result()
    except Exception as e:  # noqa: BLE001 - one case's failure, the others go on
        rec = {"key": c.key, "status": "failed", "message": f"{type(e).__name__}: {e}",
               "values": c.values, "seed": c.seed, "replica": c.replica, "worker": None}
        try:
            with C.locked(out / c.folder) as got:
                if got:
                    old = C.read_record(out / c.folder) or {}
                    rec.update(wall_s=old.get("wall_s"), attempts=old.get("attempts", 0),
                               faults=old.get("faults", 0))
                    io = C.fault(e)
                    if io is not None:
                        C.faulted(rec, io)
                        if dep is not None and dep.status == "error":
                            rec["message"] += " (preparing its packing)"
                    C.write_record(out / c.folder, rec)
        except OSError as w:  # the folder cannot be written: the table says what is known
            if C.fault(w) is None:
                raise
        return rec


def _bar(enabled: bool, total: int, running: int):
    """tqdm over cases: done / total, rate, ETA; running and failed cases as postfix."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="case", file=sys.stderr, dynamic_ncols=True, desc="sweep",
                postfix={"running": running, "failed": 0})
