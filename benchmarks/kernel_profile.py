"""kernel_profile: where the time of a benchmark's step goes, kernel by kernel, sampled by
Linux ``perf`` on the compiled code.

perf cannot name numba's JIT code by itself. This script compiles the kernels afresh (an
empty ``NUMBA_CACHE_DIR``: kernels loaded from numba's cache keep no module to read names
from), runs ``--steps`` steps of a benchmark's case under ``perf record -p`` (this process
only, the timed steps only), then writes ``/tmp/perf-PID.map`` (every function of
every compiled kernel's module, by address, named "module.kernel:function"; the bodies of
``prange`` loops are "prange-body") and prints perf's report by symbol. numba gives no
function sizes, so a function runs to the next named address: a sample in code that no
kernel's module names (a helper compiled apart) is charged to the named function below it,
which shows as an unlikely name (an ``NRT_incref``, say). Needs ``perf`` on
the PATH and ``kernel.perf_event_paranoid`` ≤ 2 (as root, any).

Cases: ``bonded2d`` (``bonded2d.py``'s 10 000 bonded disks, from its start), ``settle3d``
(``settle3d.py``'s settled pile of 40 960 spheres, after its warm-up) and ``bonded3d``
(``bonded3d.py``'s bonded crop of ~10 300 spheres, from its start).

Usage: python benchmarks/kernel_profile.py [bonded2d|settle3d|bonded3d] [--steps 2000]
       [--threads 1] [--top 15]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def short(fn: str) -> str:
    """'bonds.kernel._bonds' from numba's mangled name (Itanium: length-prefixed parts)."""
    if "parfor_gufunc" in fn:
        return "prange-body"
    m = re.match(r"_ZN(.*?)B\d", fn)
    s, parts = (m.group(1) if m else ""), []
    while s[:1].isdigit():
        k = re.match(r"\d+", s).group(0)
        parts.append(s[len(k): len(k) + int(k)])
        s = s[len(k) + int(k):]
    return ".".join(parts[-2:]) if parts else fn[:40]


def write_map() -> int:
    from numba.core.dispatcher import Dispatcher

    import bondem.engine as E

    kernels = {id(v): v for name, mod in list(sys.modules.items()) if name.startswith("bondem")
               for v in list(vars(mod).values()) if isinstance(v, Dispatcher)}
    for table in (E.KERNELS, E.PERIODIC_KERNELS, E.SERIAL_KERNELS):
        kernels.update({id(v): v for ns in table.values() for v in vars(ns).values()})
    rows: dict[int, str] = {}
    for d in kernels.values():
        label = d.py_func.__module__.split(".")[-1] + "." + d.py_func.__qualname__
        for cres in d.overloads.values():
            lib = cres.library
            for f in lib._final_module.functions:
                if not f.is_declaration:
                    a = lib.get_pointer_to_function(f.name)
                    if a and a not in rows:
                        rows[a] = f"{label}:{short(f.name)}"
    addrs = sorted(rows)
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for k, a in enumerate(addrs):
            size = min(addrs[k + 1] - a if k + 1 < len(addrs) else 1 << 16, 1 << 22)
            fh.write(f"{a:x} {size:x} {rows[a]}\n")
    return len(addrs)


def build(case: str, threads: int):
    """The case's simulation, compiled and warmed up outside the sampled window."""
    import numpy as np

    if case == "bonded2d":
        import bonded2d

        sim = bonded2d.build(threads)[0]
        sim.run(10)
    elif case == "settle3d":
        import settle3d

        stem, width = settle3d.packing("settled")
        sim = settle3d.build_bondem(np.loadtxt(stem.with_suffix(".txt")), width,
                                    settle3d.params(), threads, settle3d.SKIN)
        sim.run(settle3d.NWARM)
    else:
        import bonded3d

        xyzr = np.loadtxt(bonded3d.packing(10300).with_suffix(".txt"))
        sim = bonded3d.build_bondem(xyzr, bonded3d.bonded_pairs(xyzr),
                                    bonded3d.time_step(xyzr[:, 3]), threads, False)[0]
        sim.run(10)
    return sim


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case", nargs="?", default="bonded2d",
                    choices=("bonded2d", "settle3d", "bonded3d"))
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--top", type=int, default=15)
    a = ap.parse_args(argv)
    cache = tempfile.mkdtemp(prefix="bondem-profile-")
    os.environ["NUMBA_CACHE_DIR"] = cache  # before numba is imported: compile afresh
    sim = build(a.case, a.threads)
    data = Path(cache) / "perf.data"
    perf = subprocess.Popen(["perf", "record", "-F", "4000", "-p", str(os.getpid()), "-o",
                             str(data)], stderr=subprocess.DEVNULL)
    time.sleep(0.5)  # perf attached
    t0 = time.perf_counter()
    sim.run(a.steps)
    wall = time.perf_counter() - t0
    perf.send_signal(2)
    perf.wait()
    n = write_map()
    print(f"{a.case}: {a.steps} steps on {a.threads} thread(s): {1e3 * wall / a.steps:.3f} ms/step "
          f"({n} compiled functions named)")
    report = subprocess.run(["perf", "report", "-i", str(data), "--no-children", "--sort",
                             "sym", "--stdio"], capture_output=True, text=True).stdout
    lines = [ln for ln in report.splitlines() if "%" in ln and not ln.startswith("#")]
    print("\n".join(ln[:140] for ln in lines[: a.top]))
    shutil.rmtree(cache, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
