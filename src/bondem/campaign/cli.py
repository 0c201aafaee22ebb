"""``bondem sweep CAMPAIGN.toml --out DIR``: the command line of campaigns.

Exit codes:

* 0: every case finished;
* 2: bad input: the campaign file, an option, a campaign larger than ``--max-cases``, a case
  folder that is a symbolic link out of ``--out``; nothing is run;
* 4: the campaign ran but some cases did not finish: failed, blown up, interrupted by an I/O
  fault (a full disk...: the next sweep resumes them from their checkpoints), or locked by
  another process; the table says which and why;
* 5: the campaign's own files (``campaign.json``, the results table, the ``cases`` and
  ``packings`` folders, a packing) cannot be written: a one-line message says which and
  why (a read-only or full ``--out``); what finished is kept;
* 128 + signal after SIGINT/SIGTERM (the cases that were running resume from their
  checkpoints when the same command runs again).

On every exit after the campaign is read (0, 4, 5, 128 + signal), the results table is
written again from the case folders (where the disk lets it: else 5).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from .cluster_cli import add_arguments as cluster_arguments
from .cluster_cli import options

EXIT_INCOMPLETE = 4
EXIT_WRITE = 5


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("campaign", type=Path, help="the campaign file (TOML)")
    p.add_argument("--out", type=Path, required=True, help="the campaign's output folder")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="change a scenario key of every case (after the file's [set])")
    cluster_arguments(p)
    r = p.add_argument_group("run")
    r.add_argument("--retry-failed", action="store_true",
                   help="run failed and blown-up cases again (from their start; a case "
                        "failed by I/O faults resumes from its checkpoint)")
    r.add_argument("--max-cases", type=int, default=None, metavar="N",
                   help="refuse a campaign of more than N cases, counted before anything "
                        "is expanded (default 100000)")
    r.add_argument("--dry-run", action="store_true",
                   help="list the cases (JSON lines: status, values, the packing each "
                        "shares) and how many packings they need; run nothing")
    r.add_argument("--no-warmup", action="store_true",
                   help="do not compile once per host before the cases fan out")
    r.add_argument("--no-progress", action="store_true",
                   help="one line per case instead of the progress bar")


def packing(c) -> str | None:
    """The first ``spec.KEY_CHARS`` characters of the packing key of case ``c``
    (``preparation.packing_key``: cases with the same one share their sample); None for a
    case the schema refused."""
    from ..scenarios import preparation, schema
    from ..validation import BondemInputError
    from .spec import KEY_CHARS

    if c.error is not None or c.scenario is None:
        return None
    try:
        return preparation.packing_key(schema.validate(c.scenario, f"case {c.index}"))[
            :KEY_CHARS]
    except BondemInputError:
        return None


class _Terminated(KeyboardInterrupt):
    signum = signal.SIGTERM


def cli_strength(a: argparse.Namespace) -> int:
    """Run ``bondem strength`` (``strength_campaign``): the sweep, then ``strength.json`` and
    its figures; prints the peak c and φ of each confined test."""
    from . import strength
    from . import strength_campaign as S

    code = cli_sweep(a, S.load)
    if code not in (0, EXIT_INCOMPLETE):
        return code
    if a.dry_run or a.print_job:
        return code
    result = S.report(S.load(a.campaign, a.set), a.out)
    for test, block in result["tests"].items():
        for state, b in block.items():
            if isinstance(b, dict) and "fit" in b:
                print(strength.format_fit(test, state, b["fit"]))
    print(f"strength written to {a.out / 'strength.json'} (and strength_*.png)")
    return code


def cli_sweep(a: argparse.Namespace, loader=None) -> int:
    """Run ``bondem sweep``; returns the exit code (BondemInputError propagates: exit 2).
    ``loader``: what reads the file into a campaign (default ``spec.load``)."""
    from . import case as C
    from . import cluster, run, spec

    opts = options(a)
    if a.print_job:
        print(cluster.job_script(opts, a.out))
        return 0
    most = getattr(a, "max_cases", None)
    camp = (loader or spec.load)(a.campaign, a.set,
                                 max_cases=spec.MAX_CASES if most is None else most)
    if a.dry_run:
        run.check_folders(camp, a.out)
        shared: dict[str, list[int]] = {}
        for c in camp.cases:
            status, _, problem = C.state(a.out / c.folder, c.key)
            key = packing(c)
            if key is not None:
                shared.setdefault(key, []).append(c.index)
            print(json.dumps({"case": c.index, "key": c.key[:spec.KEY_CHARS],
                              "status": status or "pending", "values": c.values,
                              "seed": c.seed, "packing": key,
                              **({"error": c.error} if c.error else {}),
                              **({"problem": problem} if problem else {})}))
        n = sum(len(v) for v in shared.values())
        print(json.dumps({"summary": f"{len(shared)} packing(s) for {n} case(s)"
                          + (f" ({len(camp.cases) - n} refused: no packing)"
                             if n < len(camp.cases) else ""),
                          "packings": len(shared), "cases": n, "shared": shared}))
        return 0

    def terminate(signum, frame):
        raise _Terminated()

    old = signal.signal(signal.SIGTERM, terminate)
    try:
        outcome = run.sweep(camp, a.out, opts, retry_failed=a.retry_failed,
                            progress=not a.no_progress, warmup=not a.no_warmup)
    except KeyboardInterrupt as e:
        signum = getattr(e, "signum", signal.SIGINT)
        print(f"bondem sweep: interrupted; the table holds the cases finished so far, and "
              f"the same command goes on from there ({a.out})", file=sys.stderr)
        return 128 + int(signum)
    except OSError as e:  # the campaign's own files (CampaignWriteError), or an I/O fault
        if not isinstance(e, run.CampaignWriteError) and C.fault(e) is None:
            raise
        print(f"bondem sweep: {e}; the cases finished so far are kept, and the same "
              f"command goes on from there once {a.out} can be written", file=sys.stderr)
        return EXIT_WRITE
    finally:
        signal.signal(signal.SIGTERM, old)
    if outcome.write_error:
        print(f"bondem sweep: {outcome.write_error}", file=sys.stderr)
        return EXIT_WRITE
    return 0 if outcome.complete else EXIT_INCOMPLETE
