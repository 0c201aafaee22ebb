"""A bonded chain cantilever under a small tip load against the discrete beam's closed form."""

from __future__ import annotations

import numpy as np
import pytest

import bondem

R, N_BONDS, P = 1e-3, 10, 1e-3
KN, KT, KR = 1e4, 100.0, 0.01


def discrete_beam_tip_deflection():
    """Static tip deflection of the chain with bending through k_r and shear through k_t.

    Bond k (k = 1..N) sits at x_k = (2k - 1) R between disks k-1 and k and carries the shear
    P and the moment M_k = P (x_N - x_k), x_N = 2 N R the loaded disk's centre. Its rotation
    spring gives φ_k - φ_{k-1} = M_k / k_r; its shear spring acts on the material points
    I = C ± R (cos φ, sin φ): (w_k - R φ_k) - (w_{k-1} + R φ_{k-1}) = P / k_t.
    """
    w = phi = 0.0
    xn = 2 * N_BONDS * R
    for k in range(1, N_BONDS + 1):
        phi_new = phi + P * (xn - (2 * k - 1) * R) / KR
        w = w + R * (phi + phi_new) + P / KT
        phi = phi_new
    return w, phi


def test_cantilever_matches_discrete_beam():
    n = N_BONDS + 1
    x = np.column_stack([2 * R * np.arange(n), np.zeros(n)])
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=KN), local_damping=0.6)
    sim.add_particles(x=x, radius=R, density=2500.0)
    model = bondem.bonds.BondModel(law=bondem.bonds.LinearElastic(KN, KT, KR, 0.5),
                                   criterion=bondem.bonds.Thresholds())
    assert len(sim.bond_touching(model)) == N_BONDS
    sim.fix([0])
    sim.particles.ext_force[-1] = (0.0, P)
    sim.run(150_000)
    w_ref, phi_ref = discrete_beam_tip_deflection()
    w_shear = N_BONDS * P / KT
    assert 0.3 < w_shear / w_ref < 0.7  # both mechanisms matter in this test
    assert sim.energy()["kinetic"] < 1e-12 * P * w_ref  # static
    # small-deflection closed form: geometric non-linearity ~ φ² = 1e-4, hence 1e-3
    assert sim.particles.x[-1, 1] == pytest.approx(w_ref, rel=1e-3)
    assert sim.particles.theta[-1] == pytest.approx(phi_ref, rel=1e-3)
