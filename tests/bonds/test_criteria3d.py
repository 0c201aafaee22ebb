"""The shared criteria, damage and plasticity on the 3D bond's four loads (issue 33):
N (tension-positive), |T|, |M_b| and the signed twist M_t. Closed forms from the formulas of
the issue (the 3D paraboloid, LAMMPS' linear sum, PFC's parallel-bond beam), and the 2D
consistency of the four-load kernels with M_t = 0 (bitwise).

Every kernel is called with float arguments only (one numba signature each)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bondem.bonds import (
    Beam,
    BondModel,
    Damage,
    Elliptic,
    LinearElastic,
    LinearSum,
    Paraboloid,
    Plasticity,
    TensionOnly,
    Thresholds,
    Unbreakable,
)
from bondem.bonds import criteria as C
from bondem.bonds import inelastic as In
from bondem.validation import BondemInputError

INF = math.inf
# strengths: tension, compression [N], shear [N], bending, twist [N m] (powers of two where
# the products below must be exact)
FN, FC, FT, MB, MT = 4.0, 6.0, 2.0, 1.0, 0.5
TANPHI = 0.25
# Two roundings (the inverse strength, the product) of O(1) terms, and the sum of at most
# four O(1) terms: |κ| on the surface is a few ulp of 1 (2.2e-16); 1e-15 allows 4 ulp.
SURF = 1e-15
STRENGTHS = {C.TENSION: (FN, INF, INF, INF, INF), C.THRESHOLDS: (FN, FC, FT, MB, MT),
             C.ELLIPTIC: (FN, FC, FT, MB, MT), C.PARABOLOID: (FN, INF, FT, MB, MT),
             C.LINEAR_SUM: (FN, INF, FT, MB, MT), C.BEAM: (FN, INF, FT, MB, MT)}
OLD = (C.TENSION, C.THRESHOLDS, C.ELLIPTIC, C.PARABOLOID)
NEW = (C.LINEAR_SUM, C.BEAM)


def kap(kind, N, T, Mb, Mt, strengths=None, tanphi=None):
    """(κ, tn, tt, tb, tw) with the kind's strengths (floats only)."""
    s = STRENGTHS[kind] if strengths is None else strengths
    tp = (TANPHI if kind == C.BEAM else 0.0) if tanphi is None else tanphi
    return C.kappa_terms4(kind, float(N), float(T), float(Mb), float(Mt),
                          *(float(v) for v in s), float(tp))


def s_of(kind, N, T, Mb, Mt, strengths=None, tanphi=None):
    """Load factor of the loads (``load_factor4`` from their terms)."""
    s = STRENGTHS[kind] if strengths is None else strengths
    tp = (TANPHI if kind == C.BEAM else 0.0) if tanphi is None else tanphi
    _, tn, tt, tb, tw = kap(kind, N, T, Mb, Mt, s, tp)
    return C.load_factor4(kind, float(N), tn, tt, tb, tw, C.inverse_strength(float(s[2])),
                          float(tp))


# ---------------------------------------------------------------- surface points by hand
# Pure modes: each load alone at its strength (the other terms 0): κ = 1 - 1 = 0.
PURE = [(C.TENSION, (FN, 0, 0, 0))]
for _k in (C.THRESHOLDS, C.ELLIPTIC, C.PARABOLOID, C.LINEAR_SUM):
    PURE += [(_k, (FN, 0, 0, 0)), (_k, (0, FT, 0, 0)), (_k, (0, 0, MB, 0)),
             (_k, (0, 0, 0, MT)), (_k, (0, 0, 0, -MT))]
PURE += [(C.THRESHOLDS, (-FC, 0, 0, 0)), (C.ELLIPTIC, (-FC, 0, 0, 0))]
# BEAM (F_σ = FN, M_σ = MB, F_τ = FT, M_τ = MT, tanφ = 1/4): tension alone (d = 1 - 1/4·4/2
# = 1/2 > 0, no shear), bending alone, shear and twist alone at N = 0.
PURE += [(C.BEAM, (FN, 0, 0, 0)), (C.BEAM, (0, 0, MB, 0)), (C.BEAM, (0, FT, 0, 0)),
         (C.BEAM, (0, 0, 0, MT)), (C.BEAM, (0, 0, 0, -MT))]
