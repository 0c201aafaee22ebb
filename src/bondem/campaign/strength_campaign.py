"""``bondem strength STRENGTH.toml --out DIR``: the campaign preset for the seed's question,
the cohesion c and friction angle φ of the bonded material from tests at several confining
pressures, with their intervals.

A strength file (TOML) has the keys

* ``name``, ``scenario`` (the base scenario file, relative to this file), ``[set]`` (every
  case), as a campaign file (``bondem.campaign.spec``);
* ``confining_stress = [...]`` [Pa]: the confinements of the confined tests (>= 2);
* ``seeds = N`` (packing seeds 1..N of the base seed) or a list;
* ``[tests.NAME]``: a confined test (``simple_shear``, ``periodic_biaxial``, ``biaxial``)
  run at every confinement and seed, with its own scenario keys (may be empty);
* ``[unconfined.NAME]``: a test run once per seed (``uniaxial``, ``brazilian``,
  ``tension``), for the tension cut-off and UCS/BTS.

The preset expands into one campaign (one ``[[vary]]`` block of explicit cases × the seeds),
runs it with ``bondem sweep``'s runner (Dask; finished cases are skipped on a re-run), then
reads each case's ``summary.json`` and writes ``strength.json`` and the figures
(``strength_figures``). Per confined test and state (peak, residual: the mean over the last
10 % of the strain once past twice the peak's, see ``scenarios.runner``): the points (σ1,
σ3) compression-positive, the Mohr–Coulomb fits in both planes with bootstrap intervals over
the seeds (``strength.fit``), P* = d t σ3 / f of each confinement (f = ``bond.fn_c``), the
secant friction angle between successive confinements (where the envelope bends: the lowest
P* from which on every secant angle is within ``BEND_TOLERANCE`` of the fit above it), and
for simple shear τ/σ_n on the horizontal plane, apart. With unconfined tests: the envelope's
tensile strength 2c cos φ/(1 + sin φ) and UCS 2c √a against the measured direct-tension and
Brazilian (valid tests only) strengths and UCS, and UCS/BTS.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..io import write_json
from ..validation import BondemInputError
from . import case as C
from . import spec, strength

CONFINED = ("simple_shear", "periodic_biaxial", "biaxial")
UNCONFINED = ("uniaxial", "brazilian", "tension")
TOP_LEVEL = ("name", "scenario", "set", "confining_stress", "seeds", "tests", "unconfined")
BEND_TOLERANCE = 0.1  # relative: a secant friction angle this close to the fit's is "straight"


def load(path: str | Path, overrides: list[str] | None = None,
         max_cases: int = spec.MAX_CASES) -> spec.Campaign:
    """The campaign of a strength file (module doc); more than ``max_cases`` cases are
    refused (``spec.expand``)."""
    path = Path(path)
    return expand(spec.read_toml(path, "strength"), str(path), path.parent, path.stem,
                  overrides, max_cases)


def expand(data: dict, source: str = "strength", root: str | Path = ".",
           name: str = "strength", overrides: list[str] | None = None,
           max_cases: int = spec.MAX_CASES) -> spec.Campaign:
    unknown = sorted(set(data) - set(TOP_LEVEL))
    if unknown:
        raise BondemInputError(f"{source}: unknown key '{unknown[0]}'; allowed here: "
                               f"{', '.join(TOP_LEVEL)}")
    pressures = data.get("confining_stress")
    if (not isinstance(pressures, list) or len(set(pressures)) < 2
            or not all(isinstance(p, int | float) and p > 0 for p in pressures)):
        raise BondemInputError(f"{source}: confining_stress={pressures!r}: expected a list "
                               "of at least 2 different stresses > 0 [Pa]")
    tests = _tests(data.get("tests"), CONFINED, "tests", source)
    if not tests:
        raise BondemInputError(f"{source}: no [tests.NAME] table: name at least one "
                               f"confined test ({', '.join(CONFINED)})")
    free = _tests(data.get("unconfined", {}), UNCONFINED, "unconfined", source)
    cases = [{"test": t, **keys, "loading.confining_stress": float(p)}
             for t, keys in tests.items() for p in pressures]
    cases += [{"test": t, **keys} for t, keys in free.items()]
    seeds = data.get("seeds", 5)
    replicas = {"count": seeds} if isinstance(seeds, int) else {"seeds": seeds}
    campaign = {"name": data.get("name", name), "set": data.get("set", {}),
                "vary": [{"cases": cases}], "replicas": replicas}
    if "scenario" in data:
        campaign["scenario"] = data["scenario"]
    return spec.expand(campaign, source, root, name, overrides, max_cases)


def _tests(table: Any, allowed: tuple, what: str, source: str) -> dict[str, dict]:
    from .designs import flatten

    if table is None:
        return {}
    if not isinstance(table, dict):
        raise BondemInputError(f"{source}: {what}: expected [{what}.NAME] tables")
    out = {}
    for t, keys in table.items():
        if t not in allowed:
            raise BondemInputError(f"{source}: [{what}.{t}]: expected one of "
                                   f"{', '.join(allowed)}")
        if not isinstance(keys, dict):
            raise BondemInputError(f"{source}: [{what}.{t}]: expected a table of keys")
        out[t] = flatten(keys)
    return out


def collect(camp: spec.Campaign, out: str | Path) -> list[dict]:
    """One row per finished case: test, seed, confinement, its strengths and what P*
    needs (from its ``summary.json``)."""
    rows = []
    for c in camp.cases:
        if c.scenario is None:
            continue
        s = C.read_summary(Path(out) / c.folder)
        if not s or s.get("status") != "finished":
            continue
        sc = c.scenario
        rows.append({"test": sc["test"], "seed": sc["seed"], "case": c.key[:spec.KEY_CHARS],
                     "confining_stress_Pa": sc["loading"]["confining_stress"],
                     "bond_strength_N": sc["bond"]["fn_c"],
                     "thickness_m": sc["sample"]["thickness"],
                     "mean_diameter_m": s["sample"].get("mean_diameter_m"), "summary": s})
    return rows


def _points(rows: list[dict], test: str, state: str):
    """(σ1, σ3, seeds, confinements, P*) at ``state`` ("peak", "residual") of one test;
    P* with each case's own mean diameter (NaN where its summary has none)."""
    key = ("principal_stresses_at_peak_Pa" if state == "peak"
           else "residual_principal_stresses_Pa")
    mine = [r for r in rows if r["test"] == test and r["summary"].get(key)]
    if not mine:
        return None
    s = np.array([r["summary"][key] for r in mine], float)
    conf = np.array([r["confining_stress_Pa"] for r in mine])
    pstar = np.array([strength.reduced_pressure(r["mean_diameter_m"], r["thickness_m"],
                                                r["confining_stress_Pa"], r["bond_strength_N"])
                      if r["mean_diameter_m"] else math.nan for r in mine], float)
    return s[:, 0], s[:, 1], np.array([r["seed"] for r in mine]), conf, pstar


