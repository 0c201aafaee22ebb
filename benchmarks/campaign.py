"""What a campaign costs beyond its work: ``bondem sweep`` of N cases on 1, 2, ... workers
of a LocalCluster, against the single-core work of its cases and of its packing tasks.

For each worker count, a fresh campaign of ``--cases`` cases of ``--scenario`` (default the
flagship, ``examples/scenarios/uniaxial.toml``; ``--width`` x ``--height`` sample, loaded
to ``--max-strain`` at ``--strain-rate``; replicas over packing seeds, so every case has
its own packing) runs as ``python -m bondem.cli sweep`` in a subprocess. Each case waits
for a Dask task that compacts its packing (``campaign.case.prepare_packing``), then bonds
and loads it. Reported, per worker count:

* ``wall_s``: the sweep's wall time (the subprocess: importing, starting the cluster and its
  worker processes, compiling once per host, the packing tasks, the cases, closing);
* ``cases_s``: the cases' own wall times summed (``wall_s`` of each ``case.json``: bonding
  and loading, the packing read from the campaign's folder), with the shortest and longest;
* ``packings_s``: the packing tasks' wall times summed (``packings/KEY.task.json``, written
  by the task that compacted it), and their number;
* ``warmup_s``: the compilation before the cases fan out (the sweep's "compiled on" lines);
* ``ratio``: ``wall / ((cases_s + packings_s) / workers)``, the campaign against the ideal
  spread of its own single-core work (every worker runs one numba thread), and
  ``ratio_1w_work``: the same with the work measured in the 1-worker campaign;
* ``vs_1w_wall``: ``wall / (wall of the 1-worker campaign / workers)``, the speed-up
  criterion of issue 18 (on 2 cores, 8 cases of >= 60 s each: at most 1.15).

A re-run of the last campaign times the "nothing to do" path (no cluster is started).

Usage: python benchmarks/campaign.py [--cases 8] [--workers 1 2] [--scenario FILE]
       [--width 0.012] [--height 2*width] [--max-strain 0.001] [--strain-rate R]
       [--out DIR]   (DIR keeps the campaigns; default a temporary folder)
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "scenarios" / "uniaxial.toml"

CAMPAIGN = """
name = "bench"
scenario = {scenario}
[set]
sample.width = {width}
sample.height = {height}
loading.max_strain = {strain}
{rate}output.vtk_every = 0
output.plots = false
[replicas]
count = {cases}
"""


def sweep(path: Path, out: Path, workers: int) -> tuple[float, str]:
    cmd = [sys.executable, "-m", "bondem.cli", "sweep", str(path), "--out", str(out),
           "--workers", str(workers), "--no-progress", "--dashboard", "none"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"sweep failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return wall, r.stdout


def measure(out: Path, wall: float, stdout: str, workers: int) -> dict:
    """The figures of one finished campaign in ``out`` (the module's text)."""
    from bondem.campaign import table

    rows = table.read(out / table.PARQUET)
    walls = [float(r["wall_s"]) for r in rows]
    tasks = [json.loads(p.read_text()) for p in sorted((out / "packings").glob("*.task.json"))]
    threads = set()
    for r in rows:
        rec = json.loads((out / r["folder"] / "case.json").read_text())
        threads.add((rec.get("worker") or {}).get("numba_threads"))
    warm = [float(x) for x in re.findall(r"^compiled on .* in ([0-9.]+) s", stdout, re.M)]
    cases, packings = sum(walls), sum(t["wall_s"] for t in tasks)
    return {"workers": workers, "cases": len(rows), "n_particles": rows[0]["n_particles"],
            "status": sorted({r["status"] for r in rows}), "numba_threads": sorted(threads),
            "wall_s": wall, "cases_s": cases, "case_min_s": min(walls),
            "case_max_s": max(walls), "packings": len(tasks), "packings_s": packings,
            "warmup_s": max(warm, default=0.0), "work_s": cases + packings,
            "ratio": wall / ((cases + packings) / workers)}


def markdown(results: list[dict]) -> str:
    lines = ["| workers | cases | disks | wall [s] | cases Σ [s] (min–max) | packings Σ [s] (n) "
             "| warm-up [s] | wall / ((cases + packings) / workers) | same, 1-worker work "
             "| wall / (1-worker wall / workers) |", "|" + "---|" * 10]
    for m in results:
        opt = [f"{m[k]:.3f}" if k in m else "—" for k in ("ratio_1w_work", "vs_1w_wall")]
        lines.append(f"| {m['workers']} | {m['cases']} | {m['n_particles']} | {m['wall_s']:.1f} "
                     f"| {m['cases_s']:.1f} ({m['case_min_s']:.1f}–{m['case_max_s']:.1f}) "
                     f"| {m['packings_s']:.1f} ({m['packings']}) | {m['warmup_s']:.1f} "
                     f"| {m['ratio']:.3f} | {opt[0]} | {opt[1]} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--scenario", type=Path, default=FLAGSHIP,
                    help="the base scenario file (default: the flagship uniaxial test)")
    ap.add_argument("--width", type=float, default=0.012, help="sample width [m]")
    ap.add_argument("--height", type=float, default=None,
                    help="sample height [m] (default: 2 x width)")
    ap.add_argument("--max-strain", type=float, default=0.001)
    ap.add_argument("--strain-rate", type=float, default=None,
                    help="loading.strain_rate [1/s] (default: the scenario's)")
    ap.add_argument("--out", type=Path, default=None,
                    help="keep the campaigns in this folder (default: a temporary one)")
    a = ap.parse_args()
    a.workers = sorted(set(a.workers))
    height = a.height if a.height is not None else 2 * a.width
    rate = "" if a.strain_rate is None else f"loading.strain_rate = {a.strain_rate!r}\n"
    with tempfile.TemporaryDirectory(prefix="bondem-bench-") as tmp:
        root = a.out or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        path = root / "bench.toml"
        path.write_text(CAMPAIGN.format(
            scenario=json.dumps(str(a.scenario.resolve())), width=a.width, height=height,
            strain=a.max_strain, rate=rate, cases=a.cases))
        results = []
        for w in a.workers:
            out = root / f"w{w}"
            if out.exists():
                raise SystemExit(f"{out} exists: give an empty --out")
            wall, stdout = sweep(path, out, w)
            m = measure(out, wall, stdout, w)
            one = next((r for r in results if r["workers"] == 1), m if w == 1 else None)
            if one is not None:
                m["ratio_1w_work"] = wall / (one["work_s"] / w)
                m["vs_1w_wall"] = wall / (one["wall_s"] / w)
            results.append(m)
            print(json.dumps({k: round(v, 3) if isinstance(v, float) else v
                              for k, v in m.items()}), flush=True)
        again, _ = sweep(path, out, a.workers[-1])
        print(json.dumps({"rerun_nothing_to_do_s": round(again, 2)}), flush=True)
        print(markdown(results))


if __name__ == "__main__":
    main()