# Mixed points from the formulas:
MIXED = [
    # thresholds: the largest ratio is 1, the others below
    (C.THRESHOLDS, (0.5 * FN, FT, 0.5 * MB, -0.25 * MT)),
    # elliptic: four ratios 1/2, squares 1/4 each
    (C.ELLIPTIC, (0.5 * FN, 0.5 * FT, 0.5 * MB, -0.5 * MT)),
    (C.ELLIPTIC, (-0.5 * FC, 0.5 * FT, 0.5 * MB, 0.5 * MT)),
    # 3D paraboloid: N/fn = 1/4 and three squared ratios 1/4
    (C.PARABOLOID, (0.25 * FN, 0.5 * FT, 0.5 * MB, -0.5 * MT)),
    # paraboloid in compression: N/fn = -1/4, squares 1/2 + 1/4 + 1/2 = 5/4
    (C.PARABOLOID, (-0.25 * FN, math.sqrt(0.5) * FT, 0.5 * MB, math.sqrt(0.5) * MT)),
    # linear sum: four ratios 1/4; in compression N does not act (clamped at 0)
    (C.LINEAR_SUM, (0.25 * FN, 0.25 * FT, 0.25 * MB, -0.25 * MT)),
    (C.LINEAR_SUM, (-10.0 * FN, 0.5 * FT, 0.25 * MB, 0.25 * MT)),
    # beam, σ branch: N/F_σ + |M_b|/M_σ = 1/2 + 1/2 (shear part 0 < 1)
    (C.BEAM, (0.5 * FN, 0, 0.5 * MB, 0)),
    # beam, τ branch in compression: strength c A + |N| tanφ = 2 + 4/4 = 3 = |T|
    (C.BEAM, (-FN, 3.0, 0, 0)),
    # in tension: 2 - 2/4 = 1.5, shared by T and twist: |T|/F_τ + |M_t|/M_τ = 1/2 + 1/4
    (C.BEAM, (2.0, 1.0, 0, 0.125)),
]


@pytest.mark.parametrize("kind,loads", PURE + MIXED)
def test_kappa_zero_on_surface_and_negative_inside(kind, loads):
    k, *_ = kap(kind, *loads)
    assert abs(k) <= SURF
    # inside: 0.9 times a surface point (every criterion is star-shaped about 0 along these
    # rays: κ(0.9 F) < 0 strictly; the margin is O(0.1), far above round-off)
    assert kap(kind, *(0.9 * v for v in loads))[0] < -0.05


def test_beam_inside_and_apex():
    # inside points (by hand): small loads in each branch
    assert kap(C.BEAM, 1.0, 0.5, 0.25, 0.1)[0] < 0.0  # 1/4+1/4; (1/4+1/5)/(1-1/8)
    assert kap(C.BEAM, -2.0, 2.0, 0.0, 0.0)[0] < 0.0  # compression: strength 2.5 > 2
    assert kap(C.BEAM, 2.0, 2.0, 0.0, 0.0)[0] > 0.0  # tension: strength 1.5 < 2
    no_sigma = (INF, INF, FT, MB, MT)
    # at the apex N = F_τ/tanφ = 8 the shear strength is 0: κ = 0 with no shear
    assert kap(C.BEAM, 8.0, 0.0, 0.0, 0.0, no_sigma)[0] == 0.0
    assert kap(C.BEAM, 7.0, 0.0, 0.0, 0.0, no_sigma)[0] == -1.0  # 0/(1-7/8) - 1
    # beyond the apex (d = 1 - 10/8 < 0) the bond has failed: κ = b - d = 0 + 1/4 >= 0
    assert kap(C.BEAM, 10.0, 0.0, 0.0, 0.0, no_sigma)[0] == pytest.approx(0.25, abs=SURF)
    assert kap(C.BEAM, 10.0, 1.0, 0.0, 0.0, no_sigma)[0] == pytest.approx(0.75, abs=SURF)


