"""Command line.

    bondem run SCENARIO.toml --out DIR [--set key=value ...]   run a laboratory test
    bondem resume DIR                                          finish an interrupted run
    bondem demo [--out DIR]                                    the flagship (defaults)
    bondem check SCENARIO.toml [--set ...]                     validate only
    bondem envelope --criterion paraboloid --out DIR           bonded-pair failure envelope

Exit codes: 0 done, 2 bad input (the message names the key, value and what is allowed),
3 the run blew up (the last good checkpoint and the outputs so far are kept), 128 + signal
number when SIGINT/SIGTERM interrupted it (a checkpoint was written: ``bondem resume DIR``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .validation import BondemInputError

EXIT_INPUT = 2
EXIT_BLOWUP = 3


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="bondem", description="2D DEM for cohesive granular "
                                 "media: glued samples, bonds, failure")
    sub = ap.add_subparsers(dest="cmd", required=True)

    def common(p, scenario: bool = True):
        if scenario:
            p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                           help="override a scenario key, e.g. loading.max_strain=0.01")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.add_argument("--stop-after", type=int, default=None, metavar="STEPS",
                       help="stop (with a checkpoint) after this many steps")

    r = sub.add_parser("run", help="run a scenario file into an output folder")
    r.add_argument("scenario", type=Path)
    r.add_argument("--out", type=Path, required=True)
    common(r)
    s = sub.add_parser("resume", help="continue an interrupted run from its checkpoint")
    s.add_argument("out", type=Path)
    common(s, scenario=False)
    d = sub.add_parser("demo", help="the flagship: a glued sample in uniaxial compression")
    d.add_argument("--out", type=Path, default=Path("results/demo"))
    common(d)
    c = sub.add_parser("check", help="validate a scenario file without running it")
    c.add_argument("scenario", type=Path)
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    e = sub.add_parser("envelope", help="bonded-pair tests along displacement paths: "
                       "failure points over the analytic criterion surface")
    from .scenarios.bonded_pair import add_arguments

    add_arguments(e)
    return ap


def _summary_line(s: dict) -> str:
    keys = ("status", "test", "n_particles", "n_bonds", "steps", "peak_stress_Pa",
            "strain_at_peak", "young_modulus_Pa", "broken_bonds_by_mode")
    return json.dumps({k: s.get(k) for k in keys}, indent=1)


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    from .health import BlowUpError
    from .scenarios import runner, schema

    try:
        if a.cmd == "check":
            sc = schema.load(a.scenario, a.set)
            print(f"{a.scenario}: valid ({sc.test} test)")
            return 0
        if a.cmd == "envelope":
            from .scenarios.bonded_pair import cli_envelope

            cli_envelope(a)  # prints one line per path
            return 0
        progress = not a.no_progress
        if a.cmd == "resume":
            s = runner.resume(a.out, progress=progress, stop_after=a.stop_after)
            out = a.out
        else:
            sc = schema.load(a.scenario if a.cmd == "run" else None, a.set)
            out = a.out
            s = runner.run(sc, out, progress=progress, stop_after=a.stop_after)
    except BondemInputError as e:
        print(f"bondem: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except (BlowUpError, FloatingPointError) as e:
        print(f"bondem: the run blew up: {e}\nthe last good checkpoint and the outputs so far "
              "are kept", file=sys.stderr)
        return EXIT_BLOWUP
    except runner.RunInterruptedError as e:
        print(f"bondem: {e}", file=sys.stderr)
        return 128 + e.signum if e.signum else 0
    except KeyboardInterrupt:  # SIGINT outside the step loop (building the sample, loading)
        print("bondem: interrupted outside the step loop; the files written so far are "
              "intact (`bondem resume DIR` continues from the checkpoint if there is one)",
              file=sys.stderr)
        return 128 + 2
    print(_summary_line(s))
    print(f"results written to {out}/ (summary.json, history.csv, breaks.csv, figures, "
          "checkpoint.npz)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
