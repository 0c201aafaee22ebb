"""Where a campaign runs: a Dask ``LocalCluster`` (default), an existing scheduler, or a
SLURM / PBS allocation through ``dask-jobqueue``; and the set-up of its workers.

Every worker is a process that runs one case at a time (one Dask thread) with
``threads`` numba threads (1 by default). numba reads ``NUMBA_NUM_THREADS`` once, when it is
imported, and Dask's nanny sets only the OpenMP/MKL/OpenBLAS variables, so:

* ``LocalCluster``: the variable is in this process's environment while the cluster lives
  (restored afterwards) and in the nanny's ``env``: the worker processes, started with
  ``spawn`` (libgomp is not fork-safe), inherit it before they import anything — a
  process that re-imports ``bondem.cli`` as its ``__main__`` included;
* SLURM / PBS: the job script exports it before it starts ``dask worker``
  (``job_script_prologue``); ``--cpus-per-task`` (SLURM) or ``ncpus`` (PBS) reserve
  workers × threads cores per job;
* an existing scheduler: workers that have not loaded numba yet get it set by ``eval``
  (a built-in: no bondem module is imported to do it); a worker that loaded numba with
  another count is reported (start such workers as ``NUMBA_NUM_THREADS=1 dask worker ...``).

Each case records the worker's numba threads in its ``case.json``; on the clusters bondem
starts, a worker with another count fails its cases with a message saying why.

Compilation: numba caches compiled kernels beside the sources (or in ``NUMBA_CACHE_DIR``),
and processes that write one cache at once on a shared file system race. Before the cases
fan out, one worker compiles what they use (``case.warm_up``: the cases shrunk to a few
dozen disks) on the first host, then one worker per other host (they load it from the
cache, or compile for their own CPU).
"""

from __future__ import annotations

import logging
import math
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..validation import BondemInputError

KINDS = ("local", "slurm", "pbs")
ENV = "NUMBA_NUM_THREADS"


@dataclass
class Options:
    """How to run the workers (``bondem sweep --help`` says the same)."""

    cluster: str = "local"
    scheduler: str | None = None  # the address of a running scheduler
    workers: int | None = None  # local: default CPUs // threads; jobqueue: one job's
    threads: int = 1  # numba threads per worker
    dashboard: str | None = ":8787"
    # dask-jobqueue
    queue: str | None = None
    account: str | None = None
    walltime: str = "01:00:00"
    memory: str | None = None  # per job; default 2 GB per worker
    processes: int = 1  # worker processes per job
    job_extra: list[str] = field(default_factory=list)
    prologue: list[str] = field(default_factory=list)
    interface: str | None = None
    log_directory: str | None = None

    def check(self) -> None:
        if self.cluster not in KINDS:
            raise BondemInputError(f"--cluster {self.cluster!r}: expected one of "
                                   f"{', '.join(KINDS)}")
        for name in ("threads", "processes") + (("workers",) if self.workers else ()):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise BondemInputError(f"{name}={v!r}: expected an integer >= 1")
        if self.scheduler and self.cluster != "local":
            raise BondemInputError("give --scheduler or --cluster, not both")