def test_beam_stress_form_from_the_radii():
    """The strength forces of ``Beam.strengths3`` put κ = 0 where PFC's stresses reach the
    strengths: σ = N/A + β̄|M_b| r_b/I = σ_c, τ = |T|/A + β̄|M_t| r_b/J = c - (N/A) tanφ."""
    sc, c, phi, beta, ratio = 2e6, 3e6, 30.0, 0.5, 0.8
    crit = Beam(sc, c, phi, moment_factor=beta, radius_ratio=ratio)
    r1, r2 = 1e-3, 2e-3
    rb = ratio * 1e-3
    area, inertia = math.pi * rb**2, math.pi * rb**4 / 4.0
    polar = 2.0 * inertia
    st = [float(a[0]) for a in crit.strengths3(np.array([r1]), np.array([r2]))]
    # hand values (A, I, J of a circle): same operations up to order, 4 ulp
    np.testing.assert_allclose(st, [area * sc, INF, area * c, inertia * sc / (beta * rb),
                                    polar * c / (beta * rb), math.tan(math.radians(phi))],
                               rtol=1e-15)
    # σ branch: half the strength from N, half from bending
    N, Mb = 0.5 * sc * area, 0.5 * sc * inertia / (beta * rb)
    # the τ branch at a tension N: |T|/A = 0.6 τ_c, β̄|M_t| r_b/J = 0.4 τ_c
    tau_c = c - (N / area) * math.tan(math.radians(phi))
    T, Mt = 0.6 * tau_c * area, -0.4 * tau_c * polar / (beta * rb)
    strengths, tp = st[:5], st[5]
    # relative round-off of the stress sums and of the strength forces: ~10 ulp
    assert abs(kap(C.BEAM, N, 0.0, Mb, 0.0, strengths, tp)[0]) <= 1e-14
    assert abs(kap(C.BEAM, N, T, 0.0, Mt, strengths, tp)[0]) <= 1e-14
    # moment_factor 0: moments never load the bond
    st0 = Beam(sc, c, phi, moment_factor=0.0).strengths3(np.array([r1]), np.array([r2]))
    assert st0[3][0] == INF and st0[4][0] == INF


def test_constant_strengths3():
    r = np.array([1e-3, 2e-3, 3e-3])
    fn, fc, ft, mb, mt, tp = Paraboloid(1.0, 2.0, 3.0, mt_c=4.0).strengths3(r, r)
    assert fn.shape == (3,)
    assert (fn == 1.0).all() and (fc == INF).all() and (ft == 2.0).all()
    assert (mb == 3.0).all() and (mt == 4.0).all() and (tp == 0.0).all()
    fn, fc, ft, mb, mt, tp = LinearSum(1.0, 2.0, 3.0, 4.0).strengths3(r, r)
    assert (fn == 1.0).all() and (ft == 2.0).all() and (mb == 3.0).all() and (mt == 4.0).all()


# ---------------------------------------------------------------- failure modes
@pytest.mark.parametrize("kind,loads,mode", [
    (C.THRESHOLDS, (FN, 0, 0, 0), "tension"), (C.THRESHOLDS, (-FC, 0, 0, 0), "compression"),
    (C.THRESHOLDS, (0, FT, 0, 0), "shear"), (C.THRESHOLDS, (0, 0, MB, 0), "bending"),
    (C.PARABOLOID, (0, 0, 0, -MT), "twist"), (C.LINEAR_SUM, (0, 0, 0, MT), "twist"),
    (C.LINEAR_SUM, (0, 0, 1.2 * MB, 0), "bending"),
    # equal shares: no term carries 60 %
    (C.LINEAR_SUM, (0.25 * FN, 0.25 * FT, 0.25 * MB, 0.25 * MT), "mixed"),
    (C.ELLIPTIC, (0.5 * FN, 0.5 * FT, 0.5 * MB, 0.5 * MT), "mixed"),
    # a paraboloid failing in shear under compression: compression lowers κ, it is no cause
    (C.PARABOLOID, (-2.0 * FN, 1.8 * FT, 0, 0), "shear"),
    (C.BEAM, (0.25 * FN, 0, 0.9 * MB, 0), "bending"), (C.BEAM, (-FN, 3.0, 0, 0), "shear"),
    (C.BEAM, (0, 0.2 * FT, 0, MT), "twist"),
])
def test_failure_mode_is_the_dominant_term(kind, loads, mode):
    k, tn, tt, tb, tw = kap(kind, *loads)
    assert k >= -SURF
    code = C.failure_mode4(float(loads[0]), tn, tt, tb, tw)
    assert C.MODE_NAMES_3D[code] == mode


