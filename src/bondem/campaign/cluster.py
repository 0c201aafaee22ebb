"""Where a campaign runs: a Dask ``LocalCluster`` (default), an existing scheduler, or a
SLURM / PBS allocation through ``dask-jobqueue``; and the set-up of its workers.

Security (``security``'s text): Dask runs the code its clients send, so only holders of the
campaign's credentials may connect. Every cluster bondem starts speaks TLS with mutual
authentication, with a temporary certificate made for the campaign (or the user's
``--tls-*`` files); a ``LocalCluster`` listens on 127.0.0.1 only, SLURM / PBS scheduler and
workers on the ``--interface`` network only (required), the workers' key files in a 0700
folder under ``--out/.dask-security``, removed at exit. The dashboard (plain HTTP, no
authentication) is off unless ``--dashboard`` asks for it, and then on 127.0.0.1 or the
interface's address; with none, the scheduler's HTTP server serves nothing, on loopback.
``--scheduler`` must be ``tls://`` with credentials; a plain ``tcp://`` address needs
``--insecure`` (warned). ``reuse`` connects again with the same credentials.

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
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ..validation import BondemInputError
from . import security as S

KINDS = ("local", "slurm", "pbs")
ENV = "NUMBA_NUM_THREADS"


@dataclass
class Options:
    """How to run the workers (``bondem sweep --help`` says the same)."""

    cluster: str = "local"
    scheduler: str | None = None  # the address of a running scheduler
    workers: int | None = None  # local: default CPUs // threads; jobqueue: one job's
    threads: int = 1  # numba threads per worker
    dashboard: str | None = None  # HOST:PORT (``security.dashboard_address``); None: off
    # TLS credentials (files): the clusters bondem starts use them instead of a temporary
    # pair; --scheduler tls:// needs them (or Dask's distributed.comm.tls configuration)
    tls_ca_file: str | None = None
    tls_cert: str | None = None
    tls_key: str | None = None
    insecure: bool = False  # accept a --scheduler that is not tls:// (warned)
    # a distributed.security.Security for --scheduler, instead of the files: ``reuse``
    security: object | None = field(default=None, repr=False)
    reused: bool = False  # made by ``reuse``: the --insecure warning was given already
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
        """Refuse what cannot run or would run unprotected (``BondemInputError``); the
        dashboard's address becomes the ``HOST:PORT`` it listens on (or None)."""
        if self.cluster not in KINDS:
            raise BondemInputError(f"--cluster {self.cluster!r}: expected one of "
                                   f"{', '.join(KINDS)}")
        for name in ("threads", "processes") + (("workers",) if self.workers else ()):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise BondemInputError(f"{name}={v!r}: expected an integer >= 1")
        if self.scheduler and self.cluster != "local":
            raise BondemInputError("give --scheduler or --cluster, not both")
        S.check_files(self.tls_ca_file, self.tls_cert, self.tls_key)
        if self.scheduler:
            if S.dashboard_address(self.dashboard) is not None:
                raise BondemInputError("--dashboard: with --scheduler, the scheduler's own "
                                       "settings decide its dashboard; give one or the other")
            if self.security is None:
                S.for_scheduler(self.scheduler, self.tls_ca_file, self.tls_cert,
                                self.tls_key, self.insecure)
            elif not (self.scheduler.startswith("tls://") or self.insecure):
                raise BondemInputError(f"--scheduler {self.scheduler!r}: not a tls:// "
                                       "address (give --insecure to accept the risk)")
            self.dashboard = None
            return
        if self.insecure:
            raise BondemInputError("--insecure applies to --scheduler with a plain tcp:// "
                                   "address only; the clusters bondem starts always use TLS")
        jobs = self.cluster != "local"
        if jobs and not self.interface:
            raise BondemInputError(
                f"--cluster {self.cluster} needs --interface NAME: the network the scheduler "
                "and the workers listen on (and only that one); this machine has: "
                + ", ".join(S.interfaces()))
        if jobs:
            S.interface_ip(self.interface)
        # a local cluster listens on 127.0.0.1 only, its dashboard too
        self.dashboard = S.dashboard_address(self.dashboard, self.interface if jobs else None)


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
              job_name="bondem-sweep", worker_extra_args=list(S.WORKER_ARGS))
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


