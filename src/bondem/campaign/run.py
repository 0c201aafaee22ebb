"""Run a campaign: skip what is done, submit the rest to Dask, gather, record, tabulate.

``sweep(camp, out, options)``:

1. writes ``campaign.json`` (the cases: index, key, folder, values, seed, replica) in
   ``out`` and records at once, as failed, the cases the schema refused;
2. reads every case's ``case.json``: ``finished``, ``failed`` and ``blown_up`` cases are
   skipped (``retry_failed``: the last two run again, from their start); ``running`` ones (a
   killed campaign) and new ones are run, a killed case resuming from its checkpoint;
3. if anything is left: connects to the workers (``bondem.campaign.cluster``), prints the
   Dask dashboard's address, compiles once per host, submits one task per case
   (``case.run_case``) and gathers them as they complete (``distributed.as_completed``),
   with a progress bar over cases (done, running, failed, ETA);
4. rebuilds the results table (``bondem.campaign.table``) from the case folders at the
   start, at most every ``TABLE_EVERY`` seconds while cases complete, and at the end.

A worker that dies under a case (killed, out of memory) is replaced by Dask and the case
given to another worker, which resumes it; after Dask's retries it is recorded as failed
(with Dask's message) and the others go on.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..io import write_json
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

    @property
    def complete(self) -> bool:
        return self.counts.get("finished", 0) == sum(self.counts.values())


PACKINGS = "packings"  # the campaign's prepared packings (``scenarios.preparation``)


def task(c: Case, out: Path, threads: int | None, retry: bool) -> dict:
    return {"folder": str((out / c.folder).resolve()), "key": c.key, "values": c.values,
            "seed": c.seed, "replica": c.replica, "scenario": c.scenario, "error": c.error,
            "threads": threads, "retry": retry, "packings": str((out / PACKINGS).resolve())}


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
        status = (C.read_record(out / c.folder) or {}).get("status")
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
    (out / "cases").mkdir(parents=True, exist_ok=True)
    write_index(camp, out)
    todo = to_run(camp, out, retry_failed)
    for c in [c for c in todo if c.error is not None]:  # nothing to compute: record them
        C.run_case(task(c, out, None, retry_failed))
    runnable = [c for c in todo if c.error is None]
    result = Outcome(skipped=len(camp.cases) - len(todo))
    done = len(camp.cases) - len(runnable)
    dup = f", {camp.duplicates} duplicates dropped" if camp.duplicates else ""
    echo(f"campaign {camp.name}: {len(camp.cases)} cases ({done} done or refused, "
         f"{len(runnable)} to run{dup}) -> {out}")
    T.write(camp, out)
    try:
        if runnable:
            result.ran = _submit(camp, runnable, out, options, retry_failed, progress,
                                 warmup, echo)
    finally:
        result.table = T.write(camp, out)
    for r in result.table:
        result.counts[r["status"]] = result.counts.get(r["status"], 0) + 1
    echo(f"campaign {camp.name}: " + ", ".join(f"{n} {s}" for s, n in
                                              sorted(result.counts.items()))
         + f"; table: {out / T.PARQUET}, {out / T.CSV}")
    return result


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
            retry: bool, progress: bool, warmup: bool, echo) -> int:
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
                rec = _result(f, c, out)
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
                    T.write(camp, out)
                    last = time.monotonic()
        finally:
            if bar is not None:
                bar.close()
    return len(cases)



def _result(f, c: Case, out: Path) -> dict:
    """The record a task returned; a task that raised (its worker died, a Dask error) is
    recorded as failed with that message."""
    try:
        return f.result()
    except Exception as e:  # noqa: BLE001 - one case's failure, the others go on
        rec = {"key": c.key, "status": "failed", "message": f"{type(e).__name__}: {e}",
               "values": c.values, "seed": c.seed, "replica": c.replica, "worker": None}
        with C.locked(out / c.folder) as got:
            if got:
                old = C.read_record(out / c.folder) or {}
                rec.update(wall_s=old.get("wall_s"), attempts=old.get("attempts", 0))
                C.write_record(out / c.folder, rec)
        return rec


def _bar(enabled: bool, total: int, running: int):
    """tqdm over cases: done / total, rate, ETA; running and failed cases as postfix."""
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="case", file=sys.stderr, dynamic_ncols=True, desc="sweep",
                postfix={"running": running, "failed": 0})
