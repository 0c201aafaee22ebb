"""``bondem calibrate CALIBRATE.toml --out DIR``: fit scenario parameters to measured
targets, each evaluation a campaign case on Dask (the loop: ``calibrate``).

A calibration file (TOML) has the keys

* ``name``, ``scenario`` (the base scenario file, relative to this file), ``[set]`` (every
  run), as a campaign file (``bondem.campaign.spec``);
* ``seeds = N`` (packing seeds base, base + 1, ...) or a list: each parameter point runs
  once per seed and test (and confinement of a (c, φ) target); a target's achieved value is
  the mean over the seeds, with their scatter (sd);
* ``budget``: the most runs (cases) the calibration may make (points × runs per point);
* ``[parameters]``: ``"bond.kn" = {bounds = [low, high], log = true}`` per free parameter
  (any scenario key); without ``bounds``, the micro–macro relations give a decade either
  side of their estimate (``calibrate.suggest_bounds``: stiffnesses from an E target,
  bond strengths from a UCS or BTS target), log-uniform; ``tied = {"bond.m_c" = 5e-4}``
  sets other keys to a factor times the parameter's value (scaling every bond strength
  together, as the relation σ ∝ f_c / (d t) supposes);
* ``[targets.NAME]``: ``value`` and its measured ``spread`` (sd, same unit), ``test`` and
  ``key`` (a key of that test's ``summary.json``, dotted for a nested one; the names ``E``,
  ``nu``, ``UCS`` and ``BTS`` need neither), or the cohesion ``c`` [Pa] / friction angle
  ``phi`` [deg] of a confined ``test`` with ``confining_stress = [...]`` [Pa] (and
  ``state``, ``plane``): ``calibrate_targets``. A (c, φ) target costs a whole strength
  campaign per evaluation (its test at every confinement × seed): the cheap targets are
  E, ν, UCS and BTS;
* ``[tests.NAME]``: scenario keys of one test's runs (may be omitted);
* ``[settings]``: ``initial``, ``batch``, ``design``, ``seed``, ``kappa``, ``spacing``
  (``calibrate.Settings``).

Every batch is one campaign of every point so far (``run.sweep`` into ``DIR``, on one
cluster kept for the whole calibration): cases are keyed by their resolved scenario, so a
re-run, or a calibration killed and started again, reuses every finished case and retraces
the same points (the draws and the surrogate's fits are seeded). Outputs in ``DIR``:
``cases/``, ``results.parquet``/``.csv`` (every run), ``calibration.json``,
``calibrated.toml`` (the best point's scenario for the first target's test; with several
tests, ``calibrated_<test>.toml`` for each, all runnable by ``bondem run``) and the figures
(``calibrate_figures``). Exit codes: 0 targets met, 4 not met within the budget (or runs
failed), 2 bad input, 128 + signal when interrupted.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write, write_json
from ..validation import BondemInputError
from . import calibrate as CAL
from . import calibrate_targets as T
from . import spec
from .calibrate_targets import achieved
from .designs import flatten

TOP_LEVEL = ("name", "scenario", "set", "seeds", "budget", "parameters", "targets", "tests",
             "settings")
SETTINGS = ("initial", "batch", "design", "seed", "kappa", "spacing")
PARAM_KEYS = ("bounds", "log", "tied")


class Calibration:
    """A calibration file, read and checked (the module's text)."""

    def __init__(self, data: dict, source: str = "calibration", root: str | Path = ".",
                 name: str = "calibration", overrides: list[str] | None = None) -> None:
        unknown = sorted(set(data) - set(TOP_LEVEL))
        if unknown:
            raise BondemInputError(f"{source}: unknown key '{unknown[0]}'; allowed here: "
                                   f"{', '.join(TOP_LEVEL)}")
        self.source, self.root = source, Path(root)
        self.data = data
        self.overrides = overrides
        self.targets = T.parse(data.get("targets"), source)
        self.tests = list(dict.fromkeys(t.test for t in self.targets))
        self.test_keys = _test_keys(data.get("tests", {}), self.tests, source)
        camp = self._expand([])  # the base with [set] and the overrides: checks the scenario
        self.name, self.base = camp.name, camp.base
        base = spec.resolve(self.base, {"test": self.tests[0]})
        if base.scenario is None:
            raise BondemInputError(f"{source}: the base scenario: {base.error}")
        self.seeds = _seeds(data.get("seeds", 1), base.scenario["seed"], source)
        self.ties: dict[str, dict[str, float]] = {}
        self.parameters = _parameters(data.get("parameters"), self.targets, base.scenario,
                                      source, self.ties)
        T.check(self)
        # the distinct cases of one point (a target's confinement may be the base's one)
        mid = CAL.point(self.parameters, np.full(len(self.parameters), 0.5))
        per = self.runs_per_point = len(self._expand([mid]).cases)
        self.budget = data.get("budget", 24 * per)
        if not isinstance(self.budget, int) or isinstance(self.budget, bool) \
                or self.budget < 2 * per:
            raise BondemInputError(f"{source}: budget={self.budget!r}: expected the most runs "
                                   f"(an integer >= 2 points x {per} runs per point)")
        self.settings = _settings(data.get("settings", {}), self.budget // per, source)
        self.settings.check(len(self.parameters))

    def with_ties(self, p: dict[str, float]) -> dict[str, float]:
        """A point's values and those of the keys tied to them."""
        out = dict(p)
        for key, ties in self.ties.items():
            out.update({k: float(f"{f * p[key]:.{CAL.DIGITS}g}") for k, f in ties.items()})
        return out

    def cases(self, points: list[dict]) -> list[dict]:
        """The case values of ``points``: each test (× confinement) × seed."""
        return [v for p in points for _, _, v in T.point_cases(self, p)]

    def _expand(self, points: list[dict]) -> spec.Campaign:
        camp: dict[str, Any] = {"name": self.data.get("name", "calibration"),
                                "set": self.data.get("set", {})}
        if points:
            camp["vary"] = [{"cases": self.cases(points)}]
        if "scenario" in self.data:
            camp["scenario"] = self.data["scenario"]
        return spec.expand(camp, self.source, self.root, camp["name"], self.overrides)

    def campaign(self, points: list[dict]) -> spec.Campaign:
        return self._expand(points)


def load(path: str | Path, overrides: list[str] | None = None) -> Calibration:
    path = Path(path)
    return Calibration(spec.read_toml(path, "calibration"), str(path), path.parent,
                       path.stem, overrides)


def _table(x: Any, where: str) -> dict:
    if not isinstance(x, dict) or not x:
        raise BondemInputError(f"{where}: expected a non-empty table")
    return x


def _number(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise BondemInputError(f"{where}={x!r}: expected a finite number")
    return float(x)


def _test_keys(table: Any, tests: list[str], source: str) -> dict[str, dict]:
    if not isinstance(table, dict):
        raise BondemInputError(f"{source}: tests: expected [tests.NAME] tables")
    for t in table:
        if t not in tests:
            raise BondemInputError(f"{source}: [tests.{t}]: no target names this test; the "
                                   f"targets' tests: {', '.join(tests)}")
    out = {}
    for t in tests:
        keys = table.get(t, {})
        if not isinstance(keys, dict):
            raise BondemInputError(f"{source}: [tests.{t}]: expected a table of keys")
        keys = flatten(keys)
        for k in keys:
            spec.check_key(k, f"{source}: tests.{t}")
        out[t] = keys
    return out


def _seeds(x: Any, base: int, source: str) -> list[int]:
    if isinstance(x, int) and not isinstance(x, bool) and x >= 1:
        return [base + k for k in range(x)]
    if (isinstance(x, list) and x and len(set(x)) == len(x)
            and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in x)):
        return list(x)
    raise BondemInputError(f"{source}: seeds={x!r}: expected a count >= 1 or a list of "
                           "different integers >= 0")


def _param_tables(table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"bond": {"kn": {...}}}`` or ``{"bond.kn": {...}}`` -> ``{"bond.kn": {...}}``."""
    out = {}
    for k, v in table.items():
        if isinstance(v, dict) and v and not set(v) & set(PARAM_KEYS):
            out.update(_param_tables(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _mean_diameter(sample: dict) -> float:
    if sample.get("radii"):
        return 2.0 * float(np.mean(sample["radii"]))
    if sample.get("radius_median"):
        return 2.0 * sample["radius_median"]
    return float(sample["radius_min"] + sample["radius_max"])


def _parameters(table: Any, targets: list[CAL.Target], base: dict, source: str,
                ties: dict[str, dict[str, float]]) -> list[CAL.Parameter]:
    out = []
    for key, p in _param_tables(_table(table, f"{source}: parameters")).items():
        where = f"{source}: parameters.{key}"
        spec.check_key(key, where)
        if key in ("test", "seed"):
            raise BondemInputError(f"{where}: '{key}' is set by the calibration, not free")
        if not isinstance(p, dict):
            raise BondemInputError(f"{where}={p!r}: expected {{bounds = [low, high], "
                                   "log = true|false}")
        extra = sorted(set(p) - set(PARAM_KEYS))
        if extra:
            raise BondemInputError(f"{where}: unknown key '{extra[0]}'; allowed here: "
                                   f"{', '.join(PARAM_KEYS)}")
        log = p.get("log")
        if log is not None and not isinstance(log, bool):
            raise BondemInputError(f"{where}.log={log!r}: expected true or false")
        b = p.get("bounds")
        if b is None:
            b = CAL.suggest_bounds(key, targets, _mean_diameter(base["sample"]),
                                   base["sample"]["thickness"])
            if b is None:
                raise BondemInputError(f"{where}: no bounds given, and no micro-macro "
                                       "relation gives them (they cover "
                                       f"{', '.join(CAL.STIFFNESS_KEYS + CAL.STRENGTH_KEYS)}"
                                       " with an E, UCS or BTS target): give bounds = "
                                       "[low, high]")
            log = True if log is None else log
        elif not (isinstance(b, list) and len(b) == 2):
            raise BondemInputError(f"{where}.bounds={b!r}: expected [low, high]")
        lo, hi = (_number(x, f"{where}.bounds") for x in b)
        out.append(CAL.Parameter(key, lo, hi, bool(log)))
        tied = p.get("tied", {})
        if not isinstance(tied, dict):
            raise BondemInputError(f"{where}.tied={tied!r}: expected {{key = factor}}")
        tied = flatten(tied)
        for k, f in tied.items():
            spec.check_key(k, f"{where}.tied")
            _number(f, f"{where}.tied.{k}")
        ties[key] = {k: float(f) for k, f in tied.items()}
    keys = [p.key for p in out]
    both = sorted(set(keys) & {k for t in ties.values() for k in t})
    if both or len(set(keys)) != len(keys):
        raise BondemInputError(f"{source}: parameters: {both[0] if both else keys} is free "
                               "and tied, or free twice: each key may be set once")
    return out


def _settings(table: Any, points: int, source: str) -> CAL.Settings:
    if not isinstance(table, dict):
        raise BondemInputError(f"{source}: settings: expected a table")
    extra = sorted(set(table) - set(SETTINGS))
    if extra:
        raise BondemInputError(f"{source}: settings: unknown key '{extra[0]}'; allowed "
                               f"here: {', '.join(SETTINGS)}")
    return CAL.Settings(budget=points, **table)


def run(cal: Calibration, out: str | Path, options=None, progress: bool = True,
        echo=print) -> tuple[CAL.Result, dict]:
    """Calibrate into ``out``: the loop on campaigns (the module's text); writes
    ``calibration.json``, ``calibrated.toml`` and the figures; returns (result, report)."""
    from . import cluster as K
    from . import run as R

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    options = options or K.Options()
    options.check()
    runs = {"executed": 0, "reused": 0, "sweeps": []}
    points: list[dict] = []
    t0 = time.perf_counter()
    with K.connect(options, out, echo) as (client, _threads):
        here = K.reuse(client, options)  # the same scheduler, with the same credentials

        def quiet(line: str) -> None:
            # the workers of this cluster loaded numba in an earlier batch, with the right
            # thread count (each case.json records it): not worth a warning every batch
            if not (runs["sweeps"] and line.startswith("warning:") and "loaded numba" in line):
                echo(line)

        def evaluate(batch: list[dict]) -> list[dict]:
            points.extend(batch)
            camp = cal.campaign(points)
            o = R.sweep(camp, out, here, progress=progress, warmup=not runs["sweeps"],
                        echo=quiet)
            runs["executed"] += o.ran
            runs["reused"] += o.skipped - (len(camp.cases) - len(batch) * cal.runs_per_point)
            runs["sweeps"].append({"cases": len(camp.cases), "ran": o.ran,
                                   "skipped": o.skipped})
            return achieved(cal, camp, out, batch)

        result = CAL.run(cal.parameters, cal.targets, evaluate, cal.settings, echo)
    report = write_report(cal, result, out, runs, time.perf_counter() - t0)
    return result, report


def write_report(cal: Calibration, res: CAL.Result, out: Path, runs: dict,
                 wall_s: float) -> dict:
    """``calibration.json``, the ``calibrated*.toml`` files and the figures."""
    from .calibrate_figures import figures

    n0 = int(np.sum(res.iteration == 0))
    vals = res.values

    def ach(i):
        return {t.name: {"mean": res.mean[i, j], "sd": res.sd[i, j],
                         "within_spread": bool(abs(res.mean[i, j] - t.value) <= t.spread)}
                for j, t in enumerate(cal.targets)}

    report = {
        "name": cal.name, "source": cal.source, "seeds": cal.seeds, "tests": cal.tests,
        "budget_runs": cal.budget, "runs_per_point": cal.runs_per_point,
        "parameters": [{"key": p.key, "bounds": [p.low, p.high], "log": p.log,
                        "tied": cal.ties.get(p.key, {})} for p in cal.parameters],
        "targets": [T.record(t) for t in cal.targets],
        "met": res.met, "wall_s": wall_s,
        "best": {"values": cal.with_ties(res.best_values), "misfit": res.misfit[res.best],
                 "iteration": int(res.iteration[res.best]), "achieved": ach(res.best),
                 "folders": res.extras[res.best].get("folders")},
        "compatible_range": res.compatible,
        "compatible_fraction_of_box": res.compatible_fraction,
        "misfit": "sqrt(mean_j ((achieved_j - value_j) / spread_j)^2); met: every "
                  "|achieved_j - value_j| <= spread_j",
        "iterations": res.batches,
        "points": [{"iteration": int(res.iteration[i]), "values": vals[i],
                    "misfit": res.misfit[i], "achieved": ach(i),
                    "coordination": res.extras[i].get("coordination"),
                    "runs_without_result": res.extras[i].get("runs_without_result")}
                   for i in range(len(vals))],
        "relations_first_batch": CAL.power_law_fit(vals[:n0], res.mean[:n0], cal.targets,
                                                   res.extras[:n0]),
        "runs": {"executed": runs["executed"], "reused": runs["reused"],
                 "points": len(vals), "sweeps": runs["sweeps"]},
        "surrogate": res.surrogate.describe() if res.surrogate else None,
    }
    report = write_json(out / "calibration.json", report)
    camp = cal.campaign([res.best_values])
    for k, t in enumerate(cal.tests):
        case = spec.resolve(camp.base, {"test": t, **cal.test_keys[t],
                                        **cal.with_ties(res.best_values),
                                        "seed": cal.seeds[0]})
        text = to_toml(case.scenario, f"calibrated by bondem calibrate ({cal.source}): best "
                       f"point, misfit {res.misfit[res.best]:.3g}, test {t}")
        if k == 0:
            atomic_write(out / "calibrated.toml", text.encode())
        if len(cal.tests) > 1:
            atomic_write(out / f"calibrated_{t}.toml", text.encode())
    figures(cal, res, report, out)
    return report


def to_toml(scenario: dict, comment: str = "") -> str:
    """A resolved scenario as TOML (None values and ``threads`` left out)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        if isinstance(v, int):
            return str(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        return "[" + ", ".join(value(x) for x in v) + "]"

    lines = [f"# {comment}"] if comment else []
    tables = []
    for k, v in scenario.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif v is not None and k != "threads":
            lines.append(f"{k} = {value(v)}")
    while tables:
        name, tab = tables.pop(0)
        lines.append(f"\n[{name}]")
        for k, v in tab.items():
            if isinstance(v, dict):
                tables.append((f"{name}.{k}", v))
            elif v is not None:
                lines.append(f"{k} = {value(v)}")
    return "\n".join(lines) + "\n"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """``bondem sweep``'s arguments and ``--budget``."""
    from .cli import add_arguments as sweep_arguments

    sweep_arguments(p)
    p.add_argument("--budget", type=int, default=None, metavar="RUNS",
                   help="the most runs (cases), instead of the file's budget")


def cli_calibrate(a: argparse.Namespace) -> int:
    """Run ``bondem calibrate``; returns the exit code (BondemInputError propagates)."""
    from . import cli as CLI

    data = spec.read_toml(a.campaign, "calibration")
    if a.budget is not None:
        data["budget"] = a.budget
    cal = Calibration(data, str(a.campaign), Path(a.campaign).parent, Path(a.campaign).stem,
                      a.set)
    opts = CLI.options(a)
    if a.print_job:
        from .cluster import job_script

        print(job_script(opts, a.out))
        return 0
    if a.dry_run:
        first = cal.settings.first(len(cal.parameters))
        print(f"{a.campaign}: valid; {len(cal.parameters)} free parameter(s), "
              f"{len(cal.targets)} target(s), tests {', '.join(cal.tests)}, "
              f"{cal.runs_per_point} run(s) per point, budget {cal.budget} runs "
              f"({cal.settings.budget} points, first batch {first})")
        for p in cal.parameters:
            print(f"  {p.key}: [{p.low:.4g}, {p.high:.4g}]{' log' if p.log else ''}")
        for t in cal.targets:
            print(f"  target {t.name} = {t.value:.4g} ± {t.spread:.3g} ({t.where})")
        return 0
    try:
        res, rep = run(cal, a.out, opts, progress=not a.no_progress)
    except KeyboardInterrupt:
        print(f"bondem calibrate: interrupted; the same command goes on from the finished "
              f"runs ({a.out})", file=sys.stderr)
        return 130
    print(f"calibration {'met the targets' if res.met else 'did NOT meet the targets'}: "
          + ", ".join(f"{k} = {v:.4g}" for k, v in res.best_values.items())
          + f"; {rep['runs']['executed']} runs executed, {rep['runs']['reused']} reused; "
          f"written to {Path(a.out) / 'calibration.json'} and calibrated.toml")
    return 0 if res.met else CLI.EXIT_INCOMPLETE
