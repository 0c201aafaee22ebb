"""The command-line options of where a campaign runs (``bondem sweep``, ``bondem strength``,
``bondem calibrate``): workers, an existing scheduler, TLS credentials, SLURM / PBS jobs;
and the ``cluster.Options`` they make."""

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
                   help="run on an existing Dask scheduler, tls://HOST:PORT (with the "
                   "--tls-* files, or Dask's distributed.comm.tls configuration)")
    g.add_argument("--cluster", choices=KINDS, default="local",
                   help="local (a LocalCluster, default), slurm or pbs (dask-jobqueue)")
    g.add_argument("--dashboard", default=None, metavar="ADDRESS",
                   help="start the Dask dashboard (plain HTTP, no authentication) on "
                   "PORT or :PORT (127.0.0.1:PORT), 127.0.0.1:PORT or INTERFACE_IP:PORT; "
                   "default: none")
    t = p.add_argument_group("security", "every cluster bondem starts speaks TLS with a "
                             "temporary certificate, unless these files are given")
    t.add_argument("--tls-ca-file", default=None, metavar="FILE",
                   help="the certificate authority's certificate (PEM)")
    t.add_argument("--tls-cert", default=None, metavar="FILE",
                   help="this campaign's certificate (PEM), signed by that authority")
    t.add_argument("--tls-key", default=None, metavar="FILE",
                   help="its private key (PEM; keep it 0600)")
    t.add_argument("--insecure", action="store_true",
                   help="accept a --scheduler address that is not tls:// (anyone who can "
                   "reach that scheduler runs code as you)")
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
    j.add_argument("--interface", default=None,
                   help="network interface the scheduler and the workers listen on, and "
                   "only that one, e.g. ib0 (required with --cluster slurm|pbs)")
    j.add_argument("--print-job", action="store_true",
                   help="print the job script and exit (submits nothing)")


def options(a: argparse.Namespace) -> Options:
    """The ``cluster.Options`` of parsed arguments, checked (``BondemInputError``)."""
    opts = Options(cluster=a.cluster, scheduler=a.scheduler, workers=a.workers,
                   threads=a.threads_per_worker, dashboard=a.dashboard,
                   tls_ca_file=a.tls_ca_file, tls_cert=a.tls_cert, tls_key=a.tls_key,
                   insecure=a.insecure, queue=a.queue,
                   account=a.account, walltime=a.walltime, memory=a.memory,
                   processes=a.processes_per_job, job_extra=list(a.job_extra),
                   prologue=list(a.prologue), interface=a.interface)
    opts.check()
    return opts
