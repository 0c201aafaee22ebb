"""Example: the flagship scenario scripted from Python instead of the command line.

A glued sample (paraboloid bonds with Weibull-scattered strengths) in uniaxial compression
until failure, smaller than `bondem demo` so it runs in well under a minute. Shows how to
take a scenario file, override keys, run it and read the results back.

Run: python examples/glued_compression.py [OUT_DIR]
"""

import json
import sys
from pathlib import Path

from bondem.scenarios import runner, schema

SCENARIO = Path(__file__).resolve().parent / "scenarios" / "uniaxial.toml"


def main(out: Path) -> dict:
    sc = schema.load(SCENARIO, ["sample.width=0.03", "sample.height=0.06",
                                "output.vtk_every=0"])
    summary = runner.run(sc, out, progress=False)
    print(json.dumps({k: summary[k] for k in ("peak_stress_Pa", "strain_at_peak",
                                              "young_modulus_Pa", "broken_bonds_by_mode")}))
    return summary


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/glued_compression"))
