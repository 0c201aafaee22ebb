"""The peak, the failure and the end of a laboratory test, tracked once per control period.

Every ``loading.control_every`` steps (the steps that are multiples of it, the same steps on
which the boundaries are controlled) the runner hands ``update`` the boundary measures of
``lab.axial``: the extrema and the failure come from these, never from the sampled history
rows, so they do not depend on ``output.every`` (nor on checkpoints or VTK frames).

* ``peak``: the largest ``axial_stress`` (σ1, the splitting stress, the tensile stress)
  with its strain and step.
* ``load_peak``: the largest load measure so far: q = σ1 − σ3 in the biaxial test, the axial
  stress otherwise (the Brazilian splitting stress is proportional to the platen force),
  with every measure at that step (``at``: σ3 and ε_v at the peak of q).
* ``compaction`` (biaxial): the largest volumetric strain ε_v (compression-positive), from
  which the sample dilates.
* ``failure``: the first control period at which the load measure is at or below
  (1 − ``loading.failure_drop``) × its maximum so far, with at least one bond broken (a
  drop without a break is a vibration, not a failure), once that maximum exceeds
  ``failure_floor`` (under a confining or normal stress σ: failure_drop × σ; the deviator
  of an isotropic start is the servo's noise, of either sign, and 20 % of a 0.07 Pa
  maximum is no failure); None while there is none. It holds the step, the strain, the
  load then, and the maximum before it (the strength).
* the end: the axial strain reached ``loading.max_strain``, or the axial stress fell below
  (1 − ``loading.stop_drop``) × ``peak`` after a bond broke (as before); an indentation
  ends when the indenter, withdrawn, carries no force (``load_peak`` is then the largest
  indenter force, and there is no failure).

``series`` keeps one row per control period (step, strains, stress, the quasi-static
measures): the summary's modulus and quasi-static maxima are computed from it, not from
the history rows. The state is a plain dict (JSON in checkpoints): a resumed run goes on
where it stopped.
"""

from __future__ import annotations

import math

import numpy as np

from .schema import Scenario


def new() -> dict:
    """The tracking state before the first control period of the loading."""
    return {"peak": {"stress": -math.inf, "strain": 0.0, "step": 0},
            "load_peak": {"value": -math.inf, "strain": 0.0, "step": 0},
            "failure": None, "series": {"columns": list(SERIES), "rows": []}}


SERIES = ("step", "axial_strain", "axial_stress", "lateral_strain", "lateral_stress",
          "deviator", "volumetric_strain", "unbalanced_force_ratio", "inertial_number",
          "normal_stress", "stress_ratio", "penetration", "indenter_force")


def series(mon: dict) -> dict:
    """The per-control-period series as arrays by column."""
    cols = mon["series"]["columns"]
    a = np.array(mon["series"]["rows"], float).reshape(-1, len(cols))
    return {c: a[:, k] for k, c in enumerate(cols)}


def load_key(sc: Scenario) -> str:
    """The measure whose drop defines failure (indentation: the largest force)."""
    if sc.test == "indentation":
        return "indenter_force"
    return "deviator" if sc.test in ("biaxial", "periodic_biaxial") else "axial_stress"


def failure_floor(sc: Scenario) -> float:
    """The load [Pa] its maximum must exceed before a drop counts as a failure (``failure``
    in the module docstring): failure_drop × the confining (simple shear: normal) stress."""
    confined = sc.test in ("biaxial", "periodic_biaxial", "simple_shear")
    return sc.loading.failure_drop * sc.loading.confining_stress if confined else 0.0


def update(mon: dict, m: dict, sc: Scenario, step: int) -> bool:
    """Track one control period's measures ``m`` (``lab.axial``) at ``step``; True once the
    test is over."""
    s, strain, broken = m["axial_stress"], m["axial_strain"], m["broken"]
    if s > mon["peak"]["stress"]:
        mon["peak"] = {"stress": s, "strain": strain, "step": int(step)}
    f = m[load_key(sc)]
    top = mon["load_peak"]
    if f > top["value"]:
        mon["load_peak"] = top = {"value": f, "strain": strain, "step": int(step),
                                  "at": {k: float(v) for k, v in m.items()}}
    if "volumetric_strain" in m and m["volumetric_strain"] > mon.get(
            "compaction", {}).get("value", -math.inf):
        mon["compaction"] = {"value": m["volumetric_strain"], "strain": strain,
                             "step": int(step)}
    if (mon["failure"] is None and broken > 0 and top["value"] > failure_floor(sc)
            and f <= (1.0 - sc.loading.failure_drop) * top["value"]
            and sc.test != "indentation"):  # a hardness test: no failure, unloading
        mon["failure"] = {"step": int(step), "strain": strain, "load": f,
                          "strength": top["value"], "strain_at_strength": top["strain"],
                          "step_at_strength": top["step"], "broken": int(broken)}
    # the checkpoint's own columns: a run resumed from an older layout keeps its layout
    mon["series"]["rows"].append([float(step)] + [float(m.get(c, math.nan))
                                                  for c in mon["series"]["columns"][1:]])
    if sc.test == "indentation":  # over once the indenter has left the sample
        return bool(m.get("unloaded"))
    drop = sc.loading.stop_drop
    peak = mon["peak"]["stress"]
    after_peak = drop > 0 and peak > 0 and broken > 0 and s < (1.0 - drop) * peak
    return strain >= sc.loading.max_strain or after_peak


def from_rows(peak: dict) -> dict:
    """The tracking state of a checkpoint written before it existed (its row-based peak)."""
    mon = new()
    mon["peak"] = dict(peak)
    return mon
