"""numba's threading layer and thread count (``bondem.parallel``), issue #14.

* The layer: with a loadable TBB (pip's ``tbb`` of the dev extra, put on the library path of
  the subprocess so that numba finds it as it finds Debian's libtbb12 or a conda env's), a
  process that imports bondem and runs a parallel kernel must not be under TBB unless
  ``BONDEM_THREADING_LAYER`` or ``NUMBA_THREADING_LAYER`` asked for it; a request is
  honoured. The layer is per process: each case runs in a subprocess.
* Determinism: under each layer that loads (OpenMP and workqueue at least, TBB where it
  loads), two consecutive runs of the same sample in one process (2 threads) give bitwise
  the same trajectory, so does the run split in two ``run`` calls and the run on one thread
  (which takes the step kernels' serial twins under every layer but OpenMP, and only
  there), and every layer gives the same one.
* The command line leaves when its work is done: ``bondem run`` with TBB forced on a small
  2-thread case exits 0 within a generous deadline, its outputs complete; run.log names the
  layer, summary.json does not.
* Threads: a cgroup CPU quota (v2 ``cpu.max``, v1 ``cpu.cfs_quota_us``) caps the default
  thread count (fake cgroup trees); cores kept busy by another process are left out of it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numba
import pytest

import bondem
from bondem import parallel
from bondem.io import checkpoint
from bondem.scenarios import lab, schema

ROOT = Path(__file__).resolve().parents[2]
UNIAXIAL = ROOT / "examples" / "scenarios" / "uniaxial.toml"
SAMPLE = ["sample.width=0.012", "sample.height=0.024"]  # 115 disks, 220 bonds
DEADLINE = 600.0  # s: generous, for a cold numba cache on a loaded machine
LAYER_VARS = ("BONDEM_THREADING_LAYER", "NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY",
              "OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "NUMBA_NUM_THREADS")


def _env(**extra: str) -> dict[str, str]:
    """The environment of a subprocess: no layer request of ours, TBB findable."""
    env = {k: v for k, v in os.environ.items() if k not in LAYER_VARS}
    lib = Path(sys.prefix) / "lib"  # where pip's tbb puts libtbb.so.12
    if list(lib.glob("libtbb.so*")):
        env["LD_LIBRARY_PATH"] = os.pathsep.join(
            [str(lib), *filter(None, [env.get("LD_LIBRARY_PATH")])])
    return env | extra


# the end of every script run here: out at once (TBB can spin at interpreter shutdown)
EXIT = "\nimport os, sys\nsys.stdout.flush()\nsys.stderr.flush()\nos._exit(0)\n"


def _python(code: str, timeout: float = DEADLINE, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code) + EXIT],
                          env=_env(**env), capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT)


PRANGE = textwrap.dedent("""
    import numpy as np
    from numba import njit, prange

    @njit(parallel=True)
    def kernel(a):
        for i in prange(a.shape[0]):
            a[i] += 1.0

    a = np.zeros(64)
    for _ in range(100):
        kernel(a)
""")


@pytest.fixture(scope="module")
def tbb_loads() -> bool:
    """Whether numba can run under TBB here (without bondem)."""
    r = _python(PRANGE + "import numba; print(numba.threading_layer())", timeout=300,
                NUMBA_THREADING_LAYER="tbb")
    return r.returncode == 0 and r.stdout.strip().endswith("tbb")


def _layer_of(code_env: dict[str, str]) -> str:
    r = _python("import bondem, numba\n" + PRANGE + "print(numba.threading_layer())",
                **code_env)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.split()[-1]


def test_tbb_is_installed_for_these_tests(tbb_loads):
    """The dev extra has pip's tbb, so the checks below can fail without Debian's libtbb."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        version("tbb")
    except PackageNotFoundError:
        if not tbb_loads:
            pytest.skip("no tbb here (pip's tbb is in the dev extra: pip install -e '.[dev]')")
    else:
        assert tbb_loads, "pip's tbb is installed but numba cannot run under it"


def test_the_chosen_layer_is_never_tbb_unless_asked(tbb_loads):
    layer = _layer_of({})
    assert layer != "tbb", "bondem let numba take TBB by itself"
    assert layer in ("omp", "workqueue")
    if tbb_loads:  # numba alone would have taken it: the check above had teeth
        r = _python(PRANGE + "import numba; print(numba.threading_layer())")
        assert r.stdout.split()[-1] == "tbb"