def test_mode_tables():
    assert C.MODE_NAMES_3D[: len(C.MODE_NAMES)] == C.MODE_NAMES  # the 2D codes unchanged
    assert C.MODE_NAMES_3D[C.MODE_BENDING] == "bending"
    assert C.MODE_NAMES_3D[C.MODE_TWIST] == "twist"
    assert C.MODE_NAMES[C.MODE_MOMENT] == "moment"
    assert C.failure_mode4(0.0, 0.0, 0.0, 0.0, 0.0) == C.MODE_NONE


# ---------------------------------------------------------------- load factor
RNG = np.random.default_rng(33)
DIRECTIONS = [RNG.normal(size=4) * np.array([FN, FT, MB, MT]) for _ in range(12)]


@pytest.mark.parametrize("kind", [C.THRESHOLDS, C.ELLIPTIC, C.PARABOLOID, *NEW])
def test_load_factor_on_proportional_paths(kind):
    """Loads λ F0 reach κ = 0 at λ = 1/s(F0): F0/s is on the surface, a little less is
    inside and a little more outside."""
    for d in DIRECTIONS:
        F0 = (d[0], abs(d[1]), abs(d[2]), d[3])
        s = s_of(kind, *F0)
        if s == 0.0:  # BEAM in compression with little shear: never reached
            assert kind == C.BEAM and kap(kind, *(1e3 * v for v in F0))[0] < 0.0
            continue
        # κ(F0/s): ~10 roundings (the quadratic's root, the ratios) of O(1) terms
        assert abs(kap(kind, *(v / s for v in F0))[0]) <= 1e-13
        assert kap(kind, *(0.99 * v / s for v in F0))[0] < 0.0
        assert kap(kind, *(1.01 * v / s for v in F0))[0] > 0.0
    # a surface point scaled by λ has s = λ (damage_load_factor4 from the strengths)
    for kind_, loads in PURE + MIXED:
        if kind_ != kind:
            continue
        for lam in (0.5, 2.0, 3.0):
            st = STRENGTHS[kind]
            s = In.damage_load_factor4(kind, *(float(lam * v) for v in loads),
                                       *(float(v) for v in st),
                                       TANPHI if kind == C.BEAM else 0.0)
            assert s == pytest.approx(lam, rel=1e-14)  # a few roundings of λ


def test_load_factor_closed_forms():
    # linear sum, homogeneous of degree 1: s = Σ ratios; compression does not count
    assert s_of(C.LINEAR_SUM, 2.0, 1.0, 0.5, -0.25) == 0.5 + 0.5 + 0.5 + 0.5
    assert s_of(C.LINEAR_SUM, -2.0, 1.0, 0.0, 0.0) == 0.5
    # beam: s = max(tn + tb, tt + tw + tanφ N / F_τ): (1/2 + 1/2, 1/2 + 1/4 + 1/4)
    assert s_of(C.BEAM, 2.0, 1.0, 0.5, 0.125) == 1.0
    assert s_of(C.BEAM, 2.0, 2.0, 0.0, 0.0) == pytest.approx(1.25, abs=SURF)
    # pure compression without shear never reaches the beam's surface
    assert s_of(C.BEAM, -2.0, 0.0, 0.0, 0.0) == 0.0
    # paraboloid: a/s² + tn/s = 1 with tn = 1/8, a = 3/16 (three ratios 1/4) at F0 = 1/2 of
    # the mixed surface point above: s = 1/2
    assert s_of(C.PARABOLOID, 0.125 * FN, 0.25 * FT, 0.25 * MB, 0.25 * MT) == \
        pytest.approx(0.5, rel=1e-15)


