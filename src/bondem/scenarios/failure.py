"""Which failure a laboratory test saw, and whether the test is valid: the ``failure`` block
of summary.json, from the per-control-period tracking (``monitor``) and the break log.

Failure is the first drop of the load (biaxial: of the deviator q = σ1 − σ3; Brazilian: of
the platen force) by ``loading.failure_drop`` (20 %) of its maximum so far, with a bond
broken (``monitor``), once that maximum exceeds ``monitor.failure_floor`` (under a
confining stress σ: failure_drop × σ); the strength is that maximum. The bonds that broke
up to the failure step (the break log's positions at failure) say where it started:

* Brazilian (D the diameter, (xc, yc) the centre, y along the loaded diameter): the
  central band is |x − xc| ≤ D/6 (width D/3 along the loaded diameter) without its ends,
  |y − yc| ≤ D/3; the platen zones are |y − yc| > D/3 (the D/6 of the diameter next to each
  loading arc). The test is valid (``valid``: true, a diametral splitting) when more than
  half of the bonds broken by failure lie in the central band; otherwise it is invalid:
  "crushing at a platen" when at least as many lie in the platen zones as elsewhere,
  "off-centre fracture" else. The splitting tensile strength is 2 F_max / (π D t), F_max
  the largest platen force before failure; no modulus is reported (the diametral test has
  no uniform strain to refer one to).
* Direct tension: invalid ("failure at a grip") when more than half of the bonds broken by
  failure lie within one largest diameter of a grip (the layers that move with it);
  otherwise "a crack across the gauge length".
* Uniaxial, biaxial, periodic biaxial and simple shear: what the load did after its peak,
  with Δε = ε_failure − ε_peak the strain from the peak to the first drop by
  ``failure_drop`` (``post_peak``):

  - "brittle failure": a sudden drop, Δε <= BRITTLE_STRAIN × ε_peak (the load lost
    ``failure_drop`` of its peak within a fifth of the strain the peak took);
  - "strain softening": the load dropped by ``failure_drop`` only gradually after its peak
    (quasi-brittle, as a dense or cemented granular sample under confinement);
  - "none" when it did not drop by the end of the run (hardening or a plateau: ductile).

  ``valid`` is null (no rule here).

Every block names the rule it applied (``rule``) and the counts it used.
"""

from __future__ import annotations

import numpy as np

from . import monitor
from .schema import Scenario

LOAD_NAME = {"uniaxial": "the axial stress σ1", "biaxial": "the deviator q = σ1 − σ3",
             "brazilian": "the platen force", "tension": "the tensile stress",
             "periodic_biaxial": "the deviator q = σ1 − σ3",
             "simple_shear": "the shear stress τ", "indentation": "the indenter force"}


def describe(sc: Scenario, lab: dict, mon: dict, breaks: dict, finished: bool) -> dict:
    """The ``failure`` block of the summary."""
    if sc.test == "indentation":
        return {"seen": False, "valid": None, "rule": "none: a hardness test loads and "
                "unloads to a set depth; its force is not searched for a failure",
                "kind": "not applicable (see the hardness, the broken bonds and the "
                "works of the cycle)"}
    f = mon.get("failure")
    drop = sc.loading.failure_drop
    floor = monitor.failure_floor(sc)
    rule = (f"failure: the first drop of {LOAD_NAME[sc.test]} by >= {drop:.0%} of its "
            "maximum so far with a bond broken, checked every loading.control_every steps"
            + (f", once that maximum exceeds {drop:.0%} of the confining stress "
               f"({floor:.6g} Pa)" if floor > 0 else ""))
    out: dict = {"seen": f is not None, "rule": rule}
    if f is None:
        state = "by the end of the run" if finished else "so far"
        out["kind"] = (f"none: {LOAD_NAME[sc.test]} did not drop by {drop:.0%} of its "
                       f"maximum {state}" + (" (hardening or a plateau: ductile)"
                                             if sc.test in ("uniaxial", "biaxial",
                                                            "periodic_biaxial",
                                                            "simple_shear") else ""))
        out["valid"] = None
        return out
    keep = breaks["step"] <= f["step"]
    x, y, modes = breaks["x"][keep], breaks["y"][keep], breaks["mode"][keep]
    names, counts = np.unique(modes.astype(str), return_counts=True)
    out.update({"step": f["step"], "strain": f["strain"], "strength_Pa": f["strength"],
                "strain_at_strength": f["strain_at_strength"], "load_at_failure_Pa": f["load"],
                "broken_at_failure": int(keep.sum()),
                "modes_at_failure": {str(n): int(c) for n, c in
                                     zip(names, counts, strict=True)}})
    if sc.test == "brazilian":
        out.update(_brazilian(lab, x, y))
    elif sc.test == "tension":
        out.update(_tension(lab, y))
    else:
        out.update(post_peak(sc, f))
    return out