@pytest.mark.parametrize("var", ["BONDEM_THREADING_LAYER", "NUMBA_THREADING_LAYER"])
@pytest.mark.parametrize("layer", ["workqueue", "tbb"])
def test_a_requested_layer_is_honoured(var, layer, tbb_loads):
    if layer == "tbb" and not tbb_loads:
        pytest.skip("TBB does not load here")
    assert _layer_of({var: layer}) == layer


def test_the_layer_is_in_bondem_info():
    r = subprocess.run([sys.executable, "-m", "bondem.cli", "info", "--json"], env=_env(),
                       capture_output=True, text=True, timeout=DEADLINE, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["threading_layer"] in ("omp", "workqueue")
    assert d["numba"] == numba.__version__ and d["cache_dir"]
    assert d["available_cpus"] >= 1 and d["threads_now"] >= 1


# ------------------------------------------------------------------ determinism per layer
RUN_TWICE = """
    import hashlib, os, sys
    import numba
    import bondem
    from bondem.io import checkpoint

    def trajectory(path, calls, threads=2):
        sim, _ = checkpoint.load(path)
        sim.threads = min(threads, numba.config.NUMBA_NUM_THREADS)
        h = hashlib.sha256()
        def cb(s):
            p = s.particles
            for a in (p.x, p.v, p.theta, p.omega, p.force, p.torque, s.bonds.fn):
                h.update(a.tobytes())
        for steps in calls:
            sim.run(steps, callback=cb, every=500)
        return h.hexdigest()

    # the same run twice, then split in two calls
    a, b = trajectory(sys.argv[1], [3000]), trajectory(sys.argv[1], [3000])
    c = trajectory(sys.argv[1], [1500, 1500])
    # one thread: under a layer but OpenMP the step kernels' serial twins (engine.kernels)
    d = trajectory(sys.argv[1], [3000], threads=1)
    from bondem import engine
    twins = any(k.run_steps.signatures for k in engine.SERIAL_KERNELS.values())
    print(numba.threading_layer(), a, b, c, d, twins)
"""


@pytest.fixture(scope="module")
def sample(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("threading") / "sample.npz"
    sim, _ = lab.build(schema.load(None, SAMPLE))
    checkpoint.save(path, sim)
    return path


def test_two_runs_are_bitwise_equal_under_each_layer(sample, tbb_loads):
    layers = ["omp", "workqueue"] + (["tbb"] if tbb_loads else [])
    digests = {}
    for layer in layers:
        r = subprocess.run([sys.executable, "-c", textwrap.dedent(RUN_TWICE) + EXIT,
                            str(sample)],
                           env=_env(BONDEM_THREADING_LAYER=layer), capture_output=True,
                           text=True, timeout=DEADLINE, cwd=ROOT)
        assert r.returncode == 0, r.stderr[-2000:]
        got, a, b, c, d, twins = r.stdout.split()[-6:]
        if layer == "omp" and got == "workqueue":
            pytest.fail("OpenMP does not load here (libgomp missing?)")
        assert got == layer
        assert a == b, f"{layer}: two runs of the same sample differ"
        assert a == c, f"{layer}: a run split in two calls differs"
        assert a == d, f"{layer}: one thread differs from two"
        # a one-thread run takes the twins without parallel regions, but under OpenMP
        assert twins == str(layer != "omp"), (layer, twins)
        digests[layer] = a
    assert len(set(digests.values())) == 1, f"the layers disagree: {digests}"


# ------------------------------------------------------------------ the CLI exits
def _bondem_command() -> list[str]:
    script = Path(sys.executable).parent / "bondem"
    if script.exists():
        return [str(script)]
    found = shutil.which("bondem")
    return [found] if found else [sys.executable, "-m", "bondem.cli"]


def test_the_cli_exits_under_tbb_with_its_outputs_complete(tmp_path, tbb_loads):
    if not tbb_loads:
        pytest.skip("TBB does not load here")
    out = tmp_path / "run"
    sets = ["sample.width=0.016", "sample.height=0.032", "loading.max_strain=0.002",
            "output.vtk_every=0", "output.plots=false",
            f"threads={min(2, numba.config.NUMBA_NUM_THREADS)}"]
    cmd = [*_bondem_command(), "run", str(UNIAXIAL), "--out", str(out), "--no-progress",
           *[a for s in sets for a in ("--set", s)]]
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, env=_env(BONDEM_THREADING_LAYER="tbb"), cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = p.communicate(timeout=DEADLINE)
    except subprocess.TimeoutExpired:
        p.kill()
        stdout, stderr = p.communicate()
        done = (out / "summary.json").exists()
        pytest.fail(f"bondem did not exit within {DEADLINE:.0f} s (summary.json "
                    f"{'written: it hung at exit' if done else 'missing'})")
    assert p.returncode == 0, stderr[-2000:]
    assert "results written to" in stdout  # stdout flushed before os._exit
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "finished"
    assert "threading_layer" not in json.dumps(summary)
    for name in ("history.csv", "breaks.csv", "scenario.json", "checkpoint.npz"):
        assert (out / name).stat().st_size > 0, name
    events = [json.loads(x) for x in (out / "run.log").read_text().splitlines()]
    assert events[-1]["event"] == "finished"
    assert {e["threading_layer"] for e in events} == {"tbb"}
    print(f"bondem under TBB: {time.monotonic() - t0:.1f} s")


def test_the_cli_exit_codes_survive_os_exit(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[loading]\nspeed = 1\n")
    r = subprocess.run([*_bondem_command(), "check", str(bad)], env=_env(), cwd=ROOT,
                       capture_output=True, text=True, timeout=DEADLINE)
    assert r.returncode == 2 and "loading.speed" in r.stderr
    r = subprocess.run([*_bondem_command(), "nonsense"], env=_env(), cwd=ROOT,
                       capture_output=True, text=True, timeout=DEADLINE)
    assert r.returncode == 2 and "invalid choice" in r.stderr


# ------------------------------------------------------------------ thread count
def _fake_tree(root: Path, cgroup: str, mountinfo: str, files: dict[str, str]) -> Path:
    (root / "proc/self").mkdir(parents=True)
    (root / "proc/self/cgroup").write_text(cgroup)
    (root / "proc/self/mountinfo").write_text(mountinfo)
    for rel, text in files.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


V2_MOUNT = "30 23 0:26 / /sys/fs/cgroup rw,nosuid shared:4 - cgroup2 cgroup2 rw\n"
V1_MOUNT = ("31 23 0:27 / /sys/fs/cgroup/cpu,cpuacct rw shared:5 - cgroup cgroup "
            "rw,cpu,cpuacct\n32 23 0:28 / /sys/fs/cgroup/memory rw shared:6 - cgroup cgroup "
            "rw,memory\n")


def test_cgroup_v2_quota(tmp_path):
    root = _fake_tree(tmp_path, "0::/batch/job7\n", V2_MOUNT, {
        "sys/fs/cgroup/cpu.max": "max 100000",
        "sys/fs/cgroup/batch/cpu.max": "400000 100000",
        "sys/fs/cgroup/batch/job7/cpu.max": "150000 100000"})
    assert parallel.cpu_quota(str(root)) == pytest.approx(1.5)
    assert parallel.available_cpus(str(root)) == 2  # rounded up
    (root / "sys/fs/cgroup/batch/job7/cpu.max").write_text("max 100000")
    assert parallel.cpu_quota(str(root)) == pytest.approx(4.0)  # the parent's limit holds


def test_cgroup_v2_in_a_container_namespace(tmp_path):
    # inside a container the process sees itself at the root of its own cgroup tree
    root = _fake_tree(tmp_path, "0::/\n", V2_MOUNT, {"sys/fs/cgroup/cpu.max": "200000 100000"})
    assert parallel.available_cpus(str(root)) == 2


def test_cgroup_v1_quota(tmp_path):
    root = _fake_tree(
        tmp_path, "5:memory:/docker/abc\n4:cpu,cpuacct:/docker/abc\n", V1_MOUNT, {
            "sys/fs/cgroup/cpu,cpuacct/cpu.cfs_quota_us": "-1",
            "sys/fs/cgroup/cpu,cpuacct/cpu.cfs_period_us": "100000",
            "sys/fs/cgroup/cpu,cpuacct/docker/abc/cpu.cfs_quota_us": "50000",
            "sys/fs/cgroup/cpu,cpuacct/docker/abc/cpu.cfs_period_us": "100000"})
    assert parallel.cpu_quota(str(root)) == pytest.approx(0.5)
    assert parallel.available_cpus(str(root)) == 1


def test_no_cgroup_no_quota(tmp_path):
    root = _fake_tree(tmp_path, "", "", {})
    assert parallel.cpu_quota(str(root)) is None


def test_default_threads_leave_out_busy_cores(monkeypatch):
    load = parallel._state["load"]
    cores = len(load.cpus or ()) or os.cpu_count()
    full = min(numba.config.NUMBA_NUM_THREADS, parallel.available_cpus())
    assert parallel.default_threads(100, 2000) == 1  # a small sample: one thread
    monkeypatch.setattr(load, "others", lambda: 0.0)
    assert parallel.default_threads(10**5, 2000) == full
    monkeypatch.setattr(load, "others", lambda: float(cores))
    assert parallel.default_threads(10**5, 2000) == 1
    monkeypatch.setattr(load, "others", lambda: 1.0)
    assert parallel.default_threads(10**5, 2000) == max(1, min(full, cores - 1))


def test_default_threads_under_workqueue_need_a_bigger_sample(monkeypatch):
    """Under workqueue a parallel region costs ~0.1 ms to launch: a 10 000-disk run stays on
    one thread there, a 10^5-disk one takes the cores (and OpenMP's threshold is kept)."""
    load = parallel._state["load"]
    monkeypatch.setattr(load, "others", lambda: 0.0)
    full = min(numba.config.NUMBA_NUM_THREADS, parallel.available_cpus())
    if full < 2:  # one CPU: every count is 1, and the test could not fail
        pytest.skip("needs 2 CPUs")
    monkeypatch.setitem(parallel._state, "layer", "workqueue")
    assert parallel.default_threads(10_000, 2000) == 1
    assert parallel.default_threads(10**5, 2000) == full
    monkeypatch.setitem(parallel._state, "layer", "omp")
    assert parallel.default_threads(10_000, 2000) == full


def test_a_cpu_hog_is_seen():
    """``yes`` keeps one core busy: the load of the other processes is about 1 core."""
    load = parallel._Load()
    hog = subprocess.Popen(["yes"], stdout=subprocess.DEVNULL)
    try:
        time.sleep(0.1)
        load.others()
        time.sleep(1.0)
        seen = load.others()
    finally:
        hog.kill()
        hog.wait()
    assert seen >= 0.7, f"a CPU hog counted as {seen:.2f} busy cores"


def test_the_threads_of_a_run_are_restored():
    """numba's thread count is process-wide: a run leaves it as it found it."""
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e5, kt=5e4, friction=0.5))
    sim.add_particles(x=[[0.0, 0.0], [3e-3, 0.0]], radius=1e-3, density=2500.0)
    before = numba.get_num_threads()
    sim.run(10)
    assert numba.get_num_threads() == before


def test_libgomp_loaded_before_bondem_with_its_default_waiting():
    """libgomp reads its waiting settings once, when it loads: loaded before bondem with the
    default spin, OpenMP would collapse under load, so bondem takes workqueue; with the
    waiting set by the user it keeps OpenMP."""
    code = ("import ctypes; ctypes.CDLL('libgomp.so.1')\n" + "import bondem, numba\n" + PRANGE
            + "print(numba.threading_layer())")
    r = _python(code)
    if r.returncode != 0 and "libgomp" in r.stderr:
        pytest.skip("no libgomp here")
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[-1] == "workqueue"
    r = _python(code, OMP_WAIT_POLICY="passive")
    assert r.stdout.split()[-1] == "omp"


def test_tbb_started_before_bondem_is_reported(tbb_loads):
    if not tbb_loads:
        pytest.skip("TBB does not load here")
    r = _python(PRANGE + "import warnings; warnings.simplefilter('always')\nimport bondem\n"
                "print(bondem.parallel.info()['threading_layer'])")
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[-1] == "tbb" and "import bondem first" in r.stderr
