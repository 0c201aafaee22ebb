"""Host-side contact models: validate parameters and mix them into per-pair tables.

A model is a composition of roles (normal, damping, tangential, rolling, and in 3D
twisting); its ``table`` method returns ``coef[mat_i, mat_j, :]`` (columns in ``pair.py``)
for the compiled kernel: the 2D row (``NCOEF`` columns) by default, the 3D row with the
twisting columns ``C_KTW``, ``C_MUTW`` after the 2D ones with ``dimension=3`` (so the 2D
tables, and every 2D result, are those of a model without twisting).

Rolling and twisting resistance are the PFC/YADE form: a rotational spring whose moment is
capped at μ_r R* f_n (rolling) and μ_tw R* f_n (twisting), R* = R1R2/(R1+R2); not
Marshall's (2009) limit, which scales the twisting cap with the contact radius.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from ..materials import Material
from ..validation import BondemInputError, in_range, positive, real
from . import normal
from .pair import (
    C_DA,
    C_DB,
    C_K2,
    C_KC,
    C_KN,
    C_KR,
    C_KT,
    C_KTW,
    C_MU,
    C_MUR,
    C_MUTW,
    C_PHIF,
    HIST_FLIP,
    NCOEF,
    NCOEF3,
    NHIST,
)
from .restitution import (
    HERTZ_A_MAX,
    LINEAR_ZETA_MAX,
    hertz_damped_collision,
    hertz_damping_for_ratio,
    hertz_damping_for_restitution,
    linear_clipped_collision,
    linear_zeta_for_restitution,
)


@functools.cache
def _lowest_restitution(law: str) -> float:
    """The smallest restitution the dashpot of ``law`` can give (clipped collision)."""
    if law == "linear":
        return float(linear_clipped_collision(LINEAR_ZETA_MAX)[0])
    return float(hertz_damped_collision(HERTZ_A_MAX)[0])


def _restitution(name: str, value, law: str) -> float:
    """A target restitution in the range the dashpot of ``law`` can reach."""
    e = in_range(name, value, 0.0, 1.0)
    lo = _lowest_restitution(law)
    if e < lo:
        raise BondemInputError(f"{name}={value!r}: the {law} contact's dashpot reaches "
                               f"restitutions in [{lo:.4f}, 1] only")
    return e


def _check_materials(mats: Sequence[Material], law: str) -> None:
    for m in mats:
        if m.restitution is not None:
            _restitution(f"Material({m.name!r}).restitution", m.restitution, law)


def _pair_value(own, mats: Sequence[Material], attr: str, default: float, mix):
    n = len(mats)
    out = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            if own is not None:
                out[a, b] = own
            else:
                va, vb = getattr(mats[a], attr), getattr(mats[b], attr)
                vals = [v for v in (va, vb) if v is not None]
                out[a, b] = mix(vals) if vals else default
    return out


class ContactModel:
    """Base class of the non-cohesive contact models (shared by particle pairs and walls).

    Parameters
    ----------
    friction : float or None
        Coulomb friction coefficient μ [-], >= 0; None: mixed from the materials.
    rolling_stiffness : float
        Rolling spring stiffness k_r [N m/rad], >= 0.
    rolling_friction : float
        Rolling friction coefficient μ_r [-], >= 0 (moment limit μ_r R* f_n: the PFC/YADE
        form, not Marshall's).
    twisting_stiffness : float
        Twisting spring stiffness k_tw [N m/rad], >= 0 (3D only).
    twisting_friction : float
        Twisting friction coefficient μ_tw [-], >= 0 (moment limit μ_tw R* f_n; 3D only).
    """

    law: int = normal.LINEAR
    # class defaults: the state of a model saved before twisting existed
    twisting_stiffness: float = 0.0
    twisting_friction: float = 0.0

    @property
    def nhist(self) -> int:
        """History columns per contact: H_FT, H_BOND, H_FD, and H_MR with rolling
        resistance."""
        return NHIST + 1 if self.rolling_stiffness > 0.0 else NHIST

    @property
    def hist_flip(self) -> tuple[float, ...]:
        return HIST_FLIP[: self.nhist]

    def __init__(self, friction, rolling_stiffness, rolling_friction, twisting_stiffness=0.0,
                 twisting_friction=0.0):
        self.friction = None if friction is None else positive("friction", friction, True)
        self.rolling_stiffness = positive("rolling_stiffness", rolling_stiffness, True)
        self.rolling_friction = positive("rolling_friction", rolling_friction, True)
        self.twisting_stiffness = positive("twisting_stiffness", twisting_stiffness, True)
        self.twisting_friction = positive("twisting_friction", twisting_friction, True)

    def check_dimension(self, dimension: int) -> None:
        """Refuse what the ``dimension`` (2 or 3) cannot model: twisting in 2D, where a
        contact has no twisting degree of freedom."""
        if dimension not in (2, 3):
            raise BondemInputError(f"dimension={dimension!r}: must be 2 or 3")
        if dimension == 2 and (self.twisting_stiffness > 0.0 or self.twisting_friction > 0.0):
            raise BondemInputError(
                f"{type(self).__name__}(twisting_stiffness={self.twisting_stiffness!r}, "
                f"twisting_friction={self.twisting_friction!r}): twisting resistance acts in "
                "3D only (bondem.spheres.Simulation); a 2D contact has no twisting degree of "
                "freedom: leave both at 0")

    def table(self, mats: Sequence[Material], dimension: int = 2) -> np.ndarray:
        """Coefficient rows ``coef[mat_i, mat_j, :]`` of every material pair.

        Parameters
        ----------
        mats : sequence of Material
            The simulation's materials.
        dimension : int
            2: the 2D rows (``NCOEF`` columns; refuses twisting parameters); 3: the 3D rows
            (``NCOEF3`` columns: the 2D ones, then ``C_KTW``, ``C_MUTW``).
        """
        self.check_dimension(dimension)
        coef = self._table(mats)
        if dimension == 2:
            return coef
        out = np.zeros(coef.shape[:2] + (NCOEF3,))
        out[:, :, :NCOEF] = coef
        out[:, :, C_KTW] = self.twisting_stiffness
        out[:, :, C_MUTW] = self.twisting_friction
        return out

    def _table(self, mats: Sequence[Material]) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    @staticmethod
    def _twisting_w2(coef_max: np.ndarray, inertia) -> list:
        """The twisting mode's squared frequency k_tw 2/I [1/s²] of 3D rows (none in 2D)."""
        if coef_max.shape[-1] > C_KTW:
            return [coef_max[:, C_KTW] * 2.0 / inertia]
        return []

    def _common(self, coef, mats):
        coef[:, :, C_MU] = _pair_value(self.friction, mats, "friction", 0.0, min)
        coef[:, :, C_KR] = self.rolling_stiffness
        coef[:, :, C_MUR] = self.rolling_friction

    def omega2_and_zeta(self, coef_row_max: np.ndarray, radius, mass, inertia):
        """Squared highest two-body angular frequency [1/s²] and damping ratio per particle."""
        raise NotImplementedError  # pragma: no cover


class Linear(ContactModel):
    """Linear spring-dashpot contact with Coulomb friction (eq. 3 of the seed).

    Damping is given by at most one of ``damping_ratio``, ``restitution`` and
    ``damping_coefficient``; with none, the materials' restitution (mixed as the minimum of
    the pair), else no damping.

    Parameters
    ----------
    kn : float
        Normal stiffness k_n [N/m], > 0.
    kt : float, optional
        Tangential stiffness k_t [N/m], >= 0; default kn/2.
    friction : float, optional
        Coulomb friction coefficient μ [-], >= 0; default: mixed from the materials
        (μ = min(μ1, μ2)), else 0.
    damping_ratio : float, optional
        Normal damping ratio ζ [-], in [0, 0.999]: c = 2ζ sqrt(m* kn).
    restitution : float, optional
        Target normal restitution e [-], in [e_min, 1] where e_min is the lowest the clipped
        dashpot reaches: ζ is solved so that the *clipped* collision restitutes e exactly
        (see ``restitution.py``).
    damping_coefficient : float, optional
        Constant normal dashpot coefficient c [N s/m], >= 0.
    rolling_stiffness : float, optional
        Rolling spring stiffness k_r [N m/rad], >= 0; default 0 (no rolling resistance).
    rolling_friction : float, optional
        Rolling friction coefficient μ_r [-], >= 0 (moment limit μ_r R* f_n, the PFC/YADE
        form); default 0.
    twisting_stiffness : float, optional
        Twisting spring stiffness k_tw [N m/rad], >= 0; default 0. 3D only: a 2D
        simulation refuses a nonzero value.
    twisting_friction : float, optional
        Twisting friction coefficient μ_tw [-], >= 0 (moment limit μ_tw R* f_n); default 0.
        3D only.
    """

    law = normal.LINEAR

    def __init__(self, kn: float, kt: float | None = None, friction: float | None = None,
                 damping_ratio: float | None = None, restitution: float | None = None,
                 damping_coefficient: float | None = None, rolling_stiffness: float = 0.0,
                 rolling_friction: float = 0.0, twisting_stiffness: float = 0.0,
                 twisting_friction: float = 0.0):
        super().__init__(friction, rolling_stiffness, rolling_friction, twisting_stiffness,
                         twisting_friction)
        self.kn = positive("kn", kn)
        self.kt = 0.5 * self.kn if kt is None else positive("kt", kt, allow_zero=True)
        given = [p for p, v in (("damping_ratio", damping_ratio), ("restitution", restitution),
                                ("damping_coefficient", damping_coefficient)) if v is not None]
        if len(given) > 1:
            raise BondemInputError(f"Linear: give at most one of {given}, not all of them")
        self.damping_ratio = None if damping_ratio is None else in_range(
            "damping_ratio", damping_ratio, 0.0, 0.999)
        self.restitution = None if restitution is None else _restitution(
            "restitution", restitution, "linear")
        self.damping_coefficient = None if damping_coefficient is None else positive(
            "damping_coefficient", damping_coefficient, allow_zero=True)

    def _table(self, mats: Sequence[Material]) -> np.ndarray:
        if self.restitution is None and self.damping_ratio is None \
                and self.damping_coefficient is None:
            _check_materials(mats, "linear")
        n = len(mats)
        coef = np.zeros((n, n, NCOEF))
        coef[:, :, C_KN] = self.kn
        coef[:, :, C_KT] = self.kt
        self._common(coef, mats)
        if self.damping_ratio is not None:
            coef[:, :, C_DA] = 2.0 * self.damping_ratio
        elif self.damping_coefficient is not None:
            coef[:, :, C_DB] = self.damping_coefficient
        else:
            e = _pair_value(self.restitution, mats, "restitution", 1.0, min)
            for a in range(n):
                for b in range(n):
                    coef[a, b, C_DA] = 2.0 * linear_zeta_for_restitution(e[a, b])
        return coef

    def omega2_and_zeta(self, coef_max, radius, mass, inertia):
        # two equal particles: normal 2kn/m; tangential + rotation kt (2/m + 2R²/I); rolling 2kr/I
        m_eff = 0.5 * mass
        w2 = np.maximum.reduce([coef_max[:, C_KN] / m_eff,
                                coef_max[:, C_KT] * (2.0 / mass + 2.0 * radius**2 / inertia),
                                coef_max[:, C_KR] * 2.0 / inertia]
                               + self._twisting_w2(coef_max, inertia))
        zeta = 0.5 * coef_max[:, C_DA] + coef_max[:, C_DB] / (2.0 * np.sqrt(m_eff * self.kn))
        return w2, zeta


class Hertz(ContactModel):
    """Hertz–Mindlin contact with Coulomb friction (eq. 2 of the seed).

    f_e = 4/3 E* sqrt(R*) ov^{3/2} with 1/E* = (1-ν1²)/E1 + (1-ν2²)/E2 and R* = R1R2/(R1+R2);
    tangential stiffness k_t = 8 G* a, a = sqrt(R* ov), 1/G* = 2(2-ν1)(1+ν1)/E1 + (same for 2).
    E and ν come from the particle materials (``young``/``poisson`` here are defaults for
    materials that lack them). Damping: at most one of restitution e [-] (exact for any
    impact velocity, see ``restitution.py``) or damping_ratio ζ [-] on the tangent stiffness
    (Tsuji et al. 1992): c = 2ζ sqrt(m* df_e/dov) = 2ζ sqrt(m* 2E* sqrt(R* ov)), which grows
    as ov^{1/4}, so the restitution it gives does not depend on the impact velocity either
    (``restitution.hertz_damped_collision(sqrt(6) ζ)``); neither: the materials' restitution,
    else no damping. Rolling and twisting as for ``Linear``. ``overlap_ratio`` sets the
    overlap, as a fraction of R*, at which the stiffness used for the stable time step is evaluated.

    Parameters
    ----------
    young : float, optional
        Young's modulus E [Pa], > 0, for materials that lack ``young``.
    poisson : float, optional
        Poisson's ratio ν [-], in (-1, 0.5), for materials that lack ``poisson``.
    friction : float, optional
        Coulomb friction coefficient μ [-], >= 0; default: mixed from the materials
        (μ = min(μ1, μ2)), else 0.
    restitution : float, optional
        Target normal restitution e [-], in [e_min, 1] where e_min is the lowest the
        dashpot reaches; exact for any impact velocity.
    rolling_stiffness : float, optional
        Rolling spring stiffness k_r [N m/rad], >= 0; default 0.
    rolling_friction : float, optional
        Rolling friction coefficient μ_r [-], >= 0; default 0.
    twisting_stiffness : float, optional
        Twisting spring stiffness k_tw [N m/rad], >= 0; default 0. 3D only: a 2D
        simulation refuses a nonzero value.
    twisting_friction : float, optional
        Twisting friction coefficient μ_tw [-], >= 0 (moment limit μ_tw R* f_n); default 0.
        3D only.
    overlap_ratio : float, optional
        Overlap, as a fraction of R* [-], in [1e-6, 1], at which the stiffness used for the
        stable time step is evaluated; default 0.05.
    damping_ratio : float, optional
        Damping ratio ζ [-] on the tangent stiffness, in [0, 0.999] (Tsuji et al. 1992).
    """

    law = normal.HERTZ
    damping_ratio: float | None = None  # (the state of a model saved before it existed)

    def __init__(self, young: float | None = None, poisson: float | None = None,
                 friction: float | None = None, restitution: float | None = None,
                 rolling_stiffness: float = 0.0, rolling_friction: float = 0.0,
                 overlap_ratio: float = 0.05, damping_ratio: float | None = None,
                 twisting_stiffness: float = 0.0, twisting_friction: float = 0.0):
        super().__init__(friction, rolling_stiffness, rolling_friction, twisting_stiffness,
                         twisting_friction)
        self.young = None if young is None else positive("young", young)
        self.poisson = None if poisson is None else real("poisson", poisson)
        if self.poisson is not None and not -1.0 < self.poisson < 0.5:
            raise BondemInputError(f"poisson={poisson!r}: must be in (-1, 0.5)")
        given = [p for p, v in (("damping_ratio", damping_ratio), ("restitution", restitution))
                 if v is not None]
        if len(given) > 1:
            raise BondemInputError(f"Hertz: give at most one of {given}, not all of them")
        self.damping_ratio = None if damping_ratio is None else in_range(
            "damping_ratio", damping_ratio, 0.0, 0.999)
        self.restitution = None if restitution is None else _restitution(
            "restitution", restitution, "Hertz")
        self.overlap_ratio = in_range("overlap_ratio", overlap_ratio, 1e-6, 1.0)

    def _elastic(self, m: Material) -> tuple[float, float]:
        E = m.young if m.young is not None else self.young
        nu = m.poisson if m.poisson is not None else self.poisson
        if E is None or nu is None:
            raise BondemInputError(
                f"Hertz: material {m.name or m!r} needs young and poisson (or give them to Hertz)")
        return E, nu

    def _table(self, mats: Sequence[Material]) -> np.ndarray:
        if self.restitution is None and self.damping_ratio is None:
            _check_materials(mats, "Hertz")
        n = len(mats)
        coef = np.zeros((n, n, NCOEF))
        el = [self._elastic(m) for m in mats]
        for a in range(n):
            for b in range(n):
                (E1, n1), (E2, n2) = el[a], el[b]
                e_star = 1.0 / ((1 - n1**2) / E1 + (1 - n2**2) / E2)
                g_star = 1.0 / (2 * (2 - n1) * (1 + n1) / E1 + 2 * (2 - n2) * (1 + n2) / E2)
                coef[a, b, C_KN] = 4.0 / 3.0 * e_star
                coef[a, b, C_KT] = 8.0 * g_star
        self._common(coef, mats)
        if self.damping_ratio is not None:
            coef[:, :, C_DA] = hertz_damping_for_ratio(self.damping_ratio)
            return coef
        e = _pair_value(self.restitution, mats, "restitution", 1.0, min)
        cache: dict[float, float] = {}
        for a in range(n):
            for b in range(n):
                if e[a, b] not in cache:
                    cache[e[a, b]] = hertz_damping_for_restitution(e[a, b])
                coef[a, b, C_DA] = cache[e[a, b]]
        return coef

    def omega2_and_zeta(self, coef_max, radius, mass, inertia):
        m_eff = 0.5 * mass
        r_eff = 0.5 * radius
        a = np.sqrt(r_eff * self.overlap_ratio * r_eff)
        kn_tan = 1.5 * coef_max[:, C_KN] * a  # d f_e / d ov = 2 E* a
        w2 = np.maximum.reduce([kn_tan / m_eff,
                                coef_max[:, C_KT] * a * (2.0 / mass + 2.0 * radius**2 / inertia),
                                coef_max[:, C_KR] * 2.0 / inertia]
                               + self._twisting_w2(coef_max, inertia))
        # c / (2 sqrt(m* k_tan)) with c = A sqrt(m* 4/3 E* a): ζ = A sqrt(2/3) / 2 at every
        # overlap (both grow as a^{1/2}); exactly ``damping_ratio`` when it was given
        zeta = 0.5 * math.sqrt(2.0 / 3.0) * coef_max[:, C_DA]
        return w2, zeta


class Luding(ContactModel):
    """Luding's elasto-plastic adhesive contact (eq. 10 of the seed; Luding 2008, Granular
    Matter 10:235).

    k1 [N/m]: plastic loading slope; k2 [N/m]: elastic un/reloading slope (k1 <= k2; k1 = k2
    with kc = 0 is the linear contact); kc [N/m]: adhesive slope (>= 0); phi_f [-]: plastic
    flow limit overlap for Luding's k2(δmax) option (k2 grows from k1 to k2 up to
    δ* = k2/(k2-k1) φ_f 2R*); None (default) keeps k2 constant as in the seed. The largest
    overlap δmax is a per-contact memory kept across neighbour-list rebuilds.
    kt [N/m] (default k1/2), friction μ with the adhesion-aware limit μ (f_n + kc ov);
    damping: damping_ratio ζ (c = 2ζ sqrt(m* k1)) or damping_coefficient c [N s/m].

    Parameters
    ----------
    k1 : float
        Plastic loading slope [N/m], > 0 and <= k2.
    k2 : float
        Elastic un/reloading slope [N/m], > 0.
    kc : float, optional
        Adhesive (tensile) slope [N/m], >= 0; default 0.
    phi_f : float, optional
        Plastic flow limit overlap φ_f [-], > 0, for the k2(δmax) option; default None
        (k2 constant).
    kt : float, optional
        Tangential stiffness [N/m], >= 0; default k1/2.
    friction : float, optional
        Coulomb friction coefficient μ [-], >= 0; default: mixed from the materials, else 0.
    damping_ratio : float, optional
        Damping ratio ζ [-], in [0, 0.999]: c = 2ζ sqrt(m* k1). Not with
        ``damping_coefficient``.
    damping_coefficient : float, optional
        Constant normal dashpot coefficient c [N s/m], >= 0.
    rolling_stiffness : float, optional
        Rolling spring stiffness k_r [N m/rad], >= 0; default 0.
    rolling_friction : float, optional
        Rolling friction coefficient μ_r [-], >= 0; default 0.
    twisting_stiffness : float, optional
        Twisting spring stiffness k_tw [N m/rad], >= 0; default 0. 3D only: a 2D
        simulation refuses a nonzero value.
    twisting_friction : float, optional
        Twisting friction coefficient μ_tw [-], >= 0 (moment limit μ_tw R* f_n); default 0.
        3D only.
    """

    law = normal.LUDING
    nhist = NHIST + 2  # + rolling moment (possibly unused), δmax
    hist_flip = HIST_FLIP

    def __init__(self, k1: float, k2: float, kc: float = 0.0, phi_f: float | None = None,
                 kt: float | None = None, friction: float | None = None,
                 damping_ratio: float | None = None, damping_coefficient: float | None = None,
                 rolling_stiffness: float = 0.0, rolling_friction: float = 0.0,
                 twisting_stiffness: float = 0.0, twisting_friction: float = 0.0):
        super().__init__(friction, rolling_stiffness, rolling_friction, twisting_stiffness,
                         twisting_friction)
        self.k1 = positive("k1", k1)
        self.k2 = positive("k2", k2)
        if self.k1 > self.k2:
            raise BondemInputError(f"k1={k1!r} > k2={k2!r}: Luding's law needs k1 <= k2 "
                                   "(plastic loading softer than elastic unloading)")
        self.kc = positive("kc", kc, allow_zero=True)
        self.phi_f = 0.0 if phi_f is None else positive("phi_f", phi_f)
        self.kt = 0.5 * self.k1 if kt is None else positive("kt", kt, allow_zero=True)
        if damping_ratio is not None and damping_coefficient is not None:
            raise BondemInputError("Luding: give damping_ratio or damping_coefficient, not both")
        self.damping_ratio = 0.0 if damping_ratio is None else in_range(
            "damping_ratio", damping_ratio, 0.0, 0.999)
        self.damping_coefficient = 0.0 if damping_coefficient is None else positive(
            "damping_coefficient", damping_coefficient, allow_zero=True)

    def _table(self, mats: Sequence[Material]) -> np.ndarray:
        n = len(mats)
        coef = np.zeros((n, n, NCOEF))
        coef[:, :, C_KN] = self.k1
        coef[:, :, C_K2] = self.k2
        coef[:, :, C_KC] = self.kc
        coef[:, :, C_PHIF] = self.phi_f
        coef[:, :, C_KT] = self.kt
        coef[:, :, C_DA] = 2.0 * self.damping_ratio
        coef[:, :, C_DB] = self.damping_coefficient
        self._common(coef, mats)
        return coef

    def omega2_and_zeta(self, coef_max, radius, mass, inertia):
        m_eff = 0.5 * mass
        kn = np.maximum(coef_max[:, C_K2], coef_max[:, C_KC])  # stiffest branch
        w2 = np.maximum.reduce([kn / m_eff,
                                coef_max[:, C_KT] * (2.0 / mass + 2.0 * radius**2 / inertia),
                                coef_max[:, C_KR] * 2.0 / inertia]
                               + self._twisting_w2(coef_max, inertia))
        zeta = (0.5 * coef_max[:, C_DA] * np.sqrt(coef_max[:, C_KN] / kn)
                + coef_max[:, C_DB] / (2.0 * np.sqrt(m_eff * kn)))
        return w2, zeta
