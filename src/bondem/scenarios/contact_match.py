"""A linear contact matched to Hertz on the compacted sample (``contact.match_hertz``).

The seed's linear law (eq. 3) is a simplification of Hertz's (eq. 2); to see what it
changes on the global behaviour, a scenario with ``[contact] law = "linear"``,
``match_hertz = true``, ``young`` E [Pa] and ``poisson`` ν [-] runs the Hertz scenario's
test with linear contacts of the same stiffness at the sample's working point:

* the sample is compacted with the Hertz law of (E, ν) (``hertz_twin``: the scenario with
  ``law = "hertz"``), so the Hertz run and the matched linear run bond *the same packing*
  (the same ``preparation.packing_key``, bitwise the same positions; a ``--packings``
  folder compacts it once for both);
* k_n is the **secant** stiffness of Hertz at the **mean overlap** δ̄ [m] of the compacted
  packing's disk–disk contacts, with their mean reduced radius R̄* = mean(R_i R_j /
  (R_i + R_j)) [m]: k_n = f_Hertz(δ̄) / δ̄ = 4/3 E* sqrt(R̄* δ̄) [N/m], 1/E* = 2 (1 − ν²)/E
  (equal grains), so both laws give the same force 4/3 E* sqrt(R̄*) δ̄^{3/2} [N] at δ̄ (the
  disk–wall contacts and the disks' thickness do not enter: eq. 2 has no thickness);
* k_t [N/m] is Mindlin's tangential stiffness of the Hertz contact at that overlap,
  8 G* sqrt(R̄* δ̄) with 1/G* = 4 (2 − ν)(1 + ν)/E, i.e. k_t/k_n = 6 G*/E* =
  3 (1 − ν)/(2 − ν) (and 2 (1 − ν)/(2 − ν), Mindlin's ratio, of the Hertz *tangent* normal
  stiffness 2 E* a there), unless ``contact.kt`` is given;
* damping: the same coefficient of restitution in both laws, ``contact.restitution`` (each
  law's dashpot is solved for it exactly, ``bondem.contact.restitution``); without it
  neither law has a contact dashpot (the Hertz contact of a scenario has none then), the
  disks' local damping acting alike on both. ``contact.damping_ratio`` is refused with
  ``match_hertz`` for that reason (a scenario's Hertz law does not use it);
* the friction, the rolling resistance and the bonds (``[bond]``) are the scenario's, the
  same in both runs.

``contact.kn`` is not used (it is computed). The matched values are reported in
``summary.json`` (``contact_match``) and ``run.log`` (event ``contact_match``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import contact as C
from ..validation import BondemInputError
from .schema import Scenario

RULE = "secant at the mean overlap: kn = f_Hertz(mean overlap) / mean overlap"
DAMPING = "contact.restitution in both laws (none: no contact dashpot in either)"


def hertz_twin(sc: Scenario) -> Scenario:
    """The Hertz scenario a matched linear scenario compares with (and is compacted as):
    ``contact.law = "hertz"``, ``match_hertz = false``, everything else the same."""
    contact = sc.contact.model_copy(update={"law": "hertz", "match_hertz": False})
    return sc.model_copy(update={"contact": contact})


def effective_moduli(young: float, poisson: float) -> tuple[float, float]:
    """E* and G* [Pa] of a contact between two grains of modulus ``young`` [Pa] and
    Poisson's ratio ``poisson`` [-] (``bondem.contact.Hertz``'s formulas, equal grains)."""
    e_star = 1.0 / (2.0 * (1.0 - poisson**2) / young)
    g_star = 1.0 / (4.0 * (2.0 - poisson) * (1.0 + poisson) / young)
    return e_star, g_star


def matched_stiffness(young: float, poisson: float, overlap: float,
                      r_eff: float) -> tuple[float, float]:
    """(k_n, k_t) [N/m] of the linear contact matched to Hertz at ``overlap`` δ [m] and
    reduced radius ``r_eff`` R* [m]: k_n = 4/3 E* sqrt(R* δ) (secant: k_n δ is Hertz's
    force at δ), k_t = 8 G* sqrt(R* δ) (Mindlin's tangential stiffness at δ)."""
    if not (overlap > 0.0 and r_eff > 0.0):
        raise BondemInputError(f"matched_stiffness: overlap={overlap!r} m and r_eff={r_eff!r}"
                               " m must be > 0")
    e_star, g_star = effective_moduli(young, poisson)
    a = math.sqrt(r_eff * overlap)  # the Hertz contact's half-width [m]
    return 4.0 / 3.0 * e_star * a, 8.0 * g_star * a


def packing_contacts(packing) -> tuple[np.ndarray, np.ndarray]:
    """Overlaps δ [m] and reduced radii R* [m] of the disk–disk contacts of ``packing``
    (a ``generation.Packing``; periodic images included for a packing made in a cell)."""
    from ..simulation import Simulation

    sim = Simulation(contact=C.Linear(kn=1.0), thickness=1.0)
    sim.add_particles(x=packing.x, radius=packing.radius, density=1.0)
    if packing.info.get("periodic"):
        sim.set_cell([[packing.box[1] - packing.box[0], 0.0],
                      [0.0, packing.box[3] - packing.box[2]]])
    sim.compute_forces()
    c = sim.contacts()
    r = np.empty(packing.n)
    r[sim.particles.id] = sim.particles.radius
    ri, rj = r[c["i"]], r[c["j"]]
    keep = c["overlap"] > 0.0
    return np.asarray(c["overlap"])[keep], (ri * rj / (ri + rj))[keep]


@dataclass
class Match:
    """The matched linear contact of a scenario (the module's text): k_n, k_t [N/m], the
    packing's mean overlap δ̄ and mean reduced radius R̄* [m] over its ``n_contacts``
    disk–disk contacts, and the Hertz law matched (E [Pa], ν [-])."""

    kn: float
    kt: float
    mean_overlap: float
    mean_r_eff: float
    n_contacts: int
    young: float
    poisson: float
    kt_rule: str

    def report(self) -> dict:
        """What ``summary.json`` (``contact_match``) and ``run.log`` report, in SI units."""
        return {"rule": RULE, "kn_N_per_m": self.kn, "kt_N_per_m": self.kt,
                "kt_rule": self.kt_rule, "mean_overlap_m": self.mean_overlap,
                "mean_r_eff_m": self.mean_r_eff,
                "mean_overlap_ratio": self.mean_overlap / self.mean_r_eff,
                "force_at_mean_overlap_N": self.kn * self.mean_overlap,
                "n_contacts": self.n_contacts, "young_Pa": self.young,
                "poisson": self.poisson, "damping": DAMPING}


def match(sc: Scenario, packing) -> Match:
    """The linear contact of ``sc`` (``contact.match_hertz``) matched on ``packing``."""
    c = sc.contact
    if not c.match_hertz:
        raise BondemInputError(f"contact.match_hertz={c.match_hertz}: nothing to match")
    overlap, r_eff = packing_contacts(packing)
    if overlap.size == 0:
        raise BondemInputError(f"contact.match_hertz=true: the compacted packing ({packing.n} "
                               "disks) has no disk-disk contact to match k_n on")
    d, rs = float(overlap.mean()), float(r_eff.mean())
    kn, kt = matched_stiffness(c.young, c.poisson, d, rs)
    kt_rule = "contact.kt" if c.kt is not None else "Mindlin: 8 G* sqrt(R* mean overlap)"
    return Match(kn=kn, kt=kt if c.kt is None else c.kt, mean_overlap=d, mean_r_eff=rs,
                 n_contacts=int(overlap.size), young=c.young, poisson=c.poisson,
                 kt_rule=kt_rule)


def linear_law(sc: Scenario, m: Match) -> C.Linear:
    """The linear contact model of the matched scenario ``sc`` (the module's text)."""
    c = sc.contact
    return C.Linear(kn=m.kn, kt=m.kt, restitution=c.restitution,
                    rolling_stiffness=c.rolling_stiffness,
                    rolling_friction=c.rolling_friction)