# ---------------------------------------------------------------- 2D consistency, bitwise
def test_four_load_kernels_equal_the_2d_kernels_with_no_twist():
    """With M_t = 0 the 4-load kernels give the 2D kernels' values bitwise for the 2D codes
    (T and M enter the 2D kernels with their sign, the 3D ones as magnitudes)."""
    rng = np.random.default_rng(7)
    loads = rng.normal(size=(40, 3)) * np.array([FN, FT, MB])
    for kind in OLD:
        fn, fc, ft, mb, mt = STRENGTHS[kind]
        for N, T, M in loads:
            N, T, M = float(N), float(T), float(M)
            k2 = C.kappa_terms(kind, N, T, M, fn, fc, ft, mb)
            k3 = C.kappa_terms4(kind, N, abs(T), abs(M), 0.0, fn, fc, ft, mb, mt, 0.0)
            assert k3[:4] == k2 and k3[4] == 0.0
            s2 = C.load_factor(kind, *k2[1:])
            assert C.load_factor4(kind, N, *k3[1:], 1.0 / ft, 0.0) == s2
            assert In.damage_load_factor4(kind, N, abs(T), abs(M), 0.0, fn, fc, ft, mb, mt,
                                          0.0) == In.damage_load_factor(kind, N, T, M, fn, fc,
                                                                        ft, mb)
            if kind == C.TENSION or k2[0] <= 0.0:
                continue
            kn, kt, kr = 1e6, 4e5, 0.3
            p2 = In.plastic_return(kind, N, abs(T), abs(M), kn, kt, kr, fn, fc, ft, mb)
            p3 = In.plastic_return4(kind, N, abs(T), abs(M), 0.0, kn, kt, kr, 2.0 * kr, fn,
                                    fc, ft, mb, mt)
            assert p3[:3] == p2 and p3[3] == 0.0


# ---------------------------------------------------------------- plasticity
# kn, kt [N/m], kb, ktw [N m/rad]: k_i = c_i² (balanced: every load moves by O(1) in a
# return, so the multiplier is well conditioned from each of them)
K = (FN**2, FT**2, MB**2, MT**2)


def ret(kind, N, T, Mb, Mt):
    return In.plastic_return4(kind, float(N), float(T), float(Mb), float(Mt), *K,
                              *STRENGTHS[kind])


@pytest.mark.parametrize("kind", [C.ELLIPTIC, C.PARABOLOID, C.LINEAR_SUM])
def test_plastic_return_lands_on_the_surface(kind):
    for d in DIRECTIONS:
        trial = (3.0 * d[0], 3.0 * abs(d[1]), 3.0 * abs(d[2]), 3.0 * d[3])
        if kap(kind, *trial)[0] <= 0.0:
            continue
        N, T, Mb, Mt = ret(kind, *trial)
        # bisection to the round-off of λ: κ(hi) <= 0, within ~1e-15 of 0 (1e-12: margin)
        assert -1e-12 <= kap(kind, N, T, Mb, Mt)[0] <= 0.0
        assert T >= 0.0 and Mb >= 0.0
        assert math.copysign(1.0, Mt) == math.copysign(1.0, trial[3]) or Mt == 0.0
        # inside the trial's box: the return never grows a magnitude
        assert abs(Mt) <= abs(trial[3]) and T <= trial[1] and Mb <= trial[2]


