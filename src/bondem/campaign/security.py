"""Who may drive a campaign's Dask cluster: TLS credentials, listening addresses, the
dashboard's address, and the folder where dask-jobqueue leaves the workers' keys.

Dask runs the (pickled) functions its clients send, so whoever can connect to a campaign's
scheduler runs code as the campaign's user. Every cluster bondem starts therefore speaks TLS
with mutual authentication (``Security(require_encryption=True)``): a client or a worker
must show a certificate signed by the cluster's certificate authority. The credentials are
a temporary self-signed certificate and key made for the campaign
(``Security.temporary()``, kept in memory; ``cryptography`` makes them), or those the user
gives with ``--tls-ca-file``, ``--tls-cert`` and ``--tls-key``.

* A local cluster listens on 127.0.0.1 only.
* SLURM / PBS: the scheduler and the workers listen on the ``--interface`` network only
  (required); the workers read the temporary certificate and key from files that
  dask-jobqueue writes into ``shared_temp_directory``: a fresh 0700 folder under
  ``--out/.dask-security`` (``--out`` lies on the shared file system the jobs see), the key
  files 0600, removed when the campaign ends.
* The dashboard is plain HTTP without authentication (TLS does not cover it): off unless
  ``--dashboard ADDRESS`` asks for it, and then on 127.0.0.1 (``:PORT`` and ``PORT`` mean
  127.0.0.1:PORT) or on the ``--interface`` address, never on every interface. With no
  dashboard, the scheduler's HTTP server serves nothing and listens on 127.0.0.1, on a free
  port. The workers never start a dashboard.
* ``--scheduler`` must be a ``tls://`` address, with the flags' credentials or Dask's own
  (the ``distributed.comm.tls.*`` configuration); a plain ``tcp://`` address (localhost
  included: the hazard is another user of the machine) is refused unless ``--insecure``.
"""

from __future__ import annotations

import ipaddress
import os
import shutil
import socket
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ..validation import BondemInputError

LOOPBACK = "127.0.0.1"
FOLDER = ".dask-security"  # under --out: one 0700 sub-folder per running campaign
INSECURE = ("warning: --insecure: {address} has no authentication and no encryption; "
            "anyone who can reach it (another user of a machine on its network, this one "
            "included) can run code as you, in its workers and in this process")
# the workers of a job never serve a dashboard; their HTTP server listens on loopback only
WORKER_ARGS = ["--no-dashboard", "--dashboard-address", f"{LOOPBACK}:0"]


def interfaces() -> list[str]:
    """The names of this machine's network interfaces."""
    try:
        import psutil
    except ImportError:  # distributed needs it: no campaign runs without it
        return []
    return sorted(psutil.net_if_addrs())


def interface_ip(name: str) -> str:
    """The IPv4 address of network interface ``name`` (``BondemInputError`` if none)."""
    import psutil

    found = psutil.net_if_addrs()
    if name not in found:
        raise BondemInputError(f"--interface {name!r}: no such network interface here; "
                               f"this machine has: {', '.join(sorted(found))}")
    for a in found[name]:
        if a.family == socket.AF_INET:
            return a.address
    raise BondemInputError(f"--interface {name!r}: the interface has no IPv4 address")


def _loopback(host: str) -> bool:
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        return False
    return ip.version == 4 and ip.is_loopback


def dashboard_address(value: str | None, interface: str | None = None) -> str | None:
    """``HOST:PORT`` where the dashboard listens, or None (no dashboard).

    ``none``, ``off`` or empty: no dashboard; ``PORT`` or ``:PORT``: 127.0.0.1:PORT;
    ``HOST:PORT``: HOST must be an IPv4 loopback address (``localhost`` is 127.0.0.1) or
    the address of ``interface``. An address on every interface (``0.0.0.0``, ``::``) or any other
    host is refused: the dashboard has no authentication.
    """
    if value is None or value.strip().lower() in ("", "none", "off"):
        return None
    text = value.strip()
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = "", text
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise BondemInputError(f"--dashboard {value!r}: expected PORT, :PORT or HOST:PORT "
                               "with a port 0-65535, or none")
    if host in ("", "localhost"):
        host = LOOPBACK
    allowed = [LOOPBACK] + ([interface_ip(interface)] if interface else [])
    if not (_loopback(host) or host in allowed):
        every = host.strip("[]") in ("0.0.0.0", "::", "*")
        raise BondemInputError(
            f"--dashboard {value!r}: " + ("listens on every network interface"
                                          if every else f"{host} is not allowed")
            + "; the dashboard is plain HTTP without authentication, so bondem binds it to "
            f"{' or '.join(allowed)} only (e.g. --dashboard {LOOPBACK}:{port}; from another "
            f"machine: ssh -L {port}:{LOOPBACK}:{port} THIS_HOST)")
    return f"{host}:{port}"


