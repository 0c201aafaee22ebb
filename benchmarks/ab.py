"""ab: one benchmark command run for two versions of bondem at the same time, one core each,
the cores swapped every round: a paired comparison that the machine's drift cancels out of.

On a shared 2-core VM whose speed drifts by tens of percent within minutes, a benchmark run
before a change and another after it cannot resolve a 10 % difference. Here the base version
(a git revision, checked out into a temporary worktree) and this checkout run the same
one-thread command simultaneously, each pinned to its own core (``sched_setaffinity``: bondem
then runs one thread, ``parallel.available_cpus``), and the two swap cores each round. Each
round gives a ratio head / base of the metric; the summary is the median of those ratios and
their range, and each side's best.

The metric is read from the command's output with ``--metric``, a regular expression whose
first group is a number (default: ``"wall_s": X``, the timed part of the JSON rows of
``settle2d.py``, ``bonded2d.py``; the first match in a round's output); lower is better.
Each side imports bondem from its own ``src/`` (``PYTHONPATH``) with this checkout's Python.

Usage: python benchmarks/ab.py --base REV [--rounds 3] [--metric REGEX] -- COMMAND ...
e.g.   python benchmarks/ab.py --base HEAD~1 -- benchmarks/settle2d.py --n 40000 \\
           --threads 1 --no-lammps --skins 0.0004 --repeats 1
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
METRIC = r'"wall_s": ([0-9.eE+-]+)'


def run_on(core: int, tree: Path, command: list[str], metric: re.Pattern) -> float:
    """``command`` run in ``tree`` on CPU ``core``, with that tree's bondem; its metric."""
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), NUMBA_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, *command], cwd=tree, env=env, capture_output=True,
                          text=True, preexec_fn=lambda: os.sched_setaffinity(0, {core}))
    m = metric.search(proc.stdout)
    if proc.returncode != 0 or m is None:
        raise SystemExit(f"{tree}: {' '.join(command)} failed (exit {proc.returncode}) or "
                         f"printed no match of {metric.pattern!r}:\n{proc.stdout[-2000:]}\n"
                         f"{proc.stderr[-2000:]}")
    return float(m.group(1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the git revision to compare against")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--metric", default=METRIC, help="regex, first group: lower is better")
    ap.add_argument("command", nargs=argparse.REMAINDER,
                    help="-- then the script (relative to the tree) and its arguments")
    a = ap.parse_args(argv)
    command = a.command[1:] if a.command[:1] == ["--"] else a.command
    if not command:
        ap.error("no command after --")
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        raise SystemExit(f"ab needs 2 CPUs to run both sides at once; this process has {cores}")
    metric = re.compile(a.metric)
    tmp = Path(tempfile.mkdtemp(prefix="bondem-ab-"))
    base = tmp / "base"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base),
                    a.base], check=True)
    shared = ROOT.parent / "shared"  # the peers' inputs, found as ../shared from a tree
    if shared.exists() and not (tmp / "shared").exists():
        (tmp / "shared").symlink_to(shared)
    try:
        ratios, best = [], {"base": float("inf"), "head": float("inf")}
        with ThreadPoolExecutor(2) as pool:
            for r in range(a.rounds):
                c_base, c_head = (cores[0], cores[1]) if r % 2 == 0 else (cores[1], cores[0])
                fb = pool.submit(run_on, c_base, base, command, metric)
                fh = pool.submit(run_on, c_head, ROOT, command, metric)
                vb, vh = fb.result(), fh.result()
                best["base"], best["head"] = min(best["base"], vb), min(best["head"], vh)
                ratios.append(vh / vb)
                print(f"round {r + 1}: base {vb:.4g} (CPU {c_base}), head {vh:.4g} "
                      f"(CPU {c_head}), head/base {vh / vb:.3f}", flush=True)
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                       check=False)
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"head/base: median {statistics.median(ratios):.3f} (range {min(ratios):.3f}–"
          f"{max(ratios):.3f}, {a.rounds} rounds); best base {best['base']:.4g}, best head "
          f"{best['head']:.4g} (base {a.base})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
