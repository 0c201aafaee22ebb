"""A stored digest of a short bonded run: refactors of the engine, the run bookkeeping or
the bond pass must leave every trajectory bitwise as it was.

The digest was recorded after the bond loads became the work conjugates of (δn, δt, θ)
(issue 13). A change that alters the physics on purpose records a new value here and says
so in the CHANGELOG; a refactor never does.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from bondem.bonds import layout as BL
from bondem.state import digest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bonds"))
from test_sample import glued_sample  # noqa: E402

# recorded at commit d2dbcf9 (+ this test); the energy terms changed on purpose when slip
# and the walls' work (issue 20), then the contact dashpots, then the bond dashpots (issue
# 28, which also added the last dashpot loads to the bond state) were booked with the
# trapezoid: the trajectory itself (positions, velocities, forces, the bond state's first
# 16 columns) digests to 0x8A2DD87E4F2D970D before and after all three, with the serial
# bond pass and the parallel one
EXPECTED = 0x3819F09AC8B89DBD


def trajectory_digest(threads: int = 1) -> int:
    sim = glued_sample(threads)  # 384 disks, paraboloid bonds across a binder gap, two platens
    k = len(sim.bonds) // 4  # a quarter of the bonds damaging, a quarter plastic
    b = sim.bonds
    b.int[:k, BL.I_INELASTIC] = 1  # linear damage
    b.par[:k, BL.P_SOFT] = 2.0
    b.int[k:2 * k, BL.I_INELASTIC] = 3  # plasticity
    b.par[k:2 * k, BL.P_HARD] = 0.5
    b.par[k:2 * k, BL.P_PULT] = 3.0
    b.int[2 * k:3 * k, BL.I_REBOND] = 1
    sim.particles.omega[:] = np.linspace(-5.0, 5.0, sim.particles.n)
    sim.run(2500)
    sim.run(1500)  # two calls: the run entry and its caches are part of the path
    p = sim.particles
    return digest([p.x, p.v, p.theta, p.omega, p.force, p.torque, b.int.astype(np.int64), b.ref,
                   b.state,
                   np.array(list(sim.energy().values()))])


def test_short_bonded_run_is_bitwise_what_it_was():
    assert trajectory_digest() == EXPECTED
