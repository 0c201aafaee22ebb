"""Who can drive a campaign's Dask cluster (issue 26, point 1): the clusters bondem starts
speak TLS with a certificate made for the campaign and listen on 127.0.0.1 (or the
``--interface`` network); a client without the credentials is refused, one with them runs
code; no dashboard unless asked for, and then on loopback; ``--scheduler`` refuses plain
``tcp://`` without ``--insecure``; SLURM jobs get TLS, their interface, and key files in a
0700 folder under ``--out`` that is gone when the campaign ends.

Every cluster here is tiny (one worker); the SLURM one runs its job script through a fake
``sbatch`` (a background shell) on the loopback interface.
"""

from __future__ import annotations

import argparse
import gc
import os
import socket
import stat
import urllib.error
import urllib.request
import warnings
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("cryptography")

import dask  # noqa: E402
from distributed import Client, LocalCluster  # noqa: E402
from distributed.security import Security  # noqa: E402

from bondem.campaign import cluster as K  # noqa: E402
from bondem.campaign import cluster_cli  # noqa: E402
from bondem.campaign import security as S  # noqa: E402
from bondem.validation import BondemInputError  # noqa: E402

TLS_CONFIG = {"distributed.comm.tls.ca-file": None, "distributed.comm.tls.client.cert": None,
              "distributed.comm.tls.client.key": None}


def loopback_interface() -> str:
    import psutil

    for name, addrs in psutil.net_if_addrs().items():
        if any(a.family == socket.AF_INET and a.address == "127.0.0.1" for a in addrs):
            return name
    pytest.skip("no interface with 127.0.0.1")


def host(address: str) -> str:
    return address.split("://")[1].rsplit(":", 1)[0]


def http_status(url: str) -> int:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def write_credentials(sec: Security, folder: Path) -> tuple[str, str, str]:
    """The temporary (in-memory) certificate and key of ``sec`` as 0600 files."""
    paths = []
    for name, text in (("ca.pem", sec.tls_ca_file), ("cert.pem", sec.tls_client_cert),
                       ("key.pem", sec.tls_client_key)):
        p = folder / name
        p.write_text(text)
        p.chmod(0o600)
        paths.append(str(p))
    return tuple(paths)


def refused(exc: type, match: str, *args, **kwargs) -> None:
    """``Client(*args, **kwargs)`` must fail with ``exc``; the half-made client is then
    collected at once, here. Left to the garbage collector, its ``__del__`` (``close``,
    which takes its loop runner's lock) may run inside the next client's thread start,
    while the thread that starts it holds that lock: distributed then deadlocks (seen
    here: the suite hung in ``Thread.start`` from a fresh clone)."""
    gc.collect()  # the garbage of earlier clients first, in this thread
    with pytest.raises(exc, match=match or None):
        Client(*args, **kwargs)
    gc.collect()


@pytest.fixture(autouse=True)
def _collected():
    """Each test starts with the garbage of the last collected (see ``refused``)."""
    gc.collect()
    yield
    gc.collect()


# ---------------------------------------------------------------- a running local campaign
def test_campaign_scheduler_refuses_clients_without_its_credentials(tmp_path):
    busy = socket.socket()  # Dask's old default dashboard port, taken: no warning for it
    try:
        busy.bind(("127.0.0.1", 8787))
    except OSError:
        pass
    lines: list[str] = []
    opts = K.Options(workers=1)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with K.connect(opts, tmp_path, lines.append) as (client, _):
                address = client.scheduler.address
                scheduler = client.cluster.scheduler
                ws = K.workers(client)
                assert address.startswith("tls://") and host(address) == "127.0.0.1"
                assert len(ws) == 1
                for addr, w in ws.items():
                    assert addr.startswith("tls://127.0.0.1:")
                    assert w["nanny"].startswith("tls://127.0.0.1:")
                # no dashboard: the scheduler's HTTP server serves nothing, on loopback
                http = scheduler.http_server
                assert http.address == "127.0.0.1" and http.port != 8787
                base = f"http://127.0.0.1:{http.port}"
                assert http_status(f"{base}/status") == 404
                assert http_status(f"{base}/json/identity.json") == 404
                # a client with no credentials, with a certificate of its own, or plain tcp
                refused(TypeError, "TLS", address, timeout=5)  # no TLS context at all
                refused(OSError, "certificate|TLS|SSL", address,  # the handshake
                        security=Security.temporary(), timeout=5)
                refused(OSError, "", address.replace("tls://", "tcp://"),  # plain tcp
                        timeout=5)
                # with the campaign's credentials, a second client runs code
                with Client(address, security=client.security, timeout=10) as other:
                    assert other.submit(lambda: 1 + 1).result(timeout=30) == 2
                # and so does --scheduler tls://... with the credentials as files
                ca, cert, key = write_credentials(client.security, tmp_path)
                again = K.Options(scheduler=address, tls_ca_file=ca, tls_cert=cert,
                                  tls_key=key)
                with K.connect(again, tmp_path, lines.append) as (c2, expected):
                    assert expected is None
                    assert c2.submit(lambda: 3).result(timeout=30) == 3
                with K.connect(K.reuse(client, opts), tmp_path, lines.append) as (c3, _):
                    assert c3.submit(lambda: 4).result(timeout=30) == 4
    finally:
        busy.close()
    assert not [w for w in caught if "already in use" in str(w.message)], caught
    assert not [ln for ln in lines if "insecure" in ln]