def _bend(s1, s3, conf, pstar) -> dict:
    """The secant friction angle between successive confinements (means over seeds) and the
    P* from which the envelope is straight (module doc)."""
    levels = np.unique(conf)
    m1 = np.array([s1[conf == c].mean() for c in levels])
    m3 = np.array([s3[conf == c].mean() for c in levels])
    ps = np.array([pstar[conf == c].mean() for c in levels])
    secant = []
    for k in range(len(levels) - 1):
        fit = strength.fit(m1[k:k + 2], m3[k:k + 2])
        secant.append({"P_star": [float(ps[k]), float(ps[k + 1])],
                       "phi_deg": fit["s1s3"]["phi_deg"], "c_Pa": fit["s1s3"]["c_Pa"]})
    straight_from = None
    for k in range(len(levels) - 1):
        ref = strength.fit(m1[k:], m3[k:])["s1s3"]["phi_deg"]
        if all(abs(sc["phi_deg"] / ref - 1.0) <= BEND_TOLERANCE for sc in secant[k:]):
            straight_from = float(ps[k])
            break
    return {"secant": secant, "straight_from_P_star": straight_from,
            "tolerance": BEND_TOLERANCE}


def analyse(rows: list[dict], resamples: int = 2000) -> dict:
    """``strength.json``'s content from the collected rows (module doc)."""
    result: dict = {"conventions": "stresses compression-positive [Pa]; phi in degrees; "
                                   "P* = d t sigma3 / f (f = bond.fn_c)",
                    "tests": {}, "unconfined": {}}
    rng = np.random.default_rng(0)
    for test in CONFINED:
        block = {}
        for state in ("peak", "residual"):
            pts = _points(rows, test, state)
            if pts is None or len(np.unique(pts[3])) < 2:
                continue
            s1, s3, seeds, conf, pstar = pts
            fit = strength.fit(s1, s3, seeds=seeds, resamples=resamples, rng=rng)
            block[state] = {"fit": fit, "bend": _bend(s1, s3, conf, pstar),
                            "points": [{"sigma1_Pa": float(a), "sigma3_Pa": float(b),
                                        "seed": int(sd), "confining_stress_Pa": float(c),
                                        "P_star": float(p)}
                                       for a, b, sd, c, p in zip(s1, s3, seeds, conf, pstar,
                                                                 strict=True)]}
        if test == "simple_shear" and block:
            ratio = [(x["confining_stress_Pa"], x["summary"].get("stress_ratio_at_peak"))
                     for x in rows if x["test"] == test]
            by = {}
            for c, v in ratio:
                if v is not None:
                    by.setdefault(c, []).append(v)
            block["horizontal_plane_stress_ratio_at_peak"] = {
                "note": "tau / sigma_n on the horizontal plane (not the failure plane)",
                "by_confinement": [{"confining_stress_Pa": c, "mean": float(np.mean(v)),
                                    "sd": float(np.std(v, ddof=1)) if len(v) > 1 else None,
                                    "n": len(v)} for c, v in sorted(by.items())]}
        if block:
            result["tests"][test] = block
    result["unconfined"] = _unconfined(rows, result["tests"])
    return result


