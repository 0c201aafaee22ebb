"""What each laboratory test reports in ``summary.json`` beyond the common fields (and the
bond columns every history row has): its
results proper (the Brazilian splitting strength and validity; the biaxial deviator, the
volumetric strain and the principal stresses at the peak and in the residual state; the
simple-shear peak and residual shear strengths) and its sign conventions."""

from __future__ import annotations

import math

import numpy as np

from .. import measure
from ..validation import BondemInputError
from . import monitor
from .schema import Scenario


def bond_columns(sim, row: dict) -> None:
    """The history's broken bonds (by mode, total, fraction) and coordination, into ``row``
    (every test's rows have them)."""
    counts = sim.bonds.counts_by_mode()
    for mode, k in counts.items():
        row[f"broken_{mode}"] = float(k)
    row["broken"] = float(sum(counts.values()))
    row["broken_fraction"] = sim.bonds.broken_fraction
    row["coordination"] = float(measure.coordination_number(sim)["mean"])

# the part of the loading branch the modulus is fitted on (fractions of the peak stress)
MODULUS_WINDOW = (0.1, 0.5)


def modulus_fit(test: str, mon: dict) -> dict | None:
    """The modulus of the loading branch (Young's E; simple shear: the shear modulus G, the
    slope of τ(γ)) fitted by ``measure.elastic_constants`` on the per-control-period series
    (as ``summary.json`` reports it), with Poisson's ratio: ``modulus`` [Pa], ``poisson``
    [-], ``intercept`` [Pa] of the line σ = modulus ε + intercept, ``window`` and
    ``strain_range`` [-], the strains over which the line meets the loading branch (from
    σ = 0 to σ = the peak); None for the Brazilian test (no uniform strain) or when the
    branch has too few points."""
    c = monitor.series(mon)
    if test == "brazilian" or len(c["step"]) <= 2:
        return None
    # ν = -dε_lat/dε_ax with both strains extension-positive; in compression tests the
    # axial strain is recorded shortening-positive, hence the sign of the lateral one
    lat = -c["lateral_strain"] if test in ("uniaxial", "biaxial", "periodic_biaxial") \
        else c["lateral_strain"]
    try:
        ec = measure.elastic_constants(c["axial_strain"], c["axial_stress"], lat,
                                       window=MODULUS_WINDOW)
    except BondemInputError:  # too few points on the loading branch (a short run)
        return None
    e, b = ec["young"], ec["intercept"]
    if not (math.isfinite(e) and e != 0.0):
        return None
    return {"modulus": e, "poisson": ec["poisson"], "intercept": b,
            "window": MODULUS_WINDOW,
            "strain_range": (-b / e, (ec["peak_stress"] - b) / e)}


CONVENTIONS = {
    "uniaxial": "axial_strain, axial_stress (sigma1): compression-positive; lateral_strain: "
                "extension-positive; history sxx, syy, sxy (Love-Weber): tension-positive",
    "biaxial": "axial_strain (eps1), axial_stress (sigma1), lateral_stress (sigma3), "
               "deviator q = sigma1 - sigma3, volumetric_strain eps_v = 1 - A/A0: "
               "compression-positive (eps_v < 0: dilation); lateral_strain: "
               "extension-positive; history sxx, syy, sxy (Love-Weber): tension-positive",
    "brazilian": "axial_stress: splitting tensile stress 2F/(pi D t) (F the platen force); "
                 "axial_strain: platen displacement / D, shortening-positive; history sxx, "
                 "syy, sxy (Love-Weber): tension-positive",
    "tension": "axial_strain, axial_stress: tension-positive; lateral_strain: "
               "extension-positive; history sxx, syy, sxy (Love-Weber): tension-positive",
    "periodic_biaxial": "periodic cell, no walls: axial_strain (eps1 = -eps_yy), "
                        "axial_stress (sigma1 = -sigma_yy), lateral_stress (sigma3 = "
                        "-sigma_xx, servo-held), deviator q, volumetric_strain eps_v = 1 - "
                        "A/A0 of the cell: compression-positive; lateral_strain eps_xx: "
                        "extension-positive; strains from the start of loading; history "
                        "sxx, syy, sxy (Love-Weber of the cell, kinetic part included and "
                        "also apart): tension-positive",
    "simple_shear": "periodic cell, no walls: axial_strain is the shear strain gamma, "
                    "axial_stress the shear stress tau = sigma_xy (symmetric part), "
                    "normal_stress sigma_n = -sigma_yy (servo-held), stress_ratio tau / "
                    "sigma_n, volumetric_strain eps_v = 1 - A/A0 (compression-positive), "
                    "eps_xx = 0; strains from the start of loading; history sxx, syy, sxy: "
                    "tension-positive",
    "indentation": "penetration h of the indenter from first touch (positive down), "
                   "indenter_force F (the sample's push, positive up), contact_length L "
                   "(projected), axial_stress = F / (L t) the mean contact pressure, "
                   "axial_strain = h / H (H the sample height); history sxx, syy, sxy "
                   "(Love-Weber of the disks' bounding box): tension-positive",
}


