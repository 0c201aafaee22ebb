"""Command line::

    bondem run SCENARIO.toml --out DIR [--set key=value ...]   run a laboratory test
               [--packings DIR]                                (share prepared packings)
    bondem resume DIR [--import MODULE ...]                    finish an interrupted run
    bondem demo [--out DIR]                                    the flagship (defaults)
    bondem check SCENARIO.toml [--set ...]                     validate, and estimate the
                                                               disks, steps, wall time
    bondem keys [SECTION]                                      every scenario key: type,
                                                               default, range, unit
    bondem --version
    bondem envelope --criterion paraboloid --out DIR           bonded-pair failure envelope
    bondem info                                                versions, threading layer,
                                                               threads, cache directory
    bondem sweep CAMPAIGN.toml --out DIR [--cluster slurm ...]  a campaign of cases on Dask
                                                               (exit 4: some cases did not
                                                               finish; the table says why)
    bondem strength STRENGTH.toml --out DIR [...]              c and φ with intervals from
                                                               tests at several confinements
    bondem plot DIR X Y [--by KEY] [--out FILE.png]            any column of a campaign's
                                                               results table against another

Exit codes: 0 done, 2 bad input (the message names the key, value and what is allowed; an
``--out`` that holds an earlier run without ``--force``, that cannot be created or
written, or that another bondem process is running in), 3 the run blew up (the last good
checkpoint and the outputs so far are kept), 5 an I/O error during the run (disk full...:
the files written so far, each written atomically, and the last good checkpoint are kept),
128 + signal number when SIGINT/SIGTERM interrupted it (a checkpoint was written:
``bondem resume DIR``).

One process per run folder: ``run`` (``--force``'s clearing included) and ``resume`` hold a
lock on ``DIR/.bondem-run.lock`` for the whole run. ``--force`` removes only the files the
folder's manifest (``.bondem-manifest.json``) says bondem wrote, and names what it keeps.

The command leaves through ``os._exit`` once its outputs are written and stdout/stderr are
flushed: the process ends when its work is done, whatever the threading layer does at
interpreter shutdown (TBB can spin there for ever, numba issue #10556). ``main(argv)`` called
with a list (from Python, tests) returns the exit code instead.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from pathlib import Path

from .validation import BondemInputError

EXIT_INPUT = 2
EXIT_BLOWUP = 3
EXIT_IO = 5


def _parser() -> argparse.ArgumentParser:
    from ._version import __version__

    ap = argparse.ArgumentParser(prog="bondem", description="2D DEM for cohesive granular "
                                 "media: glued samples, bonds, failure")
    ap.add_argument("--version", action="version", version=f"bondem {__version__}")
    sub = ap.add_subparsers(dest="cmd", required=True)

    def common(p, scenario: bool = True):
        if scenario:
            p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                           help="override a scenario key, e.g. loading.max_strain=0.01")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.add_argument("--stop-after", type=int, default=None, metavar="STEPS",
                       help="stop (with a checkpoint) after this many steps")

    force_help = ("clear the outputs of an earlier run in --out first (without it a "
                  "non-empty --out is refused)")
    r = sub.add_parser("run", help="run a scenario file into an output folder")
    r.add_argument("scenario", type=Path)
    r.add_argument("--out", type=Path, required=True)
    r.add_argument("--force", action="store_true", help=force_help)
    r.add_argument("--packings", type=Path, default=None, metavar="DIR",
                   help="a folder of prepared packings: take the sample from it when it "
                   "holds this scenario's, else store it there (runs that differ only in "
                   "the test, the bonds or the loading then compact once)")
    common(r)
    s = sub.add_parser("resume", help="continue an interrupted run from its checkpoint")
    s.add_argument("out", type=Path)
    s.add_argument("--import", action="append", default=[], dest="imports",
                   metavar="MODULE", help="import this module first (repeatable): the "
                   "checkpoint names wall velocity functions 'module:qualname' that resolve "
                   "only against modules already imported (loading imports nothing)")
    common(s, scenario=False)
    d = sub.add_parser("demo", help="the flagship: a glued sample in uniaxial compression")
    d.add_argument("--out", type=Path, default=Path("results/demo"))
    d.add_argument("--force", action="store_true", help=force_help)
    common(d)
    k = sub.add_parser("keys", help="every scenario key with its type, default, range and "
                       "unit")
    k.add_argument("section", nargs="?", default=None,
                   help="top, sample, contact, bond, loading or output (default: all)")
    c = sub.add_parser("check", help="validate a scenario file without running it")
    c.add_argument("scenario", type=Path)
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    c.add_argument("--no-estimate", action="store_true", help="validate only: no estimate "
                   "of the disks, steps and wall time (which runs a short calibration)")
    e = sub.add_parser("envelope", help="bonded-pair tests along displacement paths: "
                       "failure points over the analytic criterion surface")
    from .scenarios.bonded_pair import add_arguments

    add_arguments(e)
    i = sub.add_parser("info", help="versions, numba's threading layer, threads and cache "
                       "directory")
    i.add_argument("--json", action="store_true", help="one JSON object")
    w = sub.add_parser("sweep", help="a campaign: many cases of a scenario on Dask (local "
                       "processes, a scheduler, SLURM/PBS), one results table")
    from .campaign.cli import add_arguments as sweep_arguments

    sweep_arguments(w)
    st = sub.add_parser("strength", help="Mohr-Coulomb c and phi with intervals: a campaign "
                        "of tests at several confining pressures and seeds (the sweep's "
                        "options)")
    sweep_arguments(st)
    cal = sub.add_parser("calibrate", help="fit scenario parameters to target values (E, nu, "
                         "UCS, BTS, any summary key): a surrogate-guided series of campaigns "
                         "(the sweep's options)")
    from .campaign.calibrate_cli import add_arguments as calibrate_arguments

    calibrate_arguments(cal)
    pl = sub.add_parser("plot", help="any column of a campaign's results table against any "
                        "other (--by KEY: one series per value)")
    from .campaign.plot import add_arguments as plot_arguments

    plot_arguments(pl)
    return ap


def info() -> dict:
    """What ``bondem info`` prints: the facts of this installation and this process."""
    import platform

    import numba
    import numpy

    from . import __version__, engine, parallel

    try:
        cache = str(engine.first_half._cache._cache_path)
    except AttributeError:  # numba's internals moved
        cache = numba.config.CACHE_DIR or "(numba's default: __pycache__ beside the sources)"
    d = {"bondem": __version__, "python": platform.python_version(),
         "numba": numba.__version__, "numpy": numpy.__version__, **parallel.info(),
         "threads_now": parallel.default_threads(1 << 30, 0), "cache_dir": cache}
    return d


def _print_info(as_json: bool) -> None:
    d = info()
    if as_json:
        print(json.dumps(d, indent=1))
        return
    omp = " ".join(f"{k}={v}" for k, v in d["omp_settings"].items())
    quota = "none" if d["cpu_quota"] is None else f"{d['cpu_quota']:g} CPUs"
    print(f"bondem {d['bondem']}  python {d['python']}  numba {d['numba']}  "
          f"numpy {d['numpy']}")
    print(f"threading layer: {d['threading_layer']} (chosen by {d['layer_chosen_by']})"
          + (f"  {omp}" if omp else ""))
    print(f"threads: {d['available_cpus']} available (affinity {d['affinity_cpus']}, cgroup "
          f"quota {quota}; numba's pool {d['numba_threads']}); a large run would use "
          f"{d['threads_now']} now (cores busy with other processes are left out)")
    print(f"numba cache: {d['cache_dir']}")
    print("change the layer with BONDEM_THREADING_LAYER=omp|workqueue|tbb|default (or "
          "NUMBA_THREADING_LAYER)")


def _summary_line(s: dict) -> str:
    """The summary's headline numbers: those this test reports (the Brazilian test has no
    modulus, simple shear a shear modulus and shear strengths)."""
    keys = ("status", "test", "n_particles", "n_bonds", "steps", "peak_stress_Pa",
            "strain_at_peak", "young_modulus_Pa", "shear_modulus_Pa",
            "splitting_tensile_strength_Pa", "peak_deviator_Pa", "peak_shear_strength_Pa",
            "residual_shear_strength_Pa", "broken_bonds_by_mode")
    return json.dumps({k: s[k] for k in keys if s.get(k) is not None}, indent=1)


def main(argv: list[str] | None = None) -> int:
    """The command line. With ``argv`` None (the ``bondem`` script, ``python -m bondem.cli``)
    the process ends here through ``os._exit`` with the exit code, after stdout and stderr
    are flushed; with a list the code is returned."""
    if argv is not None:
        return _main(argv)
    code = 1
    try:
        code = _main(None)
    except SystemExit as e:  # argparse: --help, bad arguments
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        if not isinstance(e.code, int | None):
            print(e.code, file=sys.stderr)
    except BaseException:  # a bug: the traceback, then out
        traceback.print_exc()
        code = 1
    _exit(code)
    return code  # not reached


def _exit(code: int) -> None:
    for f in (sys.stdout, sys.stderr):
        try:
            f.flush()
        except (OSError, ValueError):  # closed, or a broken pipe
            pass
    os._exit(code)


def _import(modules: list[str]) -> None:
    """``bondem resume --import MODULE``: the modules the user names, imported now."""
    import importlib

    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as e:
            raise BondemInputError(f"--import {name}: cannot import it ({e})") from None


def _main(argv: list[str] | None) -> int:
    a = _parser().parse_args(argv)
    if a.cmd == "info":
        _print_info(a.json)
        return 0
    if a.cmd == "keys":
        from .scenarios.keys import text

        try:
            print(text(a.section))
        except BondemInputError as e:
            print(f"bondem: error: {e}", file=sys.stderr)
            return EXIT_INPUT
        return 0
    from .health import BlowUpError
    from .scenarios import out_folder, runner, schema

    try:
        if a.cmd == "check":
            from .scenarios import estimate

            sc = schema.load(a.scenario, a.set)
            estimate.machine(sc)
            print(f"{a.scenario}: valid ({sc.test} test)")
            if estimate.inertial_warning(sc):
                print(f"bondem: {estimate.inertial_warning(sc)}", file=sys.stderr)
            if not a.no_estimate:
                print("estimate:\n" + estimate.text(estimate.estimate(sc)))
            return 0
        if a.cmd == "envelope":
            from .scenarios.bonded_pair import cli_envelope

            cli_envelope(a)  # prints one line per path
            return 0
        if a.cmd == "sweep":
            from .campaign.cli import cli_sweep

            return cli_sweep(a)  # 0 all cases finished, 4 some did not
        if a.cmd == "strength":
            from .campaign.cli import cli_strength

            return cli_strength(a)
        if a.cmd == "calibrate":
            from .campaign.calibrate_cli import cli_calibrate

            return cli_calibrate(a)  # 0 targets met, 4 not met
        if a.cmd == "plot":
            from .campaign.plot import cli_plot

            return cli_plot(a)
        progress = not a.no_progress
        out = a.out
        if a.cmd == "resume":
            _import(a.imports)
            s = runner.resume(a.out, progress=progress, stop_after=a.stop_after)
        else:
            sc = schema.load(a.scenario if a.cmd == "run" else None, a.set)
            with out_folder.prepared(out, a.force):  # locked before --force clears
                s = runner.run(sc, out, progress=progress, stop_after=a.stop_after,
                               packings=getattr(a, "packings", None))
    except BondemInputError as e:
        print(f"bondem: error: {e}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as e:  # disk full, a folder removed under the run...
        print(f"bondem: I/O error: {e}; the files written so far and the last good "
              "checkpoint are kept", file=sys.stderr)
        return EXIT_IO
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
    from .scenarios.summary import verdict_text

    if verdict_text(s.get("quasi_static")):  # a dynamic test: say so, it is no property
        print(f"bondem: {verdict_text(s.get('quasi_static'))}", file=sys.stderr)
    print(f"results written to {out}/ (summary.json, history.csv, breaks.csv, figures, "
          "checkpoint.npz)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
