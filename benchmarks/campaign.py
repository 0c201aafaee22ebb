"""What a campaign costs beyond its cases: ``bondem sweep`` of N small cases on 1, 2, ...
workers of a LocalCluster.

For each worker count, a fresh campaign of ``--cases`` uniaxial cases (a ``--width`` x
2·width sample, replicas over packing seeds) runs as ``python -m bondem.cli sweep`` in a
subprocess; the numbers are the sweep's wall time, the sum of the cases' own wall times
(``wall_s`` in the table: what the cases cost, measured in the workers), the parallel
efficiency ``sum(case walls) / (wall × workers)`` and the fixed overhead
``wall − sum(case walls) / workers`` (importing, starting the cluster and its worker
processes, compiling once per host, closing). A re-run of the last campaign times the
"nothing to do" path (no cluster is started).

Usage: python benchmarks/campaign.py [--cases 8] [--workers 1 2] [--width 0.012]
       [--max-strain 0.001]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CAMPAIGN = """
name = "bench"
[set]
sample.width = {width}
sample.height = {height}
loading.max_strain = {strain}
output.vtk_every = 0
output.plots = false
[replicas]
count = {cases}
"""


def sweep(path: Path, out: Path, workers: int) -> float:
    cmd = [sys.executable, "-m", "bondem.cli", "sweep", str(path), "--out", str(out),
           "--workers", str(workers), "--no-progress", "--dashboard", "none"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"sweep failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=8)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--width", type=float, default=0.012)
    ap.add_argument("--max-strain", type=float, default=0.001)
    a = ap.parse_args()
    from bondem.campaign import table

    with tempfile.TemporaryDirectory(prefix="bondem-bench-") as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(CAMPAIGN.format(width=a.width, height=2 * a.width,
                                        strain=a.max_strain, cases=a.cases))
        for w in a.workers:
            out = Path(tmp) / f"w{w}"
            wall = sweep(path, out, w)
            rows = table.read(out / table.PARQUET)
            cases = sum(r["wall_s"] for r in rows)
            print(json.dumps({
                "workers": w, "cases": len(rows), "n_particles": rows[0]["n_particles"],
                "wall_s": round(wall, 2), "case_wall_sum_s": round(cases, 2),
                "efficiency": round(cases / (wall * w), 3),
                "overhead_s": round(wall - cases / w, 2)}), flush=True)
        again = sweep(path, out, a.workers[-1])
        print(json.dumps({"rerun_nothing_to_do_s": round(again, 2)}), flush=True)


if __name__ == "__main__":
    main()