def test_results(sc: Scenario, mon: dict, failure: dict) -> dict:
    """The results proper to one test: the Brazilian splitting strength (2 F_max/(π D t),
    F_max the largest platen force before failure) and its validity, the biaxial deviator
    and volumetric strain."""
    if sc.test == "brazilian":
        return {"splitting_tensile_strength_Pa": failure.get("strength_Pa"),
                "valid": failure["valid"]}
    if sc.test == "simple_shear":
        return _shear_results(mon)
    if sc.test not in ("biaxial", "periodic_biaxial"):
        return {}
    top = mon["load_peak"]
    at = top.get("at", {})
    comp = mon.get("compaction", {})
    c = monitor.series(mon)
    seen = math.isfinite(top["value"])
    residual = {}
    tail = _residual(c, top["strain"])
    if tail is not None:
        residual = {"residual_deviator_Pa": float(c["deviator"][tail].mean()),
                    "residual_principal_stresses_Pa": [
                        float(c["axial_stress"][tail].mean()),
                        float(c["lateral_stress"][tail].mean())]}
    return {"peak_deviator_Pa": top["value"] if seen else None,
            "principal_stresses_at_peak_Pa": [at["axial_stress"], at["lateral_stress"]]
            if seen and "lateral_stress" in at else None,
            "residual_deviator_Pa": None, "residual_principal_stresses_Pa": None,
            **residual,
            "strain_at_peak_deviator": top["strain"],
            "lateral_stress_at_peak_deviator_Pa": at.get("lateral_stress"),
            "volumetric_strain_at_peak_deviator": at.get("volumetric_strain"),
            "max_volumetric_strain": comp.get("value"),
            "strain_at_max_volumetric_strain": comp.get("strain"),
            "final_volumetric_strain": float(c["volumetric_strain"][-1])
            if len(c["step"]) else None}


# the residual state: the mean over the last 10 % of the strain reached, once that strain is
# at least twice the strain at the peak (before: no residual state yet, null)
RESIDUAL_SPAN = 0.1


def _residual(c: dict, peak_strain: float):
    """The rows of the per-control-period series in the residual state, or None."""
    if not len(c["step"]):
        return None
    e = c["axial_strain"]
    if not (e[-1] > 0 and e[-1] >= 2.0 * peak_strain):
        return None
    return e >= (1.0 - RESIDUAL_SPAN) * e[-1]


def _principal(lateral, normal, shear):
    """(σ1, σ3), compression-positive, of the state (σ_xx, σ_yy, σ_xy) = (lateral, normal,
    shear) (simple shear; the biaxial test has shear = 0: σ1, σ3 = the larger, smaller)."""
    centre = 0.5 * (lateral + normal)
    radius = math.hypot(0.5 * (lateral - normal), shear)
    return [centre + radius, centre - radius]


def _shear_results(mon: dict) -> dict:
    """Simple shear: the peak shear strength τ_p (largest τ) with its strain, stress ratio
    and principal stresses (from σ_xx, σ_yy, τ: the horizontal plane is not the failure
    plane), and the residual state (RESIDUAL_SPAN): mean τ, τ/σ_n and principal stresses."""
    c = monitor.series(mon)
    top = mon["load_peak"]
    at = top.get("at", {})
    seen = math.isfinite(top["value"])
    out = {"peak_shear_strength_Pa": top["value"] if seen else None,
           "shear_strain_at_peak": top["strain"],
           "stress_ratio_at_peak": at.get("stress_ratio"),
           "normal_stress_at_peak_Pa": at.get("normal_stress"),
           "principal_stresses_at_peak_Pa": _principal(
               at["lateral_stress"], at["normal_stress"], top["value"])
           if seen and "lateral_stress" in at else None,
           "residual_shear_strength_Pa": None, "residual_stress_ratio": None,
           "residual_principal_stresses_Pa": None,
           "final_volumetric_strain": float(c["volumetric_strain"][-1])
           if len(c["step"]) else None}
    tail = _residual(c, top["strain"]) if "stress_ratio" in c else None
    if tail is not None:
        out["residual_shear_strength_Pa"] = float(c["axial_stress"][tail].mean())
        out["residual_stress_ratio"] = float(np.nanmean(c["stress_ratio"][tail]))
        p = [_principal(a, b, t) for a, b, t in zip(c["lateral_stress"][tail],
                                                   c["normal_stress"][tail],
                                                   c["axial_stress"][tail], strict=True)]
        out["residual_principal_stresses_Pa"] = np.mean(p, axis=0).tolist()
    return out