def test_plastic_return_linear_sum_closed_form():
    """Associated flow on a plane: x_i = x_i^tr - λ k_i/c_i, with Σ x_i/c_i = 1, so
    λ = (Σ x_i^tr/c_i - 1) / Σ k_i/c_i² while no magnitude reaches 0."""
    tr = np.array([2.0, 1.0, 0.5, 0.25])  # ratios 1/2 each: Σ = 2, λ = 1/4, x_i = c_i/4
    c = np.array([FN, FT, MB, MT])
    k = np.array(K)
    lam = (np.sum(tr / c) - 1.0) / np.sum(k / c**2)
    expect = tr - lam * k / c
    assert (expect > 0).all()
    # λ from the bisection: round-off of λ and of the sum, 1e-12 relative
    np.testing.assert_allclose(ret(C.LINEAR_SUM, *tr), expect, rtol=1e-12)
    # a small bending moment reaches 0 first and stays there (the corner of the surface):
    # then λ solves the sum over the three others
    tr = np.array([2.0, 1.0, 1e-9, -0.25])
    got = ret(C.LINEAR_SUM, *tr)
    on = np.array([True, True, False, True])
    a = np.abs(tr)
    lam = (np.sum(a[on] / c[on]) - 1.0) / np.sum(k[on] / c[on] ** 2)
    expect = np.where(on, a - lam * k / c, 0.0) * np.sign(tr)
    np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-15)
    assert got[2] == 0.0


def test_plastic_return_paraboloid_is_associated():
    """∂κ/∂F of the paraboloid is (1/fn, 2T/ft², 2M_b/mb², 2M_t/mt²): the returned loads
    satisfy trial - F = λ K ∂κ/∂F(F) with one λ for the four loads."""
    tr = (3.0, 2.5, 1.5, -0.8)
    N, T, Mb, Mt = ret(C.PARABOLOID, *tr)
    kn, kt, kb, ktw = K
    lams = [(tr[0] - N) / (kn / FN), (tr[1] - T) / (kt * 2 * T / FT**2),
            (tr[2] - Mb) / (kb * 2 * Mb / MB**2), (tr[3] - Mt) / (ktw * 2 * Mt / MT**2)]
    # the closed-form scalings of the return are exact up to ~5 roundings each
    np.testing.assert_allclose(lams, lams[0], rtol=1e-12)


def test_thresholds_and_tension_clamp():
    assert ret(C.THRESHOLDS, 10.0, 10.0, 10.0, -10.0) == (FN, FT, MB, -MT)
    assert ret(C.THRESHOLDS, -10.0, 1.0, 0.5, 0.25) == (-FC, 1.0, 0.5, 0.25)
    assert ret(C.TENSION, 10.0, 3.0, 2.0, -1.0) == (FN, 3.0, 2.0, -1.0)


def test_beam_refuses_plasticity():
    law = LinearElastic(1e6, 4e5, 0.1)
    with pytest.raises(BondemInputError, match="Beam"):
        BondModel(law, Beam(1e6, 1e6, 30.0), plasticity=Plasticity())
    BondModel(law, Beam(1e6, 1e6, 30.0), damage=Damage(2.0))  # damage is fine
    BondModel(law, LinearSum(1.0, 1.0, 1.0, 1.0), plasticity=Plasticity())


def test_damage_law_on_the_3d_load_factor():
    # twice a surface point of the linear sum: s = 2; linear softening with s_f = 3:
    # η = s_f (s - 1) / (s (s_f - 1)) = 3/4
    s = In.damage_load_factor4(C.LINEAR_SUM, 2 * 0.25 * FN, 2 * 0.25 * FT, 2 * 0.25 * MB,
                               -2 * 0.25 * MT, FN, INF, FT, MB, MT, 0.0)
    assert s == 2.0
    assert In.damage_from_memory(In.DAMAGE_LINEAR, s, 3.0) == 0.75


