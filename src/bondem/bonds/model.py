"""Host-side bond models: the cohesion law ψ, a criterion κ, and an optional inelastic part."""

from __future__ import annotations

import math

import numpy as np

from ..validation import BondemInputError, in_range, positive, real
from . import layout as L
from .criteria import Beam, Criterion, Unbreakable
from .inelastic import BRITTLE, DAMAGE_EXPONENTIAL, DAMAGE_LINEAR, PLASTIC


class LinearElastic:
    """Linear elastic cohesion law ψ (eq. 7): N = k_n δn, T = k_t δt, M = k_r θ.

    The loads (N, T, M) are the work conjugates of the bond's displacements (δn, δt, θ)
    (``conjugates.py``): N is tension-positive (δn > 0 opens the bond), T has the sign of δt,
    and M that of θ = θ1 - θ2 (the moment acting on particle 1 is -M, on particle 2 +M).
    ``sim.bonds.fn, ft, moment`` and ``sim.breaks`` report N, T, M in this convention, the
    one the criteria read.

    kn [N/m], kt [N/m], kr [N m/rad]; damping_ratio ζ [-] of bond dashpots on the three DOFs
    (c = 2ζ sqrt(m* k), with m* and I* of the pair); while intact the bond carries tension and
    compression and the pair is excluded from the contact law.

    In 3D (issue 33, ``stiffness3``) ``kr`` is the bending stiffness k_b and ``ktw`` the
    twisting stiffness k_tw; the 2D law has no twist and ignores ``ktw`` (``ktw_given`` says
    whether it was given, so that the 2D bond can refuse it).

    Parameters
    ----------
    kn : float
        Normal stiffness k_n [N/m], > 0.
    kt : float
        Tangential stiffness k_t [N/m], >= 0.
    kr : float
        Rotational (3D: bending) stiffness k_r [N m/rad], >= 0.
    damping_ratio : float, optional
        Damping ratio ζ [-] of the bond dashpots, in [0, 1]; default 0.
    ktw : float or None, optional
        Twisting stiffness k_tw [N m/rad], >= 0, 3D only; default None: = kr (YADE's default
        alphaKtw = alphaKr).
    """

    _ktw = None  # class defaults: objects saved before the 3D keys existed
    _thickness_given = False

    def __init__(self, kn: float, kt: float, kr: float, damping_ratio: float = 0.0, *,
                 ktw: float | None = None):
        self.kn = positive("kn", kn)
        self.kt = positive("kt", kt, allow_zero=True)
        self.kr = positive("kr", kr, allow_zero=True)
        self.damping_ratio = in_range("damping_ratio", damping_ratio, 0.0, 1.0)
        self._binder = None
        if ktw is not None:
            self._ktw = positive("ktw", ktw, allow_zero=True)

    @property
    def ktw(self) -> float:
        """Twisting stiffness k_tw [N m/rad] of the constant law (= kr unless given)."""
        return self.kr if self._ktw is None else self._ktw

    @property
    def ktw_given(self) -> bool:
        """Whether ``ktw`` was given explicitly (the 2D bond has no twist: refuse it)."""
        return self._ktw is not None

    @classmethod
    def from_binder(cls, young: float, poisson: float = 0.25, width_ratio: float = 1.0,
                    thickness: float | None = None, damping_ratio: float = 0.0
                    ) -> LinearElastic:
        """Stiffness from a binder bridge (PFC parallel-bond / YADE convention).

        2D (``stiffness``): the bridge has width w = 2 λ min(R1, R2) (λ = ``width_ratio``),
        thickness t (None: 1 m) and length L = R1 + R2: k_n = E w t / L, k_t = G w t / L with
        G = E / (2(1+ν)), k_r = E t w³ / (12 L). 3D (``stiffness3``): a circular
        cross-section (``thickness`` has no meaning there and is refused). Evaluated per bond
        from its radii.
        """
        law = cls(1.0, 0.0, 0.0, damping_ratio)
        t = 1.0 if thickness is None else positive("thickness", thickness)
        law._binder = (positive("young", young), in_range("poisson", poisson, 0.0, 0.5),
                       positive("width_ratio", width_ratio), t)
        if thickness is not None:
            law._thickness_given = True
        return law

    def stiffness(self, r1, r2):
        """(k_n, k_t, k_r) arrays for bonds between radii r1 and r2 [m]."""
        if self._binder is None:
            one = np.ones_like(r1)
            return self.kn * one, self.kt * one, self.kr * one
        E, nu, lam, t = self._binder
        w = 2.0 * lam * np.minimum(r1, r2)
        length = r1 + r2
        G = E / (2.0 * (1.0 + nu))
        return E * w * t / length, G * w * t / length, E * t * w**3 / (12.0 * length)

    def stiffness3(self, r1, r2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(k_n [N/m], k_t [N/m], k_b [N m/rad], k_tw [N m/rad]) arrays of 3D bonds between
        radii r1 and r2 [m]: the constants (k_b = kr, k_tw = ktw), or from the binder as
        PFC's parallel bond with a circular cross-section: r_b = λ min(r1, r2),
        A = π r_b², I = π r_b⁴/4, J = 2I, L = r1 + r2: k_n = E A/L, k_t = G A/L, k_b = E I/L,
        k_tw = G J/L, G = E / (2(1+ν))."""
        r1, r2 = np.asarray(r1, float), np.asarray(r2, float)
        if self._binder is None:
            one = np.ones(np.broadcast(r1, r2).shape)
            return self.kn * one, self.kt * one, self.kr * one, self.ktw * one
        E, nu, lam, t = self._binder
        if self._thickness_given:
            raise BondemInputError(f"LinearElastic.from_binder: thickness={t!r} has no "
                                   "meaning for a 3D bond (circular cross-section): leave it "
                                   "out")
        rb = lam * np.minimum(r1, r2)
        length = r1 + r2
        G = E / (2.0 * (1.0 + nu))
        area = math.pi * rb**2
        inertia = math.pi * rb**4 / 4.0
        return (E * area / length, G * area / length, E * inertia / length,
                G * 2.0 * inertia / length)


class Damage:
    """Damage η ∈ [0, 1] between the onset (κ = 0) and failure at a load factor
    ``softening_ratio`` s_f > 1 times the onset (``law`` "linear" or "exponential"); see
    ``bondem.bonds.inelastic``. s_f = 1 is the brittle bond.

    Parameters
    ----------
    softening_ratio : float
        Load factor at failure over the onset's, s_f [-], >= 1.
    law : str, optional
        The softening law, "linear" (default) or "exponential".
    """

    def __init__(self, softening_ratio: float, law: str = "linear"):
        self.softening_ratio = positive("softening_ratio", softening_ratio)
        if self.softening_ratio < 1.0:
            raise BondemInputError(f"softening_ratio={softening_ratio!r}: must be >= 1")
        if not isinstance(law, str) or law not in ("linear", "exponential"):
            raise BondemInputError(f"law={law!r}: allowed 'linear' or 'exponential'")
        self.code = DAMAGE_LINEAR if law == "linear" else DAMAGE_EXPONENTIAL


class Plasticity:
    """Plastic bond with linear hardening: thresholds scaled by 1 + ``hardening`` p, breaks
    at p >= ``ultimate`` (p: accumulated plastic displacement in units of the onset
    displacements); see ``bondem.bonds.inelastic``. ultimate = 0 is the brittle bond.

    Parameters
    ----------
    hardening : float, optional
        Hardening modulus h [-] (thresholds scaled by 1 + h p), >= 0; default 0.
    ultimate : float, optional
        Plastic displacement p at failure [-] (in units of the onset displacements), >= 0;
        default inf (never breaks).
    """

    code = PLASTIC

    def __init__(self, hardening: float = 0.0, ultimate: float = math.inf):
        self.hardening = positive("hardening", hardening, allow_zero=True)
        u = real("ultimate", ultimate)
        if not u >= 0.0:  # NaN compares false
            raise BondemInputError(f"ultimate={ultimate!r}: must be >= 0 (inf: never breaks)")
        self.ultimate = u


class BondModel:
    """A bond model: ``law`` (ψ), ``criterion`` (κ; None is ``Unbreakable()``: say it, a
    forgotten criterion is refused rather than silently unbreakable),
    at most one of ``damage`` or ``plasticity``, and ``rebond`` (a broken bond re-forms,
    unstressed, when its particles touch again: reversible adhesion).

    Parameters
    ----------
    law : LinearElastic
        The elastic law ψ (stiffnesses k_n, k_t [N/m] and k_r [N m/rad]).
    criterion : Criterion or None
        The failure criterion κ (strengths [N], [N m]); None: ``Unbreakable()``.
    damage : Damage, optional
        Softening after the onset (a load factor ratio s_f [-]); not with ``plasticity``.
    plasticity : Plasticity, optional
        Plastic hardening after the onset (hardening and ultimate [-]); not with ``damage``.
    rebond : bool, optional
        A broken bond re-forms when its particles touch again; default False.
    """

    def __init__(self, law: LinearElastic, criterion: Criterion | None,
                 damage: Damage | None = None, plasticity: Plasticity | None = None,
                 rebond: bool = False):
        if not isinstance(law, LinearElastic):
            raise BondemInputError(f"law={law!r}: expected bondem.bonds.LinearElastic")
        if criterion is None:
            criterion = Unbreakable()
        if not isinstance(criterion, Criterion):
            raise BondemInputError(f"criterion={criterion!r}: expected a bondem.bonds "
                                   "criterion (TensionOnly, Thresholds, Elliptic, Paraboloid, "
                                   "Unbreakable; 3D only: LinearSum, Beam) or None "
                                   "(unbreakable)")
        if damage is not None and not isinstance(damage, Damage):
            raise BondemInputError(f"damage={damage!r}: expected bondem.bonds.Damage or None")
        if plasticity is not None and not isinstance(plasticity, Plasticity):
            raise BondemInputError(f"plasticity={plasticity!r}: expected "
                                   "bondem.bonds.Plasticity or None")
        if plasticity is not None and isinstance(criterion, Beam):
            raise BondemInputError(f"criterion={criterion!r}: Beam has no plastic return "
                                   "mapping (two yield surfaces); give damage= or no "
                                   "plasticity=")
        if damage is not None and plasticity is not None:
            raise BondemInputError("BondModel: give damage= or plasticity=, not both")
        if not isinstance(rebond, bool | np.bool_):
            raise BondemInputError(f"rebond={rebond!r}: expected True or False")
        self.law = law
        self.criterion = criterion
        self.damage = damage
        self.plasticity = plasticity
        self.rebond = bool(rebond)

    @property
    def inelastic_code(self) -> int:
        if self.damage is not None:
            return self.damage.code
        if self.plasticity is not None:
            return PLASTIC
        return BRITTLE

    def table(self, ids, stiffness, mass, inertia) -> tuple[np.ndarray, np.ndarray]:
        """The integer and parameter rows (``layout``) of bonds between the particle ids
        ``ids`` (k, 2) with stiffnesses (k_n, k_t, k_r) (each (k,)) and the pairs' masses
        and inertias (k, 2): dashpots c = 2ζ sqrt(m* k) (I* for the rotation)."""
        kn, kt, kr = stiffness
        k = ids.shape[0]
        m1, m2 = mass[:, 0], mass[:, 1]
        i1, i2 = inertia[:, 0], inertia[:, 1]
        zeta = self.law.damping_ratio
        crit = self.criterion
        par = np.zeros((k, L.NPAR))
        par[:, L.P_KN], par[:, L.P_KT], par[:, L.P_KR] = kn, kt, kr
        par[:, L.P_CN] = 2 * zeta * np.sqrt(m1 * m2 / (m1 + m2) * kn)
        par[:, L.P_CT] = 2 * zeta * np.sqrt(m1 * m2 / (m1 + m2) * kt)
        par[:, L.P_CR] = 2 * zeta * np.sqrt(i1 * i2 / (i1 + i2) * kr)
        par[:, L.P_FN], par[:, L.P_FC] = crit.fn_c, crit.fc_c
        par[:, L.P_FT], par[:, L.P_MC] = crit.ft_c, crit.m_c
        par[:, L.P_SOFT] = self.damage.softening_ratio if self.damage else 1.0
        if self.plasticity is not None:
            par[:, L.P_HARD] = self.plasticity.hardening
            par[:, L.P_PULT] = self.plasticity.ultimate
        ints = np.zeros((k, L.NINT), np.int32)
        ints[:, L.I_ID1], ints[:, L.I_ID2] = ids[:, 0], ids[:, 1]
        ints[:, L.I_SLOT] = -1
        ints[:, L.I_CRIT] = crit.kind
        ints[:, L.I_INELASTIC] = self.inelastic_code
        ints[:, L.I_REBOND] = int(self.rebond)
        return ints, par