def check_files(ca: str | None, cert: str | None, key: str | None) -> None:
    """Refuse credentials given in part, or files that cannot be read."""
    given = {"--tls-ca-file": ca, "--tls-cert": cert, "--tls-key": key}
    if any(given.values()) and not (ca and cert):
        raise BondemInputError("--tls-ca-file and --tls-cert go together (and --tls-key, "
                               "unless the certificate file holds the key); given: "
                               + ", ".join(k for k, v in given.items() if v))
    for flag, path in given.items():
        if path and not (os.path.isfile(path) and os.access(path, os.R_OK)):
            raise BondemInputError(f"{flag} {path!r}: not a readable file")


def given(ca: str | None, cert: str | None, key: str | None):
    """The ``Security`` of the user's files (every role shows the one certificate), or
    None when none were given."""
    from distributed.security import Security

    if not (ca or cert or key):
        return None
    check_files(ca, cert, key)
    roles = {f"tls_{r}_{x}": v for r in ("client", "scheduler", "worker")
             for x, v in (("cert", cert), ("key", key))}
    return Security(require_encryption=True, tls_ca_file=ca, **roles)


def for_cluster(ca: str | None, cert: str | None, key: str | None):
    """The credentials of a cluster bondem starts: the user's, else a temporary pair."""
    sec = given(ca, cert, key)
    if sec is not None:
        return sec
    try:
        from distributed.security import Security

        return Security.temporary()
    except ImportError:
        raise BondemInputError("a campaign's cluster needs TLS credentials, made with the "
                               "`cryptography` package: pip install 'bondem[campaign]' "
                               "(or give --tls-ca-file, --tls-cert, --tls-key)") from None


def for_scheduler(address: str, ca: str | None, cert: str | None, key: str | None,
                  insecure: bool = False):
    """The client's ``Security`` for ``--scheduler address`` (the module's text)."""
    from distributed.security import Security

    if not address.startswith("tls://"):
        if not insecure:
            raise BondemInputError(
                f"--scheduler {address!r}: not a tls:// address; whoever can reach a plain "
                "tcp:// scheduler (localhost included: another user of this machine) runs "
                "code as you. Give tls://HOST:PORT with --tls-ca-file, --tls-cert and "
                "--tls-key, or --insecure to accept the risk")
        return given(ca, cert, key) or Security()
    sec = given(ca, cert, key) or Security()  # Dask's configuration: distributed.comm.tls
    if not (sec.tls_ca_file and sec.tls_client_cert):
        raise BondemInputError(
            f"--scheduler {address!r}: a tls:// scheduler needs credentials: give "
            "--tls-ca-file, --tls-cert and --tls-key (or set distributed.comm.tls.ca-file "
            "and distributed.comm.tls.client.cert/key in Dask's configuration)")
    if not sec.require_encryption:
        sec.require_encryption = True
    return sec


def loose_key(path: str | None) -> bool:
    """True when the key file ``path`` can be read by others than its owner."""
    if not path or "\n" in path:
        return False
    try:
        return bool(os.stat(path).st_mode & (stat.S_IRWXG | stat.S_IRWXO))
    except OSError:
        return False


@contextmanager
def shared_folder(out: Path) -> Iterator[Path]:
    """A fresh 0700 folder under ``out/.dask-security`` (itself 0700) for the workers' keys;
    removed at exit, with the parent when it is empty."""
    parent = Path(out) / FOLDER
    if parent.is_symlink() or (parent.exists() and not parent.is_dir()):
        raise BondemInputError(f"{parent}: not a real folder; bondem keeps the workers' TLS "
                               "keys there and refuses a link")
    parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    os.chmod(parent, 0o700)
    here = Path(tempfile.mkdtemp(prefix="run-", dir=parent))  # 0700
    try:
        yield here
    finally:
        shutil.rmtree(here, ignore_errors=True)
        try:
            parent.rmdir()
        except OSError:
            pass  # another campaign's folder is there


def release_files(cluster) -> None:
    """Close (and so delete) the key files dask-jobqueue wrote for ``cluster``."""
    for name in ("_job_ca_file", "_job_cert", "_job_key"):
        f = getattr(cluster, name, None)
        if f is not None:
            try:
                f.close()
            except OSError:
                pass
