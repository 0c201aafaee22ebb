"""Example: the engine's flagship, a pile of 2000 disks settling in a box.

Run: python examples/settle_pile.py [OUT_DIR]   (the same as `bondem demo --out OUT_DIR`)
"""

import sys
from pathlib import Path

from bondem.demo import run_demo

if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/settle_pile")
    summary = run_demo(out)
    print(f"floor force {summary['floor_force_N']:.4g} N for a weight of "
          f"{summary['weight_N']:.4g} N; results in {out}/")
