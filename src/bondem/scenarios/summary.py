"""``summary.json``: what a run found (peak, moduli, failure, broken bonds, the sample, its
packing), the conventions of its signs, the resolved settings, and the quasi-static verdict.

The quasi-static verdict (``quasi_static`` block). A lab test measures a material property
only when the sample deforms slowly enough for inertia not to carry load: on the loading
branch, from the moment the sample carries 10 % of its peak until the peak,

* the inertial number I = ε̇ d sqrt(ρ/P) (GDR MiDi 2004; da Cruz et al. 2005) must stay at
  most ``MAX_INERTIAL_NUMBER`` (1e-3, the usual bound of the quasi-static regime), and
* the median unbalanced-force ratio (the mean net force on a particle over the mean
  interaction force, ``measure.unbalanced_force_ratio``) must stay at most
  ``MAX_MEDIAN_UNBALANCED`` (0.05: the shipped scenarios, at full size, run at 0.0004 to
  0.0062 with I = 5e-5 to 2.9e-4; the uniaxial one at ε̇ = 25/s, whose peak is 2.6 × the
  quasi-static one, at 0.19 with I = 2.7e-3: the README's table).

The block gives the maxima, the median, both bounds and ``pass``; a run that fails says so
on the console (``bondem run``) and in its campaign row.
"""

from __future__ import annotations

import math

import numpy as np

from ..io import write_json
from ..periodic_cell.control import QUASI_STATIC
from . import failure as F
from . import monitor
from .keys import resolved_settings
from .results import CONVENTIONS, modulus_fit

MAX_INERTIAL_NUMBER = QUASI_STATIC  # 1e-3
MAX_MEDIAN_UNBALANCED = 0.05
LOADING_FROM = 0.1  # the loading branch starts when the sample carries this share of its peak


def quasi_static(c: dict, peak: dict) -> dict | None:
    """The verdict (the module's text) on the control-period series ``c``
    (``monitor.series``) up to the ``peak``; None when the branch has no point."""
    s = c["axial_stress"]
    pre = (c["step"] <= peak["step"]) & (s >= LOADING_FROM * peak["stress"])
    if not pre.any():
        return None
    ufr = c["unbalanced_force_ratio"][pre]
    ufr = ufr[np.isfinite(ufr)]
    inertial = float(c["inertial_number"][pre].max())
    median = float(np.median(ufr)) if ufr.size else None
    ok = inertial <= MAX_INERTIAL_NUMBER and (median is None or
                                              median <= MAX_MEDIAN_UNBALANCED)
    return {"max_unbalanced_force_ratio": float(ufr.max()) if ufr.size else None,
            "median_unbalanced_force_ratio": median,
            "max_inertial_number": inertial,
            "bounds": {"max_inertial_number": MAX_INERTIAL_NUMBER,
                       "median_unbalanced_force_ratio": MAX_MEDIAN_UNBALANCED,
                       "from_share_of_peak": LOADING_FROM},
            "pass": bool(ok)}


def verdict_text(block: dict | None) -> str | None:
    """A warning line for a run that failed its quasi-static verdict (else None)."""
    if not block or block.get("pass", True):
        return None
    b = block["bounds"]
    med = block["median_unbalanced_force_ratio"]
    return (f"warning: not quasi-static: inertial number up to "
            f"{block['max_inertial_number']:.2g} (bound {b['max_inertial_number']:g}), median "
            f"unbalanced-force ratio {med if med is None else f'{med:.2g}'} (bound "
            f"{b['median_unbalanced_force_ratio']:g}) on the loading branch: inertia carries "
            "load; lower loading.strain_rate")


def write(sim, state, lab: dict, message: str | None = None) -> dict:
    """Write ``summary.json`` of the run ``state`` (``runner._Run``) on ``sim``; returns it."""
    from . import lab as L

    sc = state.sc
    h = state.history()
    mon = state.mon
    peak = mon["peak"]
    tracked = math.isfinite(peak["stress"])
    loading: dict = {}
    failure = F.describe(sc, lab, mon, sim.breaks, state.status == "finished")
    c = monitor.series(mon)  # one row per control period: independent of output.every
    if len(c["step"]) > 2:
        if sc.test not in ("brazilian", "indentation"):  # no uniform strain: no modulus
            fit = modulus_fit(sc.test, mon) or {}  # the line the stress-strain figure draws
            if sc.test == "simple_shear":  # the slope of τ(γ): the shear modulus
                loading = {"shear_modulus_Pa": fit.get("modulus")}
            else:
                loading = {"young_modulus_Pa": fit.get("modulus"),
                           "poisson_ratio": fit.get("poisson")}
    qs = quasi_static(c, peak) if len(c["step"]) else None
    if qs is not None:
        loading["quasi_static"] = qs
    summary = {
        "status": state.status, "test": sc.test, "message": message,
        "n_particles": lab["n_particles"], "n_bonds": lab["n_bonds"],
        "steps": sim.step, "time_s": sim.time, "dt_s": sim.dt,
        "peak_stress_Pa": peak["stress"] if tracked else None,
        "strain_at_peak": peak["strain"],
        "final_strain": float(h["axial_strain"][-1]) if state.rows else 0.0,
        **L.test_results(sc, mon, failure, lab, sim),
        **loading,
        "failure": failure,
        "broken_bonds_by_mode": sim.bonds.counts_by_mode(),
        "broken_fraction": sim.bonds.broken_fraction,
        "sample": {"width_m": lab["width0"], "height_m": lab["height0"],
                   "mean_diameter_m": lab["mean_diameter"],
                   "porosity": lab["porosity"], "coordination_initial": lab["coordination"],
                   "compaction_pressure_Pa": lab["compaction_pressure"],
                   "compaction_steps": lab["compaction_steps"],
                   "packing_key": lab.get("packing_key"),
                   "reequilibrated": lab.get("reequilibrated")},
        **({"contact_match": lab["contact_match"]} if "contact_match" in lab else {}),
        "conventions": CONVENTIONS[sc.test],
        "settings": resolved_settings(sc, lab),
    }
    return write_json(state.out / "summary.json", summary)