# brittle: the drop to (1 - failure_drop) of the peak within this fraction of the strain at
# the peak after it (module docstring)
BRITTLE_STRAIN = 0.2


def post_peak(sc: Scenario, f: dict) -> dict:
    """``kind``, ``valid`` (null) and ``post_peak_strain`` (Δε = ε_failure − ε_peak) of a
    failure ``f`` (``monitor``) of a compression or shear test: "brittle failure" when Δε is
    at most BRITTLE_STRAIN × ε_peak, "strain softening" otherwise (module docstring)."""
    drop = sc.loading.failure_drop
    gap = float(f["strain"]) - float(f["strain_at_strength"])
    peak = abs(float(f["strain_at_strength"]))
    brittle = gap <= BRITTLE_STRAIN * peak
    what = LOAD_NAME[sc.test]
    if brittle:
        kind = (f"brittle failure: {what} dropped by {drop:.0%} within Δε = {gap:.3g} of "
                f"its peak at {peak:.3g} (<= {BRITTLE_STRAIN:g} × the strain at the peak)")
    else:
        kind = (f"strain softening: {what} fell gradually after its peak at {peak:.3g}, by "
                f"{drop:.0%} only Δε = {gap:.3g} later (> {BRITTLE_STRAIN:g} × the strain "
                "at the peak: not brittle)")
    return {"kind": kind, "valid": None, "post_peak_strain": gap,
            "brittle_rule": f"brittle when the drop by {drop:.0%} comes within "
                            f"{BRITTLE_STRAIN:g} × the strain at the peak after it; strain "
                            "softening otherwise"}


def _brazilian(lab: dict, x: np.ndarray, y: np.ndarray) -> dict:
    xc, yc = lab["centre"]
    d = lab["diameter"]
    n = len(x)
    ends = np.abs(y - yc) > d / 3.0
    central = (np.abs(x - xc) <= d / 6.0) & ~ends
    n_c, n_p = int(central.sum()), int(ends.sum())
    n_o = n - n_c - n_p
    valid = n > 0 and n_c > 0.5 * n
    if valid:
        kind = "diametral splitting (valid): the crack started in the central band"
    elif n_p >= n_o:
        kind = ("crushing at a platen (invalid): most bonds broken by failure lie next to "
                "the loading arcs")
    else:
        kind = ("off-centre fracture (invalid): most bonds broken by failure lie outside "
                "the central band")
    return {"kind": kind, "valid": bool(valid),
            "zones": {"central_band": n_c, "platen_zones": n_p, "elsewhere": n_o},
            "validity_rule": "valid when more than half of the bonds broken by failure lie "
                             "in the central band |x - xc| <= D/6, |y - yc| <= D/3 (D/3 wide "
                             "along the loaded diameter, its ends next to the platens "
                             "excluded); platen zones: |y - yc| > D/3"}


def _tension(lab: dict, y: np.ndarray) -> dict:
    reach = lab["grip_depth"] + lab["max_diameter"]
    at_grip = (y < lab["y0"] + reach) | (y > lab["y1"] - reach)
    n, n_g = len(y), int(at_grip.sum())
    valid = n_g <= 0.5 * n
    kind = ("a crack across the gauge length" if valid else
            "failure at a grip (invalid): most bonds broken by failure lie within one "
            "largest diameter of a grip")
    return {"kind": kind, "valid": bool(valid), "zones": {"at_grips": n_g,
                                                          "gauge_length": n - n_g}}