def _scheduler_http(opts: Options) -> dict:
    """The scheduler's dashboard settings: the one asked for, else an HTTP server that
    serves nothing, on loopback, on a free port (no port-in-use warning)."""
    return {"dashboard": opts.dashboard is not None,
            "dashboard_address": opts.dashboard or f"{S.LOOPBACK}:0"}


def _jobqueue(opts: Options, out: Path, sec, shared: Path):
    """The dask-jobqueue cluster (its scheduler runs here, on ``--interface``, with TLS; no
    job until ``scale``); the workers' key files go into ``shared``."""
    dj = _dask_jobqueue()
    cls = dj.SLURMCluster if opts.cluster == "slurm" else dj.PBSCluster
    return cls(scheduler_options={"interface": opts.interface, **_scheduler_http(opts)},
               security=sec, protocol="tls://", shared_temp_directory=str(shared),
               **_job_kwargs(opts, out))


def job_script(opts: Options, out: str | Path) -> str:
    """The job script that ``--cluster slurm|pbs`` submits, with placeholders for the
    scheduler's address and the temporary key files (nothing is started or submitted)."""
    from distributed.security import Security

    opts.check()
    if opts.cluster == "local":
        raise BondemInputError("--print-job needs --cluster slurm or pbs")
    dj = _dask_jobqueue()
    cls = dj.slurm.SLURMJob if opts.cluster == "slurm" else dj.pbs.PBSJob
    kw = _job_kwargs(opts, Path(out))
    sec = S.given(opts.tls_ca_file, opts.tls_cert, opts.tls_key)
    if sec is None:
        run = Path(out).absolute() / S.FOLDER / "RUN"
        sec = Security(require_encryption=True, tls_ca_file=str(run / "CA_FILE"),
                       tls_worker_cert=str(run / "CERT"), tls_worker_key=str(run / "KEY"))
    return cls(scheduler="tls://SCHEDULER:8786", name="bondem-sweep", protocol="tls://",
               security=sec, **kw).job_script()


def reuse(client, opts: Options) -> Options:
    """Options that connect again to the scheduler of ``client`` (which ``connect`` opened
    with ``opts``), with the same credentials."""
    return Options(scheduler=client.scheduler.address, threads=opts.threads,
                   security=client.security, insecure=opts.insecure, reused=True)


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
    if S.loose_key(opts.tls_key):
        echo(f"warning: --tls-key {opts.tls_key}: others than you can read it (chmod 600)")
    if opts.scheduler:
        sec = opts.security or S.for_scheduler(opts.scheduler, opts.tls_ca_file,
                                               opts.tls_cert, opts.tls_key, opts.insecure)
        if not opts.scheduler.startswith("tls://") and not opts.reused:
            echo(S.INSECURE.format(address=opts.scheduler))
        client = Client(opts.scheduler, security=sec)
        try:
            _set_remote_env(client, opts.threads, echo)
            yield client, None
        finally:
            client.close()
        return
    sec = S.for_cluster(opts.tls_ca_file, opts.tls_cert, opts.tls_key)
    if opts.dashboard:  # the link printed names the host the dashboard listens on
        host = opts.dashboard.rpartition(":")[0]
        config["distributed.dashboard.link"] = dask.config.get(
            "distributed.dashboard.link").replace("{host}", host)
    else:  # the scheduler's HTTP server serves nothing (see _scheduler_http)
        config["distributed.scheduler.http.routes"] = []
    with dask.config.set(config), environ(env), ExitStack() as stack:
        if opts.cluster == "local":
            from distributed import LocalCluster

            http = _scheduler_http(opts)
            cluster = LocalCluster(n_workers=local_workers(opts), threads_per_worker=1,
                                   processes=True, env=env, silence_logs=logging.ERROR,
                                   protocol="tls://", host=S.LOOPBACK, security=sec,
                                   dashboard_address=opts.dashboard,
                                   scheduler_kwargs={"dashboard_address":
                                                     http["dashboard_address"]})
            stack.callback(cluster.close)
        else:
            shared = stack.enter_context(S.shared_folder(out))
            cluster = _jobqueue(opts, out, sec, shared)
            stack.callback(S.release_files, cluster)
            stack.callback(cluster.close)
            n = opts.workers or opts.processes
            cluster.scale(n)
            echo(f"submitted {math.ceil(n / opts.processes)} {opts.cluster} job(s) for {n} "
                 "worker(s); waiting for the first")
        client = Client(cluster, security=sec)
        stack.callback(client.close)
        client.wait_for_workers(1)
        yield client, opts.threads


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
