"""numba's threading layer and thread count, chosen by bondem before any parallel kernel runs.

The layer. Left to itself numba takes TBB whenever a ``libtbb.so.12`` loads (Debian's VTK,
ParaView or YADE pull one in, so do conda environments and pip's ``tbb``), else OpenMP, else
its own workqueue. Under TBB each of bondem's short, frequent parallel launches gets slower
as a run goes on and leaks memory, and the process can spin in ``tbb::finalize`` at exit
(numba issue #10556). ``configure`` (called by ``import bondem``) therefore chooses, from the
measurements of ``benchmarks/soak.py``:

* ``omp`` (GNU OpenMP) with a short spin (``GOMP_SPINCOUNT=1000``, see ``OMP_SETTINGS``): a
  thread that finished its share spins briefly for the next parallel region, then sleeps.
  libgomp's default spin (300 000 iterations) is what makes OpenMP fast on a quiet machine
  and what makes it collapse when another process shares the cores; passive waiting (no
  spin) is robust but 15-20 % slower on a quiet machine;
* ``workqueue`` (numba's own pool) where OpenMP does not load, or where libgomp was loaded
  before bondem with its default waiting (it reads its settings once, when it loads);
* never ``tbb`` unless asked for.

A user forces a layer with ``BONDEM_THREADING_LAYER`` (``omp``, ``workqueue``, ``tbb``, or
``default``: numba's own choice) or numba's ``NUMBA_THREADING_LAYER``; ``OMP_WAIT_POLICY`` or
``GOMP_SPINCOUNT`` in the environment replace bondem's OpenMP settings. numba's threads are
started by ``configure``, so the layer is fixed for the process from ``import bondem`` on.
Kernels cached by numba (``cache=True``) do not depend on the layer. A run on one thread
under any layer but OpenMP takes the step kernels' one-thread twins (``serial_kernels``):
the same code compiled without ``parallel``, which gives the same bits and launches nothing.

The thread count of a run whose ``threads`` is None (``default_threads``): one below
``PARALLEL_MIN_PARTICLES`` (``WORKQUEUE_MIN_PARTICLES`` under workqueue, whose parallel
regions cost ~0.1 ms each to launch against ~1 µs under OpenMP), else what the process may
really use: the CPU affinity capped by a cgroup CPU quota (cgroup v2 ``cpu.max``, v1
``cpu.cfs_quota_us``; numba reads only the affinity, so a container limited to 2 CPUs on a
64-core host would otherwise run 64 threads in each process), less the cores that other
processes kept busy since the previous run call (``/proc/stat``; niced processes do not
count). Parallel regions wait for their slowest thread, and a thread that shares its core
with a busy process is the slowest by far: beside a CPU hog a 2-thread run was slower than a
1-thread one under every layer. The count is decided at each ``Simulation.run`` call
(trajectories do not depend on it). When numba is imported after bondem and
``NUMBA_NUM_THREADS`` is unset, numba's pool itself is capped to the quota. Pools of worker
processes must start them with ``spawn`` (libgomp is not fork-safe: a forked child of a
process that ran an OpenMP region can hang in its first one).
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings

ENV = "BONDEM_THREADING_LAYER"
LAYERS = ("omp", "workqueue", "tbb", "default")
PREFERRED = ("omp", "workqueue")  # bondem's order: never tbb by itself
# OpenMP's waiting, read by libgomp when it loads (bondem sets it only when neither variable
# is in the environment). A thread that finished its share of a parallel region spins this
# many iterations (a few microseconds: the gaps between the regions of a step) before it
# sleeps on a futex; libgomp's default is 300 000 (milliseconds), OMP_WAIT_POLICY=passive 0.
# Measured (benchmarks/soak.py --phases speed, demo sample, and benchmarks/alternate.py
# bonded2d, 2-core VM): on 2026-12-25 a 2-thread run on a quiet machine was 0.71-0.89x its
# 1-thread speed at 300 (its threads fell asleep between the regions and paid a wake-up
# each), 1.35x at 1000, 1.41-1.49x at 3000, 1.07-1.13x at the default; bonded2d 0.85-1.52x
# at 300 (median 1.26 of 9 runs), 1.12-1.88x at 1000 (median 1.66 of 12). Beside a CPU hog a
# 2-thread run kept 0.6 of the 1-thread speed at 300, 0.5 at 1000, 0.35 at 3000, 0.5 at the
# default (an earlier day: 0.8 at 300, 0.5 at 1000), and with ``threads`` unset bondem runs
# one thread there (``default_threads``)
OMP_SETTINGS = {"GOMP_SPINCOUNT": "1000"}
OMP_ENV = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")
# the busy cores of other processes are measured over at least this interval [s]; a run
# called sooner keeps the previous decision
LOAD_INTERVAL = 0.25

_state: dict = {}


# ------------------------------------------------------------------ CPUs
def _affinity_set() -> set[int] | None:
    try:
        return set(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return None


def _affinity() -> int:
    s = _affinity_set()
    return max(1, len(s)) if s else max(1, os.cpu_count() or 1)


def _read(path: str) -> str | None:
    try:
        with open(path) as f:
            return f.read().strip()
    except OSError:
        return None


def _mounts(root: str) -> list[tuple[str, str, str, str]]:
    """(fstype, mount root, mount point, super options) of the cgroup mounts."""
    out = []
    for line in (_read(os.path.join(root, "proc/self/mountinfo")) or "").splitlines():
        left, _, right = line.partition(" - ")
        f, r = left.split(), right.split()
        if len(f) < 5 or not r or r[0] not in ("cgroup", "cgroup2"):
            continue
        out.append((r[0], f[3], os.path.join(root, f[4].lstrip("/")),
                    r[2] if len(r) > 2 else ""))
    return out


def _ancestors(mount_root: str, mount_point: str, cg_path: str) -> list[str]:
    """The directory of cgroup ``cg_path`` under the mount, then those of its parents."""
    rel = cg_path
    if mount_root != "/" and (cg_path == mount_root or cg_path.startswith(mount_root + "/")):
        rel = cg_path[len(mount_root):]
    parts = [p for p in rel.split("/") if p and p != ".."]
    return [os.path.join(mount_point, *parts[:k]) for k in range(len(parts), -1, -1)]


def cpu_quota(root: str = "/") -> float | None:
    """This process's cgroup CPU quota in CPUs (quota / period, the tightest of its cgroup
    and of the parents visible to it), or None without one. cgroup v2 ``cpu.max``, v1
    ``cpu.cfs_quota_us`` / ``cpu.cfs_period_us``. ``root``: a fake file tree, for tests."""
    groups = []
    for line in (_read(os.path.join(root, "proc/self/cgroup")) or "").splitlines():
        hid, _, rest = line.partition(":")
        ctrls, _, path = rest.partition(":")
        groups.append((hid, ctrls.split(","), path))
    best = None
    for fstype, mroot, mpoint, opts in _mounts(root):
        for hid, ctrls, path in groups:
            v2 = fstype == "cgroup2" and hid == "0" and ctrls == [""]
            v1 = fstype == "cgroup" and "cpu" in ctrls and "cpu" in opts.split(",")
            if not (v1 or v2):
                continue
            for d in _ancestors(mroot, mpoint, path):
                if v2:
                    q, _, p = (_read(os.path.join(d, "cpu.max")) or "max").partition(" ")
                else:
                    q = _read(os.path.join(d, "cpu.cfs_quota_us")) or "-1"
                    p = _read(os.path.join(d, "cpu.cfs_period_us")) or "0"
                try:
                    qv, pv = float(q), float(p or "100000")
                except ValueError:  # "max": no limit at this level
                    continue
                if qv > 0 and pv > 0:
                    best = qv / pv if best is None else min(best, qv / pv)
    return best


def available_cpus(root: str = "/") -> int:
    """The CPUs this process may use: its affinity, capped by its cgroup quota rounded up
    (a quota of 1.5 CPUs: 2 threads, each throttled to 75 %)."""
    n = _affinity() if root == "/" else 1 << 30
    q = cpu_quota(root)
    if q is not None:
        n = min(n, max(1, math.ceil(q - 1e-9)))
    return n


# ------------------------------------------------------------------ load of the others
def _busy_seconds(cpus: set[int] | None) -> float | None:
    """CPU seconds spent on ``cpus`` (all when None) in user, system and interrupt time,
    not counting niced processes (they yield to a run), since boot; None off Linux."""
    text = _read("/proc/stat")
    if text is None:
        return None
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    total = 0
    for line in text.splitlines():
        if not line.startswith("cpu") or line.startswith("cpu "):
            continue
        name, *v = line.split()
        if cpus is not None and int(name[3:]) not in cpus:
            continue
        f = [int(x) for x in v] + [0] * 8
        total += f[0] + f[2] + f[5] + f[6]  # user, system, irq, softirq
    return total / tick


class _Load:
    """Cores kept busy by other processes between two calls of ``others``."""

    def __init__(self):
        self.cpus = _affinity_set()
        self.last = self._now()
        self.value = 0.0

    def _now(self):
        b = _busy_seconds(self.cpus)
        return None if b is None else (time.monotonic(), b, time.process_time())

    def others(self) -> float:
        now = self._now()
        if now is None or self.last is None:
            return 0.0
        dt = now[0] - self.last[0]
        if dt >= LOAD_INTERVAL:
            busy = (now[1] - self.last[1]) - (now[2] - self.last[2])
            self.value = max(0.0, busy / dt)
            self.last = now
        return self.value


# below this many particles a run under numba's workqueue takes one thread when ``threads`` is
# unset: each parallel region costs ~0.1 ms there (a hand-over to the pool and back, twice),
# a few per step, so 2 threads were slower than 1 up to 40 000 disks on a 2-core VM and
# 1.46x faster at 10^5 (measured, 2D settling, docs/guide/threads.md)
WORKQUEUE_MIN_PARTICLES = 50_000


def default_threads(n_particles: int, min_particles: int) -> int:
    """The thread count of a run whose ``threads`` is None (see the module's text)."""
    import numba

    if _state.get("layer") == "workqueue":
        min_particles = max(min_particles, WORKQUEUE_MIN_PARTICLES)
    if n_particles < min_particles:
        return 1
    n = max(1, min(numba.config.NUMBA_NUM_THREADS, _state.get("cpus") or available_cpus()))
    if n > 1 and "load" in _state:
        ncores = len(_state["load"].cpus or ()) or _affinity()
        free = ncores - _state["load"].others()
        n = max(1, min(n, math.floor(free + 0.5)))
    return n


# ------------------------------------------------------------------ layer
def _gomp_loaded() -> bool:
    text = _read("/proc/self/maps")
    return text is not None and "libgomp" in text


def _launched() -> bool:
    from numba.np.ufunc import parallel as P

    return bool(getattr(P, "_is_initialized", False))


def _loadable(layer: str) -> bool:
    try:
        if layer == "omp":
            from numba.np.ufunc import omppool  # noqa: F401  (loads libgomp)
        elif layer == "workqueue":
            from numba.np.ufunc import workqueue  # noqa: F401
        elif layer == "tbb":
            from numba.np.ufunc import parallel as P

            P._check_tbb_version_compatible()
            from numba.np.ufunc import tbbpool  # noqa: F401
        return True
    except Exception:  # ImportError, OSError: a library is missing or too old
        return False


def requested() -> tuple[str | None, str]:
    """(the layer the user asked for, or None; who asked)."""
    v = os.environ.get(ENV, "").strip().lower()
    if v in LAYERS:
        return v, ENV
    if v:
        warnings.warn(f"{ENV}={os.environ[ENV]!r}: expected one of {', '.join(LAYERS)}; "
                      "ignored", RuntimeWarning, stacklevel=3)
    import numba

    v = str(numba.config.THREADING_LAYER).strip().lower()
    if v != "default":  # NUMBA_THREADING_LAYER, .numba_config.yaml or numba.config itself
        return v, "NUMBA_THREADING_LAYER"
    return None, "bondem"


def configure() -> dict:
    """Choose numba's threading layer and OpenMP's waiting, then start numba's threads; once
    per process, before any parallel kernel runs. Returns ``info()``."""
    if _state:
        return info()
    cpus = available_cpus()
    if "numba" not in sys.modules and "NUMBA_NUM_THREADS" not in os.environ \
            and cpus < _affinity():
        os.environ["NUMBA_NUM_THREADS"] = str(cpus)  # numba reads it when it is imported
    import numba

    layer, source = requested()
    omp_set: dict[str, str] = {}
    if _launched():  # numba's threads were started before bondem was imported
        chosen, source = numba.threading_layer(), "numba (started before bondem)"
        if chosen == "tbb" and layer != "tbb":
            warnings.warn("numba's threads were started under TBB before bondem was "
                          "imported (slow, leaking launches; a hang at exit): import bondem "
                          "first, or set NUMBA_THREADING_LAYER=omp", RuntimeWarning,
                          stacklevel=3)
    else:
        gomp_before = _gomp_loaded()
        tuned = any(k in os.environ for k in OMP_ENV)
        if layer is None:
            # libgomp already loaded with its default waiting: OpenMP would collapse under
            # load, take workqueue
            candidates = list(PREFERRED) if (tuned or not gomp_before) else ["workqueue"]
        elif layer == "default":  # numba's own choice
            candidates = []
        else:  # the request, else bondem's choice (never numba's: it would take TBB)
            candidates = [layer] + [c for c in PREFERRED if c != layer]
        chosen = None
        for cand in candidates:
            if cand == "omp" and not gomp_before and not tuned:
                omp_set = dict(OMP_SETTINGS)
                os.environ.update(omp_set)
            loaded = _loadable(cand)
            for k in omp_set:  # libgomp has read them; keep them from child processes
                os.environ.pop(k, None)
            if loaded:
                chosen = cand
                break
            omp_set = {}
        if layer not in (None, "default") and chosen != layer:
            warnings.warn(f"{source}={layer!r}: that threading layer does not load here; "
                          f"bondem takes {chosen}", RuntimeWarning, stacklevel=3)
            source = f"bondem ({source}={layer} does not load)"
        numba.config.THREADING_LAYER = chosen or "default"
        from numba.np.ufunc import parallel as P

        # start the threads now: the layer is then fixed for the process whatever numba's
        # configuration says later (numba re-reads its environment at a compilation when a
        # NUMBA_ variable changed)
        P._launch_threads()
        chosen = numba.threading_layer()
    _state.update(layer=chosen, source=source, omp_set=omp_set, cpus=cpus, load=_Load())
    return info()


def info() -> dict:
    """This process's parallel set-up, for run.log and ``bondem info``."""
    import numba

    s = _state
    omp = {}
    if s.get("layer") == "omp":
        omp = dict(s.get("omp_set") or {})
        omp.update({k: os.environ[k] for k in OMP_ENV if k in os.environ})
    return {"threading_layer": s.get("layer"), "layer_chosen_by": s.get("source"),
            "omp_settings": omp, "numba_threads": numba.config.NUMBA_NUM_THREADS,
            "affinity_cpus": _affinity(), "cpu_quota": cpu_quota(),
            "available_cpus": s.get("cpus") or available_cpus()}


def serial_kernels() -> bool:
    """Whether a run now takes the step kernels' one-thread twins (``engine.kernels``,
    ``kernel_cache.serial_twin``): on one thread under any layer but OpenMP. numba's
    workqueue hands each parallel region to its pool and back whatever the thread count
    (~0.1 ms a region on a 2-core VM, ~1 µs under OpenMP: measured); the twins launch
    none, and give the same bits."""
    import numba

    return _state.get("layer") != "omp" and numba.get_num_threads() == 1


def log_fields() -> dict:
    """What run.log records of the set-up with every event."""
    return {"threading_layer": _state.get("layer"), "cpus_available": _state.get("cpus")}