@contextmanager
def environ(values: dict[str, str]) -> Iterator[None]:
    """Set environment variables for a block, then restore them."""
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def local_workers(opts: Options) -> int:
    from ..parallel import available_cpus

    return opts.workers or max(1, available_cpus() // opts.threads)


def _job_kwargs(opts: Options, out: Path) -> dict:
    """The dask-jobqueue settings of a job (the module's text)."""
    cpus = opts.processes * opts.threads
    memory = opts.memory or f"{2 * opts.processes}GB"
    prologue = [f"export {ENV}={opts.threads}", *opts.prologue]
    kw = dict(cores=opts.processes, processes=opts.processes, memory=memory,
              queue=opts.queue, account=opts.account, walltime=opts.walltime,
              job_script_prologue=prologue, job_extra_directives=list(opts.job_extra),
              python=sys.executable, interface=opts.interface,
              log_directory=opts.log_directory or str(out / "dask-logs"),
              job_name="bondem-sweep")
    if opts.cluster == "slurm":
        kw["job_cpu"] = cpus  # --cpus-per-task: workers x numba threads
    else:
        kw["resource_spec"] = f"select=1:ncpus={cpus}:mem={memory}"
    return kw


def _dask_jobqueue():
    try:
        import dask_jobqueue
    except ImportError:
        raise BondemInputError("--cluster slurm|pbs needs dask-jobqueue (pip install "
                               "'bondem[campaign]')") from None
    return dask_jobqueue


def _jobqueue(opts: Options, out: Path):
    """The dask-jobqueue cluster (its scheduler runs here; no job until ``scale``)."""
    dj = _dask_jobqueue()
    cls = dj.SLURMCluster if opts.cluster == "slurm" else dj.PBSCluster
    return cls(scheduler_options={"dashboard_address": opts.dashboard or ":0"},
               **_job_kwargs(opts, out))


def job_script(opts: Options, out: str | Path) -> str:
    """The job script that ``--cluster slurm|pbs`` submits, with a placeholder for the
    scheduler's address (nothing is started or submitted)."""
    opts.check()
    if opts.cluster == "local":
        raise BondemInputError("--print-job needs --cluster slurm or pbs")
    dj = _dask_jobqueue()
    cls = dj.slurm.SLURMJob if opts.cluster == "slurm" else dj.pbs.PBSJob
    kw = _job_kwargs(opts, Path(out))
    return cls(scheduler="tcp://SCHEDULER:8786", name="bondem-sweep", **kw).job_script()


@contextmanager
def connect(opts: Options, out: str | Path, echo=print):
    """Yield ``(client, expected)``: a Dask client on the workers, and the numba thread count
    every worker must have (None: not enforced, an existing scheduler's workers)."""
    import dask
    from distributed import Client

    opts.check()
    out = Path(out)
    env = {ENV: str(opts.threads)}
    # spawn (the default, unless a user's Dask configuration says otherwise): libgomp is
    # not fork-safe, and a spawned worker inherits NUMBA_NUM_THREADS before it imports
    config = {"distributed.worker.multiprocessing-method": "spawn"}
    if opts.scheduler:
        client = Client(opts.scheduler)
        try:
            _set_remote_env(client, opts.threads, echo)
            yield client, None
        finally:
            client.close()
        return
    with dask.config.set(config), environ(env):
        if opts.cluster == "local":
            from distributed import LocalCluster

            cluster = LocalCluster(n_workers=local_workers(opts), threads_per_worker=1,
                                   processes=True, env=env, silence_logs=logging.ERROR,
                                   dashboard_address=opts.dashboard)
        else:
            cluster = _jobqueue(opts, out)
            n = opts.workers or opts.processes
            cluster.scale(n)
            echo(f"submitted {math.ceil(n / opts.processes)} {opts.cluster} job(s) for {n} "
                 "worker(s); waiting for the first")
        client = Client(cluster)
        try:
            client.wait_for_workers(1)
            yield client, opts.threads
        finally:
            client.close()
            cluster.close()


# True when numba was loaded already with another thread count (too late to change it);
# else sets NUMBA_NUM_THREADS, and is falsy (a builtin's eval: no bondem module is unpickled
# in the worker to do it). A worker that loaded numba with the count asked for is fine.
_REMOTE = ("[m := __import__('sys').modules.get('numba'), "
           "m.config.NUMBA_NUM_THREADS != {n} if m is not None else "
           "__import__('os').environ.__setitem__('NUMBA_NUM_THREADS', '{n}')][-1]")


def _set_remote_env(client, threads: int, echo) -> None:
    client.wait_for_workers(1)
    loaded = client.run(eval, _REMOTE.format(n=threads), {})
    late = sorted(w for w, was in loaded.items() if was)
    if late:
        echo(f"warning: {len(late)} worker(s) had loaded numba before the campaign set "
             f"{ENV}={threads} (their cases record the count they ran with); start workers "
             f"as `{ENV}={threads} dask worker ADDRESS --nthreads 1`")


def workers(client) -> dict[str, dict]:
    """The scheduler's record of every worker, by address."""
    try:
        info = client.scheduler_info(n_workers=-1)  # distributed >= 2025: all of them
    except TypeError:
        info = client.scheduler_info()
    return info["workers"]


def facts(client) -> dict[str, dict]:
    """``case.worker_facts()`` of every worker, by worker address."""
    from .case import worker_facts

    return client.run(worker_facts)


def warm_up(client, scenarios: list[dict], echo=print) -> None:
    """Compile once per host before the cases fan out (the module's text)."""
    from .case import warm_up as task

    if not scenarios:
        return
    by_host: dict[str, str] = {}
    for addr, w in workers(client).items():
        by_host.setdefault(w.get("host", addr), addr)
    hosts = list(by_host.items())

    def submit(addr):
        return client.submit(task, scenarios, workers=[addr], allow_other_workers=False,
                             pure=False, key=f"warm-up-{addr}")

    first = submit(hosts[0][1]).result()
    rest = [submit(a) for _, a in hosts[1:]]
    results = [first] + [f.result() for f in rest]
    for r in results:
        errs = f"; skipped: {r['errors'][0]}" if r["errors"] else ""
        echo(f"compiled on {r['host']} in {r['wall_s']:.1f} s{errs}")
