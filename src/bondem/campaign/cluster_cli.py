"""The command-line options of where a campaign runs (``bondem sweep``, ``bondem strength``,
``bondem calibrate``): workers, an existing scheduler, SLURM / PBS jobs; and the
``cluster.Options`` they make."""

from __future__ import annotations

import argparse

from .cluster import KINDS, Options


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the workers' and the jobs' option groups to ``p``."""
    g = p.add_argument_group("workers")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (local: default CPUs // threads; slurm/pbs: "
                   "default one job's)")
    g.add_argument("--threads-per-worker", type=int, default=1, metavar="N",
                   help="numba threads per worker (default 1)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask scheduler, e.g. tcp://host:8786")
    g.add_argument("--cluster", choices=KINDS, default="local",
                   help="local (a LocalCluster, default), slurm or pbs (dask-jobqueue)")
    g.add_argument("--dashboard", default=":8787", metavar="ADDRESS",
                   help="the Dask dashboard's address (default :8787; none: no dashboard)")
    j = p.add_argument_group("slurm / pbs jobs")
    j.add_argument("--queue", default=None, help="partition (SLURM) or queue (PBS)")
    j.add_argument("--account", default=None, help="account to charge")
    j.add_argument("--walltime", default="01:00:00", help="per job (default 01:00:00)")
    j.add_argument("--memory", default=None, help="per job (default 2GB per worker)")
    j.add_argument("--processes-per-job", type=int, default=1, metavar="N",
                   help="worker processes per job (default 1)")
    j.add_argument("--job-extra", action="append", default=[], metavar="DIRECTIVE",
                   help="an extra #SBATCH / #PBS directive, e.g. --job-extra=--qos=long")
    j.add_argument("--prologue", action="append", default=[], metavar="LINE",
                   help="a shell line run before the worker starts, e.g. 'module load gcc'")
    j.add_argument("--interface", default=None, help="network interface, e.g. ib0")
    j.add_argument("--print-job", action="store_true",
                   help="print the job script and exit (submits nothing)")


def options(a: argparse.Namespace) -> Options:
    opts = Options(cluster=a.cluster, scheduler=a.scheduler, workers=a.workers,
                   threads=a.threads_per_worker,
                   dashboard=None if a.dashboard.lower() in ("", "none", "off") else a.dashboard,
                   queue=a.queue,
                   account=a.account, walltime=a.walltime, memory=a.memory,
                   processes=a.processes_per_job, job_extra=list(a.job_extra),
                   prologue=list(a.prologue), interface=a.interface)
    opts.check()
    return opts