def test_dashboard_asked_for_listens_on_loopback_and_is_the_printed_one(tmp_path):
    opts = K.Options(workers=1, dashboard=":0")
    opts.check()
    assert opts.dashboard == "127.0.0.1:0"
    with K.connect(opts, tmp_path, print) as (client, _):
        http = client.cluster.scheduler.http_server
        assert http.address == "127.0.0.1" and http.port > 0
        assert client.dashboard_link == f"http://127.0.0.1:{http.port}/status"
        assert http_status(client.dashboard_link) == 200


# ---------------------------------------------------------------- --scheduler
@pytest.mark.parametrize("address", ["tcp://127.0.0.1:8786", "tcp://localhost:8786",
                                     "localhost:8786", "ws://127.0.0.1:8786"])
def test_plain_scheduler_addresses_are_refused(address):
    with pytest.raises(BondemInputError, match="not a tls:// address.*--insecure"):
        K.Options(scheduler=address).check()


def test_plain_tcp_scheduler_runs_only_with_insecure_and_a_warning(tmp_path, monkeypatch):
    monkeypatch.setenv(K.ENV, os.environ.get(K.ENV, "1"))  # the worker here is in-process
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      host="127.0.0.1", dashboard_address=None) as target:
        address = target.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        with pytest.raises(BondemInputError, match="not a tls://"):
            K.connect(K.Options(scheduler=address), tmp_path).__enter__()
        lines: list[str] = []
        opts = K.Options(scheduler=address, insecure=True)
        with K.connect(opts, tmp_path, lines.append) as (client, _):
            assert client.submit(lambda: 5).result(timeout=30) == 5
            with K.connect(K.reuse(client, opts), tmp_path, lines.append) as (again, _):
                assert again.submit(lambda: 6).result(timeout=30) == 6
    warned = [ln for ln in lines if "--insecure" in ln]
    assert len(warned) == 1 and "run code as you" in warned[0] and address in warned[0]


def test_tls_scheduler_without_credentials_is_a_clear_error(tmp_path):
    with dask.config.set(TLS_CONFIG):
        with pytest.raises(BondemInputError, match="needs credentials.*--tls-ca-file"):
            K.Options(scheduler="tls://127.0.0.1:8786").check()
        pem = tmp_path / "x.pem"
        pem.write_text("not used")
        with dask.config.set({"distributed.comm.tls.ca-file": str(pem),
                              "distributed.comm.tls.client.cert": str(pem)}):
            K.Options(scheduler="tls://127.0.0.1:8786").check()  # Dask's configuration
        K.Options(scheduler="tls://127.0.0.1:8786", tls_ca_file=str(pem),
                  tls_cert=str(pem)).check()
        with pytest.raises(BondemInputError, match="go together"):
            K.Options(scheduler="tls://h:1", tls_cert=str(pem)).check()
        with pytest.raises(BondemInputError, match="--tls-key.*not a readable file"):
            K.Options(scheduler="tls://h:1", tls_ca_file=str(pem), tls_cert=str(pem),
                      tls_key=str(tmp_path / "missing.pem")).check()


# ---------------------------------------------------------------- the options
def parse(*argv: str) -> K.Options:
    p = argparse.ArgumentParser()
    cluster_cli.add_arguments(p)
    return cluster_cli.options(p.parse_args(list(argv)))


@pytest.mark.parametrize("given, bound", [
    (None, None), ("none", None), ("off", None), (":8787", "127.0.0.1:8787"),
    ("8787", "127.0.0.1:8787"), ("localhost:9000", "127.0.0.1:9000"),
    ("127.0.0.1:0", "127.0.0.1:0"), ("127.0.0.2:8000", "127.0.0.2:8000")])
def test_dashboard_addresses_bind_loopback(given, bound):
    opts = parse(*(["--dashboard", given] if given is not None else []))
    assert opts.dashboard == bound


@pytest.mark.parametrize("given, says", [
    ("0.0.0.0:8787", "every network interface"), ("[::]:8787", "every network interface"),
    ("*:8787", "every network interface"), ("10.1.2.3:8787", "10.1.2.3 is not allowed"),
    ("example.org:80", "not allowed"), (":99999", "port 0-65535"),
    ("host:abc", "port 0-65535"), ("dashboard", "port 0-65535")])