def _unconfined(rows: list[dict], tests: dict) -> dict:
    """Measured UCS, direct-tension and (valid) Brazilian strengths against the envelopes'."""
    def values(test, key, valid_only=False):
        v = [r["summary"].get(key) for r in rows if r["test"] == test
             and (not valid_only or r["summary"].get("valid"))]
        v = [x for x in v if x is not None]
        return {"mean_Pa": float(np.mean(v)), "sd_Pa": float(np.std(v, ddof=1))
                if len(v) > 1 else None, "n": len(v)} if v else None

    out = {"ucs": values("uniaxial", "peak_stress_Pa"),
           "direct_tension": values("tension", "peak_stress_Pa"),
           "brazilian": values("brazilian", "splitting_tensile_strength_Pa", True),
           "brazilian_tests": sum(r["test"] == "brazilian" for r in rows)}
    if out["ucs"] and out["brazilian"]:
        out["ucs_over_bts"] = out["ucs"]["mean_Pa"] / out["brazilian"]["mean_Pa"]
    for test, block in tests.items():
        if "peak" not in block:
            continue
        f = block["peak"]["fit"]["s1s3"]
        a, b = f["slope"], f["intercept_Pa"]
        out[f"envelope_{test}"] = {"tensile_strength_Pa": b / a if a > 0 else None,
                                   "ucs_Pa": b}
    return out


def report(camp: spec.Campaign, out: str | Path) -> dict:
    """Analyse the finished cases of ``camp`` in ``out``; write ``strength.json`` and the
    figures; returns the analysis."""
    from .strength_figures import figures

    out = Path(out)
    rows = collect(camp, out)
    result = analyse(rows)
    result["campaign"] = {"name": camp.name, "cases": len(camp.cases), "finished": len(rows)}
    result = write_json(out / "strength.json", result)
    figures(rows, result, out)
    return result


def run(path: str | Path, out: str | Path, options=None, overrides=None, **kw) -> dict:
    """Expand, run (``campaign.run.sweep``) and ``report``; returns the analysis."""
    from . import run as R

    camp = load(path, overrides)
    R.sweep(camp, out, options, **kw)
    return report(camp, out)
