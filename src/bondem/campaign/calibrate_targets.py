"""The targets of ``bondem calibrate``: read from the calibration file, the runs each
parameter point needs for them, and what those runs achieve.

A target is a table ``[targets.NAME]`` with ``value`` and its measured ``spread`` (sd, same
unit), and either

* a key of a test's ``summary.json``: ``test`` and ``key`` (dotted for a nested one). The
  names ``E``, ``nu``, ``UCS`` (uniaxial) and ``BTS`` (brazilian) need neither. Achieved:
  the mean over the point's runs of that test, one per seed (a Brazilian test flagged
  invalid counts for none), with their scatter (sd); or
* a Mohr–Coulomb strength parameter of a confined test (``simple_shear``,
  ``periodic_biaxial`` or ``biaxial``): ``key = "c_Pa"`` (the cohesion c [Pa]) or
  ``"phi_deg"`` (the friction angle φ [deg]), which the names ``c`` and ``phi`` imply, with
  ``confining_stress = [...]`` (>= 2 different stresses > 0 [Pa]), ``state`` (``"peak"``, the
  default, or ``"residual"``) and ``plane`` (``"s1s3"``, the default, or ``"st"``: the two
  least-squares lines of ``strength.fit``). Each point then runs that test at every
  confinement × seed, as cases of the calibration's campaign like the others (keyed by
  hash: reused on a re-run, resumed after a kill, on the same Dask cluster). Achieved: the
  Mohr–Coulomb fit (``strength.fit``, no bootstrap) of every (σ1, σ3) of the point's runs at
  that state (compression-positive, the summaries' ``principal_stresses_at_peak_Pa`` or
  ``residual_principal_stresses_Pa``, as ``bondem strength`` reads them); its scatter is the
  sd over the seeds of each seed's own fit (NaN with one seed).

Cost: a (c, φ) target costs a whole strength campaign per evaluation: confinements × seeds
runs of a confined test for every parameter point, where E, ν and UCS share one uniaxial
run per seed and BTS one Brazilian run. The default and cheap targets are E, UCS and BTS:
calibrate on them and check c and φ afterwards with ``bondem strength``, or add a (c, φ)
target only where it must be matched. Targets of one test share its runs: c and φ of the
same test and confinements cost one strength campaign per point, not two.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..validation import BondemInputError
from . import calibrate as CAL
from . import case as C
from . import spec, strength
from .strength_campaign import CONFINED

SHORT = {"E": ("uniaxial", "young_modulus_Pa"), "nu": ("uniaxial", "poisson_ratio"),
         "UCS": ("uniaxial", "peak_stress_Pa"),
         "BTS": ("brazilian", "splitting_tensile_strength_Pa")}
TESTS = ("uniaxial", "tension", "brazilian", "biaxial", "periodic_biaxial", "simple_shear")
KEYS = ("value", "spread", "test", "key")
FIT_KEYS = ("confining_stress", "state", "plane")  # a Mohr–Coulomb target's own keys
FITTED = {"c": "c_Pa", "phi": "phi_deg"}  # names -> the key they imply
STATES = {"peak": "principal_stresses_at_peak_Pa",
          "residual": "residual_principal_stresses_Pa"}
PLANES = ("s1s3", "st")
CONFINEMENT = "loading.confining_stress"


def _number(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise BondemInputError(f"{where}={x!r}: expected a finite number")
    return float(x)


def parse(table: Any, source: str) -> list[CAL.Target]:
    """The targets of a calibration file's ``[targets]`` table (the module's text)."""
    if not isinstance(table, dict) or not table:
        raise BondemInputError(f"{source}: targets: expected a non-empty table")
    out = []
    for name, t in table.items():
        where = f"{source}: targets.{name}"
        if not isinstance(t, dict) or not t:
            raise BondemInputError(f"{where}: expected a non-empty table")
        extra = sorted(set(t) - set(KEYS + FIT_KEYS))
        if extra:
            raise BondemInputError(f"{where}: unknown key '{extra[0]}'; allowed here: "
                                   f"{', '.join(KEYS + FIT_KEYS)}")
        test, key = SHORT.get(name, (None, FITTED.get(name)))
        test, key = t.get("test", test), t.get("key", key)
        for k in ("value", "spread"):
            if k not in t:
                raise BondemInputError(f"{where}: missing '{k}'")
        value = _number(t["value"], f"{where}.value")
        spread = _number(t["spread"], f"{where}.spread")
        fitted = "confining_stress" in t or key in FITTED.values()
        if not fitted:
            only = sorted(set(t) & set(FIT_KEYS))
            if only:
                raise BondemInputError(f"{where}.{only[0]}={t[only[0]]!r}: only for a "
                                       "Mohr–Coulomb target (with confining_stress)")
            if test not in TESTS:
                raise BondemInputError(f"{where}.test={test!r}: expected one of "
                                       f"{', '.join(TESTS)} (the names {', '.join(SHORT)} "
                                       "have a default)")
            if not isinstance(key, str) or not key:
                raise BondemInputError(f"{where}.key={key!r}: expected a key of the test's "
                                       "summary.json, e.g. young_modulus_Pa")
            out.append(CAL.Target(name, value, spread, test, key))
            continue
        out.append(_fitted(t, name, value, spread, test, key, where))
    return out


def _fitted(t: dict, name: str, value: float, spread: float, test: Any, key: Any,
            where: str) -> CAL.Target:
    """A Mohr–Coulomb target, checked."""
    if key not in FITTED.values():
        raise BondemInputError(f"{where}.key={key!r}: a target with confining_stress is a "
                               "Mohr–Coulomb fit: expected c_Pa (cohesion) or phi_deg "
                               "(friction angle) (the names c and phi imply them)")
    if test not in CONFINED:
        raise BondemInputError(f"{where}.test={test!r}: a {key} target needs a confined "
                               f"test: expected one of {', '.join(CONFINED)}")
    p = t.get("confining_stress")
    if p is None:
        raise BondemInputError(f"{where}: missing 'confining_stress': a {key} target is a "
                               "Mohr–Coulomb fit over tests at a list of confining stresses "
                               "[Pa]")
    if (not isinstance(p, list) or len(set(p)) < 2
            or not all(isinstance(x, int | float) and not isinstance(x, bool)
                       and math.isfinite(x) and x > 0 for x in p)):
        raise BondemInputError(f"{where}.confining_stress={p!r}: expected a list of at "
                               "least 2 different stresses > 0 [Pa]")
    state, plane = t.get("state", "peak"), t.get("plane", "s1s3")
    if state not in STATES:
        raise BondemInputError(f"{where}.state={state!r}: expected one of "
                               f"{', '.join(STATES)}")
    if plane not in PLANES:
        raise BondemInputError(f"{where}.plane={plane!r}: expected one of "
                               f"{', '.join(PLANES)}")
    conf = tuple(sorted({float(x) for x in p}))
    return CAL.Target(name, value, spread, test, key, conf, state, plane)


def check(cal) -> None:
    """Refuse a confinement set both by a (c, φ) target and as a free or tied parameter."""
    fitted = [t.name for t in cal.targets if t.fitted]
    if not fitted:
        return
    tied = {k: key for key, ties in cal.ties.items() for k in ties}
    for p in cal.parameters:
        if p.key == CONFINEMENT or CONFINEMENT in tied:
            what = p.key if p.key == CONFINEMENT else tied[CONFINEMENT]
            raise BondemInputError(f"{cal.source}: parameters.{what}: sets {CONFINEMENT}, "
                                   f"which the Mohr–Coulomb target '{fitted[0]}' sets to its "
                                   "confining_stress list: not a free parameter here")


def runs(targets: list[CAL.Target]) -> list[tuple[str, float | None]]:
    """The (test, confinement) of the runs of one point and seed: per test, in order of the
    targets, None (the base's confinement) where a summary-key target names it, then every
    confinement of its Mohr–Coulomb targets, in increasing order."""
    out: list[tuple[str, float | None]] = []
    for test in dict.fromkeys(t.test for t in targets):
        mine = [t for t in targets if t.test == test]
        if any(not t.fitted for t in mine):
            out.append((test, None))
        out += [(test, p) for p in sorted({p for t in mine for p in t.confining_stress})]
    return out


def point_cases(cal, p: dict[str, float]) -> list[tuple[str, float | None, dict]]:
    """(test, confinement, case values) of every run of point ``p``: ``runs`` × seeds."""
    out = []
    for test, conf in runs(cal.targets):
        extra = {} if conf is None else {CONFINEMENT: conf}
        out += [(test, conf, {"test": test, **cal.test_keys[test], **cal.with_ties(p),
                              **extra, "seed": s}) for s in cal.seeds]
    return out


def fitted_value(target: CAL.Target, rows: list[tuple[float, int, dict]]
                 ) -> tuple[float, float] | None:
    """(value, sd over seeds) of a Mohr–Coulomb target from ``rows`` (confinement [Pa],
    seed, summary) of one point's finished runs of its test (the module's text); None when
    fewer than 2 of its confinements have a result (as ``bondem strength``: σ3 varies a
    little over the seeds at one confinement, too little for a line). Rows at confinements
    not the target's are left out."""
    key = STATES[target.state]
    pts = [(conf, seed, *s[key]) for conf, seed, s in rows
           if conf in target.confining_stress and isinstance(s.get(key), list | tuple)
           and len(s[key]) == 2 and all(isinstance(v, int | float) and math.isfinite(v)
                                        for v in s[key])]
    if not pts:
        return None
    conf, seeds, s1, s3 = (np.array(c, float) for c in zip(*pts, strict=True))

    def one(mask) -> float | None:
        if len(np.unique(conf[mask])) < 2 or np.ptp(s3[mask]) <= 0.0:
            return None
        return float(strength.fit(s1[mask], s3[mask])[target.plane][target.key])

    est = one(np.ones(len(s1), bool))
    if est is None:
        return None
    per = [v for v in (one(seeds == k) for k in np.unique(seeds)) if v is not None]
    sd = float(np.std(per, ddof=1)) if len(per) > 1 else math.nan
    return est, sd


