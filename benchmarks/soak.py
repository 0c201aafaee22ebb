"""soak: long runs, oversubscription and speed under each numba threading layer.

Every measurement runs in a fresh subprocess (numba's layer is fixed per process), capped in
time (``--timeout``) and in resident memory (``--rss-cap``: the parent polls the child's RSS
and kills it above the cap), with the layer chosen through ``BONDEM_THREADING_LAYER`` and,
for OpenMP, its waiting set through the environment. Configurations (``--configs``):

  omp        bondem's default: OpenMP with bondem's waiting (bondem.parallel.OMP_SETTINGS)
  omp-passive  OpenMP, OMP_WAIT_POLICY=passive (a waiting thread sleeps at once)
  omp-spin   OpenMP with libgomp's own waiting (GOMP_SPINCOUNT=300000: spin, then sleep)
  omp-spinN  OpenMP spinning N iterations before it sleeps (GOMP_SPINCOUNT=N), e.g. omp-spin1000
  workqueue  numba's own pool
  tbb        Intel TBB (pip's ``tbb`` or the system's libtbb12); skipped where it cannot load

Phases (``--phases``), each configuration in turn and ``--repeats`` times (A B A B ...) so
that a drift of the machine's speed affects every configuration alike:

  soak-small  ``--small-steps`` (10^6) steps of a small bonded sample (~120 disks) on 2
              threads: many short parallel launches
  soak-demo   ``--demo-steps`` (10^5) steps of the demo sample (~2900 bonded disks at rest
              between the platens) on 2 threads
              both print last-block / first-block of ns per particle-step and of RSS
              (``--blocks`` blocks, each timed as a whole)
  speed       the demo sample, 1 thread then 2 threads, ``--speed-steps`` steps, on a quiet
              machine and then beside a CPU hog (``yes > /dev/null``, one per core minus
              one: the other core is busy)

``--nice N`` runs this session (the children and the hogs) at that niceness (negative: root
only; where the kernel groups processes by session, the niceness of the session's group). On
a machine that other users share, a negative niceness leaves them a small share of the cores
and gives an approximately quiet machine; the hog has the same niceness as the child, so the
oversubscription check stays one busy process against bondem.

Each line also gives the background load: the CPU time the rest of the machine used during
the measurement (other processes, not the hog nor the child), in cores; a figure taken
beside a background load > 0.1 core is marked ``*`` (polluted).

Usage: python benchmarks/soak.py [--configs omp workqueue ...] [--phases speed ...]
       [--small-steps 1000000] [--demo-steps 100000] [--speed-steps 5000] [--repeats 2]
       [--timeout 600] [--rss-cap 1500] [--sub 5] [--quiet-wait 0] [--nice 0]
       [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / ".data"
CONFIGS = {
    "omp": {"BONDEM_THREADING_LAYER": "omp"},
    "omp-passive": {"BONDEM_THREADING_LAYER": "omp", "OMP_WAIT_POLICY": "passive"},
    "omp-spin": {"BONDEM_THREADING_LAYER": "omp", "GOMP_SPINCOUNT": "300000"},
    "workqueue": {"BONDEM_THREADING_LAYER": "workqueue"},
    "tbb": {"BONDEM_THREADING_LAYER": "tbb"},
}
SAMPLES = {"demo": [], "small": ["sample.width=0.012", "sample.height=0.024"],
           "large": ["sample.width=0.12", "sample.height=0.24"]}
CLEAN = ("BONDEM_THREADING_LAYER", "NUMBA_THREADING_LAYER", "OMP_WAIT_POLICY",
         "GOMP_SPINCOUNT", "NUMBA_NUM_THREADS", "OMP_NUM_THREADS")
TICK = os.sysconf("SC_CLK_TCK")


# ------------------------------------------------------------------ child
def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def child(spec: dict) -> None:
    """Run one measurement; one JSON line per block on stdout (partial results survive a
    kill)."""
    import numba

    import bondem
    from bondem.io import checkpoint

    sim, _ = checkpoint.load(spec["sample"])
    sim.threads = spec["threads"]
    n = sim.particles.n
    sim.run(spec["warm"])
    used = []
    old = bondem.parallel.default_threads

    def spy(*args):
        used.append(old(*args))
        return used[-1]

    bondem.parallel.default_threads = spy
    head = {"kind": "head", "layer": numba.threading_layer(), "n": n,
            "threads": spec["threads"], "info": bondem.parallel.info(), "rss_mb": _rss_mb()}
    print(json.dumps(head), flush=True)
    sub = spec.get("sub", 1)
    per = max(spec["steps"] // (spec["blocks"] * sub), 1)
    for b in range(spec["blocks"]):
        c0 = time.process_time()
        walls = []
        for _ in range(sub):
            t0 = time.perf_counter()
            sim.run(per)
            walls.append(time.perf_counter() - t0)
        wall = sum(walls)
        print(json.dumps({"kind": "block", "b": b, "wall_s": wall,
                          "ns_ps": wall / (n * per * sub) * 1e9,
                          "ns_ps_min": min(walls) / (n * per) * 1e9,
                          "cpu_s": time.process_time() - c0, "rss_mb": _rss_mb(),
                          "threads_used": max(used) if used else spec["threads"]}),
              flush=True)
    sys.stdout.flush()
    os._exit(0)  # never wait for a threading layer's shutdown (TBB can spin there)


# ------------------------------------------------------------------ parent
def _busy_ticks() -> int:
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return sum(v) - v[3] - v[4]  # all but idle and iowait


def _proc_ticks(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/stat") as f:
            v = f.read().rsplit(")", 1)[1].split()
        return int(v[11]) + int(v[12])  # utime + stime
    except OSError:
        return 0


def _proc_rss_mb(pid: int) -> float:
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1e3
    except OSError:
        pass
    return 0.0


def prepare(name: str) -> Path:
    """The sample as a checkpoint (built once, by the demo's own preparation)."""
    DATA.mkdir(exist_ok=True)
    path = DATA / f"soak_{name}.npz"
    if not path.exists():
        code = ("import sys; from bondem.scenarios import schema, lab; "
                "from bondem.io import checkpoint; "
                f"sim, _ = lab.build(schema.load(None, {SAMPLES[name]!r})); "
                "checkpoint.save(sys.argv[1], sim)")
        subprocess.run([sys.executable, "-c", code, str(path)], check=True)
    return path


def config_env(config: str) -> dict:
    if config in CONFIGS:
        return CONFIGS[config]
    if config.startswith("omp-spin") and config[8:].isdigit():
        return {"BONDEM_THREADING_LAYER": "omp", "GOMP_SPINCOUNT": config[8:]}
    raise SystemExit(f"--configs: unknown configuration {config!r}; known: "
                     f"{', '.join(CONFIGS)}, omp-spinN")


def wait_quiet(limit: float, threshold: float = 0.1) -> float:
    """Wait (at most ``limit`` s) for a 1 s window in which the machine's other processes use
    less than ``threshold`` core; returns the load of the last window [cores]."""
    t0 = time.perf_counter()
    while True:
        b0 = _busy_ticks()
        time.sleep(1.0)
        load = (_busy_ticks() - b0) / TICK
        if load < threshold or time.perf_counter() - t0 > limit:
            return load


def measure(config: str, sample: str, threads: int, steps: int, blocks: int, warm: int,
            timeout: float, rss_cap: float, hogs: int = 0, quiet_wait: float = 0.0,
            sub: int = 1) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in CLEAN} | config_env(config)
    spec = {"sample": str(prepare(sample)), "threads": threads, "steps": steps,
            "blocks": blocks, "warm": warm, "sub": sub}
    if quiet_wait:
        wait_quiet(quiet_wait)
    hog = [subprocess.Popen(["yes"], stdout=subprocess.DEVNULL) for _ in range(hogs)]
    p = subprocess.Popen([sys.executable, __file__, "--child", json.dumps(spec)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    busy0, t0, killed, peak = _busy_ticks(), time.perf_counter(), None, 0.0
    mine = 0
    while p.poll() is None:
        time.sleep(0.2)
        mine = _proc_ticks(p.pid) + sum(_proc_ticks(h.pid) for h in hog)
        peak = max(peak, _proc_rss_mb(p.pid))
        if peak > rss_cap:
            killed = f"RSS {peak:.0f} MB > cap {rss_cap:.0f} MB"
        elif time.perf_counter() - t0 > timeout:
            killed = f"timeout {timeout:.0f} s"
        if killed:
            p.kill()
            break
    out, err = p.communicate()
    wall = time.perf_counter() - t0
    others = max(0.0, (_busy_ticks() - busy0 - mine) / TICK / wall)
    for h in hog:
        h.kill()
        h.wait()
    lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    head = next((x for x in lines if x["kind"] == "head"), None)
    bl = [x for x in lines if x["kind"] == "block"]
    r = {"config": config, "sample": sample, "threads": threads, "hogs": hogs, "sub": sub,
         "layer": head and head["layer"], "n": head and head["n"], "blocks": bl,
         "killed": killed, "rc": p.returncode, "background_cores": others,
         "peak_rss_mb": peak}
    if head is None and not killed:
        r["error"] = err.strip().splitlines()[-1:] or ["no output"]
    if bl:
        r["threads_used"] = max(b["threads_used"] for b in bl)
        r["ns_ps"] = sum(b["wall_s"] for b in bl) / sum(b["wall_s"] / b["ns_ps"] for b in bl)
        r["time_ratio"] = bl[-1]["ns_ps"] / bl[0]["ns_ps"]
        r["time_ratio_min"] = bl[-1]["ns_ps_min"] / bl[0]["ns_ps_min"]
        r["rss_ratio"] = bl[-1]["rss_mb"] / bl[0]["rss_mb"]
    return r


def _mark(r: dict) -> str:
    return "*" if r["background_cores"] > 0.1 else " "


def _soak_line(r: dict) -> str:
    if not r["blocks"]:
        why = r["killed"] or r.get("error")
        return (f"{r['config']:10s} {r['sample']:6s} layer={r['layer']} no block finished "
                f"({why}; peak RSS {r['peak_rss_mb']:.0f} MB)")
    b = r["blocks"]
    s = (f"{r['config']:10s} {r['sample']:6s} layer={r['layer']:9s} "
         f"{len(b)} blocks  ns/ps first {b[0]['ns_ps']:8.1f} last {b[-1]['ns_ps']:8.1f} "
         f"ratio {r['time_ratio']:5.2f}{_mark(r)} (fastest {r['sub']} of each block: "
         f"{r['time_ratio_min']:5.2f})  RSS first {b[0]['rss_mb']:6.0f} MB "
         f"last {b[-1]['rss_mb']:6.0f} MB ratio {r['rss_ratio']:5.3f}  "
         f"background {r['background_cores']:.2f} cores")
    return s + (f"  KILLED: {r['killed']}" if r["killed"] else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--phases", nargs="+", default=["speed", "soak-small", "soak-demo"],
                    choices=["speed", "soak-small", "soak-demo"])
    ap.add_argument("--small-steps", type=int, default=1_000_000)
    ap.add_argument("--demo-steps", type=int, default=100_000)
    ap.add_argument("--speed-steps", type=int, default=5000)
    ap.add_argument("--speed-sample", default="demo", choices=list(SAMPLES))
    ap.add_argument("--threads", nargs="+", default=["1", "2", "default"],
                    choices=["1", "2", "default"], help="thread counts of the speed phase")
    ap.add_argument("--blocks", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=600.0, help="per subprocess [s]")
    ap.add_argument("--rss-cap", type=float, default=1500.0, help="per subprocess [MB]")
    ap.add_argument("--sub", type=int, default=5, help="timed runs per soak block")
    ap.add_argument("--quiet-wait", type=float, default=0.0, metavar="S",
                    help="before each measurement wait up to S s for a quiet second")
    ap.add_argument("--nice", type=int, default=0, help="niceness of children and hogs")
    ap.add_argument("--json", type=Path, help="write every result here")
    a = ap.parse_args()
    if a.child:
        child(json.loads(a.child))
        return
    ncpu = len(os.sched_getaffinity(0))
    print(f"soak: {ncpu} cores, configs {a.configs}, load average {os.getloadavg()[0]:.2f}",
          flush=True)
    cap = {"timeout": a.timeout, "rss_cap": a.rss_cap}
    if a.nice:
        _set_nice(a.nice)
    try:
        _phases(a, ncpu, cap)
    finally:
        if a.nice:
            _set_nice(0)


def _set_nice(n: int) -> None:
    """Niceness of this process and its children; where the kernel groups processes by
    session (sched_autogroup), of this session's group, which is what other sessions'
    processes compete with."""
    try:
        with open("/proc/self/autogroup", "w") as f:
            f.write(str(n))
    except OSError:
        os.setpriority(os.PRIO_PROCESS, 0, n)


def _speed_line(label: str, cfg: str, row: dict) -> str:
    parts = []
    for th, r in row.items():
        if "ns_ps" not in r:
            parts.append(f"{th}: {r.get('killed') or r.get('error')}")
            continue
        used = f" (used {r['threads_used']})" if th == "default" else ""
        parts.append(f"{th}{used} {r['ns_ps']:7.1f}{_mark(r)}")
    speed = ""
    if "1" in row and "ns_ps" in row["1"]:
        speed = "  speed vs 1 thread: " + " ".join(
            f"{th} {row['1']['ns_ps'] / r['ns_ps']:.2f}" for th, r in row.items()
            if th != "1" and "ns_ps" in r)
    layer = next((r["layer"] for r in row.values() if r.get("layer")), "?")
    bg = "/".join(f"{r['background_cores']:.2f}" for r in row.values())
    return (f"{label} {cfg:12s} layer={layer:9s} threads: " + "  ".join(parts) + speed
            + f"  background {bg} cores")


def _median(v: list[float]) -> float:
    v = sorted(v)
    return 0.5 * (v[(len(v) - 1) // 2] + v[len(v) // 2])


def _speed_summary(results: list[dict], configs: list[str], threads: list[str]) -> None:
    print("\nspeed summary: median ns per particle-step over the repeats not marked * (all "
          "repeats where every one is marked); in brackets the speed vs 1 thread", flush=True)
    for hogs_on in (False, True):
        for cfg in configs:
            cells = []
            med = {}
            for th in threads:
                rs = [r for r in results if r["config"] == cfg and r["thread_arg"] == th
                      and (r["hogs"] > 0) == hogs_on and "ns_ps" in r]
                clean = [r for r in rs if r["background_cores"] <= 0.1]
                use = clean or rs
                if not use:
                    cells.append(f"{th}: -")
                    continue
                med[th] = _median([r["ns_ps"] for r in use])
                cells.append(f"{th} {med[th]:7.1f}{' ' if clean else '*'} (n={len(use)})")
            rel = ""
            if "1" in med:
                rel = "  [" + " ".join(f"{th} {med['1'] / med[th]:.2f}" for th in med
                                       if th != "1") + "]"
            print(f"{'hog  ' if hogs_on else 'quiet'} {cfg:12s} " + "  ".join(cells) + rel,
                  flush=True)


def _phases(a, ncpu: int, cap: dict) -> None:
    results = []
    if "speed" in a.phases:
        print(f"\nspeed: {a.speed_sample} sample, ns per particle-step (lower is faster); "
              f"hog: {max(ncpu - 1, 1)} x `yes`; threads 'default': Simulation(threads=None)",
              flush=True)
        for hogs in (0, max(ncpu - 1, 1)):
            for rep in range(a.repeats):
                for cfg in a.configs:
                    row = {}
                    for th in a.threads:
                        r = measure(cfg, a.speed_sample, None if th == "default" else int(th),
                                    a.speed_steps, 1, 200, hogs=hogs, quiet_wait=a.quiet_wait,
                                    **cap)
                        r["phase"], r["rep"], r["thread_arg"] = "speed", rep, th
                        results.append(r)
                        row[th] = r
                    print(_speed_line(f"{'hog  ' if hogs else 'quiet'} rep {rep}", cfg, row),
                          flush=True)
        _speed_summary(results, a.configs, a.threads)
    for phase, sample, steps in (("soak-small", "small", a.small_steps),
                                 ("soak-demo", "demo", a.demo_steps)):
        if phase not in a.phases:
            continue
        print(f"\n{phase}: {steps} steps, 2 threads, last block / first block", flush=True)
        for cfg in a.configs:
            r = measure(cfg, sample, 2, steps, a.blocks, 1000, sub=a.sub, **cap)
            r["phase"] = phase
            results.append(r)
            print(_soak_line(r), flush=True)
    if a.json:
        a.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