def test_dashboard_addresses_on_other_interfaces_are_refused(given, says):
    with pytest.raises(BondemInputError, match=f"--dashboard.*{says}"):
        parse("--dashboard", given)


def test_cluster_options_refused():
    with pytest.raises(BondemInputError, match="--insecure applies to --scheduler"):
        parse("--insecure")
    with pytest.raises(BondemInputError, match="--dashboard: with --scheduler"):
        parse("--scheduler", "tcp://h:1", "--insecure", "--dashboard", ":8787")
    assert parse("--scheduler", "tcp://h:1", "--insecure", "--dashboard", "none").dashboard \
        is None
    with pytest.raises(BondemInputError, match="needs --interface NAME"):
        parse("--cluster", "slurm")
    with pytest.raises(BondemInputError, match="--interface 'no-such-if0': no such"):
        parse("--cluster", "pbs", "--interface", "no-such-if0")
    lo = loopback_interface()
    assert parse("--cluster", "slurm", "--interface", lo, "--dashboard",
                 "127.0.0.1:1").dashboard == "127.0.0.1:1"


# ---------------------------------------------------------------- slurm / pbs
def test_job_script_has_tls_its_interface_and_no_open_binds(tmp_path):
    lo = loopback_interface()
    for kind in ("slurm", "pbs"):
        job = K.job_script(K.Options(cluster=kind, interface=lo), tmp_path)
        assert "0.0.0.0" not in job and "tcp://" not in job
        secret = tmp_path.absolute() / S.FOLDER / "RUN"
        for part in ("tls://SCHEDULER:8786", "--protocol tls://", f"--interface {lo}",
                     f"--tls-ca-file {secret}/CA_FILE", f"--tls-cert {secret}/CERT",
                     f"--tls-key {secret}/KEY", "--no-dashboard",
                     "--dashboard-address 127.0.0.1:0"):
            assert part in job, (part, job)
    assert not (tmp_path / S.FOLDER).exists()  # printing the script writes no key
    # the user's own certificate files: the job script names them
    pem = tmp_path / "mine.pem"
    pem.write_text("x")
    job = K.job_script(K.Options(cluster="slurm", interface=lo, tls_ca_file=str(pem),
                                 tls_cert=str(pem), tls_key=str(pem)), tmp_path)
    for flag in ("--tls-ca-file", "--tls-cert", "--tls-key"):
        assert f"{flag} {pem}" in job


FAKE_SBATCH = """#!/bin/bash
# a copy: dask-jobqueue deletes its script as soon as sbatch returns
cp "$1" "$FAKE_JOBS/job-$$.sh"
setsid bash "$FAKE_JOBS/job-$$.sh" >"$FAKE_JOBS/job-$$.log" 2>&1 < /dev/null &
echo "Submitted batch job $!"
"""
FAKE_SCANCEL = """#!/bin/bash
for job in "$@"; do kill -TERM -- "-$job" 2>/dev/null; done
exit 0
"""


def test_slurm_campaign_keys_live_in_a_private_folder_only_while_it_runs(tmp_path,
                                                                         monkeypatch):
    lo = loopback_interface()
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH), ("scancel", FAKE_SCANCEL),
                       ("squeue", "#!/bin/bash\nexit 0\n")):
        (bin_ / name).write_text(text)
        (bin_ / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_}{os.pathsep}{os.environ['PATH']}")
    monkeypatch.setenv("FAKE_JOBS", str(bin_))
    out = tmp_path / "out"
    out.mkdir()
    opts = K.Options(cluster="slurm", interface=lo, workers=1)
    with K.connect(opts, out, print) as (client, _):
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        folder = out / S.FOLDER
        runs = list(folder.iterdir())
        assert len(runs) == 1
        keys = list(runs[0].iterdir())
        assert len(keys) == 3  # CA certificate, certificate, key
        for p in [folder, runs[0], *keys]:
            mode = stat.S_IMODE(p.stat().st_mode)
            assert mode == (0o700 if p.is_dir() else 0o600), (p, oct(mode))
        job = client.cluster.job_script()
        assert "0.0.0.0" not in job and str(runs[0]) in job
        for addr, w in K.workers(client).items():
            assert addr.startswith("tls://127.0.0.1:") and w["nanny"].startswith("tls://")
        assert client.submit(lambda: 7).result(timeout=30) == 7
        refused(OSError, "certificate|TLS|SSL", address, security=Security.temporary(),
                timeout=5)
        http = client.cluster.scheduler.http_server
        assert http.address == "127.0.0.1"
    assert not (out / S.FOLDER).exists()