def achieved(cal, camp: spec.Campaign, out: str | Path, points: list[dict]) -> list[dict]:
    """Per point: each target's (mean, sd) from its finished (valid) runs (the module's
    text), the mean initial coordination, the runs that gave nothing, and the case
    folders."""
    out = Path(out)
    by_key = {c.key: c for c in camp.cases}
    results = []
    for p in points:
        vals: dict[str, list] = {t.name: [] for t in cal.targets if not t.fitted}
        rows: dict[str, list] = {}
        z, folders, seen, missing = [], [], set(), 0
        for test, conf, values in point_cases(cal, p):
            key = spec.resolve(camp.base, values).key
            c = by_key.get(key)
            s = C.read_summary(out / c.folder) if c is not None else None
            first = key not in seen
            seen.add(key)
            if c is not None and first:
                folders.append(c.folder)
            if not s or s.get("status") != "finished" or s.get("valid") is False:
                missing += first
                continue
            if first:
                z.append((s.get("sample") or {}).get("coordination_initial"))
            if conf is not None:
                rows.setdefault(test, []).append((conf, values["seed"], s))
                continue
            for t in cal.targets:
                if t.test == test and not t.fitted:
                    v = _get(s, t.key)
                    if isinstance(v, int | float) and not isinstance(v, bool):
                        vals[t.name].append(float(v))
        r: dict[str, Any] = {}
        for name, v in vals.items():
            if v:
                r[name] = (float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1
                           else math.nan)
        for t in cal.targets:
            if t.fitted:
                v = fitted_value(t, rows.get(t.test, []))
                if v is not None:
                    r[t.name] = v
        z = [x for x in z if isinstance(x, int | float)]
        r.update(coordination=float(np.mean(z)) if z else None, runs_without_result=missing,
                 folders=folders)
        results.append(r)
    return results


def _get(d: dict, key: str):
    for part in key.split("."):
        if not isinstance(d, dict):
            return None
        d = d.get(part)
    return d


def record(t: CAL.Target) -> dict:
    """A target as ``calibration.json`` lists it."""
    out = {"name": t.name, "test": t.test, "key": t.key, "value": t.value,
           "spread": t.spread}
    if t.fitted:
        out.update(confining_stress_Pa=list(t.confining_stress), state=t.state,
                   plane=t.plane)
    return out
