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
* Uniaxial and biaxial: "brittle failure" when the load dropped, "none" when it did not by
  the end of the run (hardening or a plateau: ductile); ``valid`` is null (no rule here).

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
        out.update({"kind": f"brittle failure: {LOAD_NAME[sc.test]} dropped by {drop:.0%} "
                            "after its peak", "valid": None})
    return out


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
