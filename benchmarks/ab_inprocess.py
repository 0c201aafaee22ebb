"""ab_inprocess: two versions of bondem in one process, their steps in turn: the
paired comparison that resolved the few-percent changes ``ab.py`` (two processes at once)
could not on this shared VM.

The base version (a git revision) is exported into a temporary folder as the package
``bondem_base`` (bondem's imports are all relative, so the copy imports itself only) and the
case's builder, read from its benchmark script, is run once for each package: two samples of
the same case in one process, on the same core, sharing its caches' ups and downs. Each
round runs ``--steps`` steps of one, then of the other (the order alternating), and gives
the ratio head / base of their times; the summary is the median of the rounds' ratios, its
quartiles, each side's fastest round, and whether the two states are still bitwise equal
(a change meant to keep the trajectory must print ``same state: True``).

Cases (one thread unless ``--threads``): ``bonded3d`` (``bonded3d.py``'s bonded crop of
10 238 spheres; ns per bond-step) and ``settle3d`` (``settle3d.py``'s settled pile of 40 960
spheres; ns per particle-step).

Usage: python benchmarks/ab_inprocess.py --base REV [--case bonded3d|settle3d]
       [--steps 30] [--rounds 30] [--threads 1]
e.g.   python benchmarks/ab_inprocess.py --base HEAD~1 --case bonded3d --rounds 40
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import tarfile
import tempfile
import time
import types
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def export_base(rev: str, into: Path) -> None:
    """``src/bondem`` of revision ``rev`` as the package ``into/bondem_base``."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/bondem"],
                         check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(into, filter="data")
    (into / "src" / "bondem").rename(into / "bondem_base")


def script_as(package: str, script: str) -> types.ModuleType:
    """The benchmark script ``script`` run as a module that imports ``package`` for bondem."""
    path = HERE / script
    src = path.read_text()
    if package != "bondem":
        src = (src.replace("import bondem\n", f"import {package}\n")
               .replace("from bondem ", f"from {package} ").replace("bondem.", package + "."))
    mod = types.ModuleType(f"{path.stem}_{package}")
    mod.__file__ = str(path)
    sys.modules[mod.__name__] = mod
    exec(compile(src, str(path), "exec"), mod.__dict__)
    return mod


def build(case: str, mod: types.ModuleType):
    """(the case's simulation on one thread, its unit count, the unit's name)."""
    if case == "bonded3d":
        xyzr = np.loadtxt(mod.packing(10300).with_suffix(".txt"))
        pairs = mod.bonded_pairs(xyzr)
        sim, _ = mod.build_bondem(xyzr, pairs, mod.time_step(xyzr[:, 3]), 1, False)
        return sim, len(pairs), "bond-step"
    params = mod.params()
    stem, width = mod.packing("settled")
    xyzr = np.loadtxt(stem.with_suffix(".txt"))
    return mod.build_bondem(xyzr, width, params, 1, None), len(xyzr), "particle-step"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the git revision to compare against")
    ap.add_argument("--case", choices=("bonded3d", "settle3d"), default="bonded3d")
    ap.add_argument("--steps", type=int, default=30, help="steps of each side a round")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--threads", type=int, default=1, help="threads of both samples")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    with tempfile.TemporaryDirectory() as tmp:
        export_base(a.base, Path(tmp))
        sys.path.insert(0, tmp)
        sims = {}
        for package in ("bondem", "bondem_base"):
            sim, units, unit = build(a.case, script_as(package, f"{a.case}.py"))
            sim.threads = a.threads
            sim.run(50)  # compile, and past the first rebuild
            sims[package] = sim
        best = dict.fromkeys(sims, float("inf"))
        ratios = []
        for r in range(a.rounds):
            t = {}
            for package in (("bondem", "bondem_base") if r % 2 else ("bondem_base", "bondem")):
                t0 = time.perf_counter()
                sims[package].run(a.steps)
                t[package] = (time.perf_counter() - t0) / a.steps
                best[package] = min(best[package], t[package])
            ratios.append(t["bondem"] / t["bondem_base"])
        head, base = sims["bondem"].particles, sims["bondem_base"].particles
        same = all(np.array_equal(getattr(head, k), getattr(base, k)) for k in ("x", "v", "q"))
    q1, q2, q3 = np.percentile(ratios, [25, 50, 75])
    print(f"{a.case}, head / {a.base}, {a.rounds} rounds of {a.steps} steps, "
          f"{a.threads} thread(s): "
          f"median {q2:.3f} (quartiles {q1:.3f}-{q3:.3f}); fastest round "
          f"{1e9 * best['bondem'] / units:.1f} against {1e9 * best['bondem_base'] / units:.1f}"
          f" ns per {unit}; same state: {same}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