# ---------------------------------------------------------------- host classes
def test_usable_in_2d():
    assert Paraboloid(1.0, 1.0, 1.0).usable_in_2d and Thresholds().usable_in_2d
    assert Unbreakable().usable_in_2d and TensionOnly(1.0).usable_in_2d
    assert not Paraboloid(1.0, 1.0, 1.0, mt_c=1.0).usable_in_2d
    assert not Elliptic(mt_c=2.0).usable_in_2d
    assert not LinearSum(1.0, 1.0, 1.0, 1.0).usable_in_2d
    assert not Beam(1e6, 1e6, 30.0).usable_in_2d
    assert repr(Paraboloid(1.0, 2.0, 3.0)) == "Paraboloid(fn_c=1.0, fc_c=inf, ft_c=2.0, m_c=3.0)"


def test_stiffness3_constants_and_binder():
    r1, r2 = np.array([1e-3, 2e-3]), np.array([2e-3, 2e-3])
    law = LinearElastic(1e6, 4e5, 0.1)
    kn, kt, kb, ktw = law.stiffness3(r1, r2)
    assert (kn == 1e6).all() and (kt == 4e5).all() and (kb == 0.1).all()
    assert (ktw == 0.1).all() and not law.ktw_given  # YADE's default: k_tw = k_r
    law = LinearElastic(1e6, 4e5, 0.1, ktw=0.05)
    assert law.ktw_given and (law.stiffness3(r1, r2)[3] == 0.05).all()
    E, nu, lam = 1e9, 0.25, 0.5
    kn, kt, kb, ktw = LinearElastic.from_binder(E, nu, lam).stiffness3(r1, r2)
    rb = lam * np.array([1e-3, 2e-3])
    L = np.array([3e-3, 4e-3])
    G = 4e8  # E / (2 (1 + 1/4))
    A, inertia = math.pi * rb**2, math.pi * rb**4 / 4.0
    # the same products in another order: 4 ulp
    np.testing.assert_allclose(kn, E * A / L, rtol=1e-15)
    np.testing.assert_allclose(kt, G * A / L, rtol=1e-15)
    np.testing.assert_allclose(kb, E * inertia / L, rtol=1e-15)
    np.testing.assert_allclose(ktw, G * 2 * inertia / L, rtol=1e-15)
    # the 2D binder without a thickness is the 2D binder of thickness 1, bitwise
    a = LinearElastic.from_binder(E, nu, lam).stiffness(r1, r2)
    b = LinearElastic.from_binder(E, nu, lam, thickness=1.0).stiffness(r1, r2)
    assert all((x == y).all() for x, y in zip(a, b, strict=True))
    with pytest.raises(BondemInputError, match=r"thickness=2\.0"):
        LinearElastic.from_binder(E, nu, lam, thickness=2.0).stiffness3(r1, r2)


@pytest.mark.parametrize("make,match", [
    (lambda: Beam(1e6, 1e6, 90.0), r"friction_angle=90\.0"),
    (lambda: Beam(1e6, 1e6, -1.0), r"friction_angle=-1\.0"),
    (lambda: Beam(-1.0, 1e6, 30.0), r"tensile_strength=-1\.0"),
    (lambda: Beam(1e6, 0.0, 30.0), r"cohesion=0\.0"),
    (lambda: Beam(1e6, 1e6, 30.0, moment_factor=2.0), r"moment_factor=2\.0"),
    (lambda: Beam(1e6, 1e6, 30.0, radius_ratio=0.0), r"radius_ratio=0\.0"),
    (lambda: LinearSum(0.0, 1.0, 1.0, 1.0), r"fr_c=0\.0"),
    (lambda: LinearSum(1.0, 1.0, 1.0, -2.0), r"tt_c=-2\.0"),
    (lambda: Paraboloid(1.0, 1.0, 1.0, mt_c=-1.0), r"mt_c=-1\.0"),
    (lambda: Thresholds(mt_c=float("nan")), r"mt_c=nan"),
    (lambda: LinearElastic(1.0, 1.0, 1.0, ktw=-1.0), r"ktw=-1\.0"),
    (lambda: BondModel(LinearElastic(1.0, 1.0, 1.0), "paraboloid"), r"LinearSum, Beam"),
])
def test_input_errors_name_the_parameter(make, match):
    with pytest.raises(BondemInputError, match=match):
        make()
