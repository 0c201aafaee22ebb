"""Command line: ``bondem demo [--out DIR]``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bondem", description="2D DEM for cohesive granular media")
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("demo", help="run the flagship example and write its results")
    d.add_argument("--out", type=Path, default=Path("results/demo"))
    d.add_argument("--n", type=int, default=2000, help="number of disks")
    d.add_argument("--steps", type=int, default=60_000)
    a = ap.parse_args(argv)
    if a.cmd == "demo":
        from .demo import run_demo

        s = run_demo(a.out, n=a.n, steps=a.steps)
        print(json.dumps({k: s[k] for k in ("n_particles", "steps", "weight_N",
                                            "floor_force_N", "energy_balance_error_rel")},
                         indent=1))
        print(f"results written to {a.out}/ (summary.json, history.csv, pile.png)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
