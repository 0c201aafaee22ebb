"""Physical invariants over a long run: an isolated bonded system, 10^6 steps.

Two bonded clusters of 19 disks (hexagonal patches, bonds across a gap of 2 % of the radius,
tension-only bonds with strengths scattered over [0.3, 1] x 5 N, no bond damping) collide
off-centre while spinning, on top of a common drift, with no walls and no gravity. The
contact law is Luding's adhesive elasto-plastic law with friction, a dashpot and rolling
resistance, so the impact breaks bonds (about 20 at once, a few more later as the undamped
fragments vibrate), the fragments touch, slide, stick and fly apart. Every interaction is
internal, so:

* the linear momentum and the angular momentum about the centre of mass (orbital plus the
  disks' own spin I ω) are conserved up to round-off;
* the energy balance ``kinetic + elastic + dissipated - work`` (work = 0) stays at its initial
  value up to the integration error.

10^6 steps of 38 disks take ~10 s on one thread (more threads only add overhead for so few
disks; that trajectories do not depend on the thread count is tested in test_faults.py).
"""

from __future__ import annotations

import numpy as np

import bondem
from bondem import bonds

STEPS = 1_000_000
EVERY = 10_000
EPS = np.finfo(float).eps
R = 1e-3
SAFETY = 0.05  # dt = 0.05 x the critical step: ω dt ≈ 0.1 for the stiffest two-body mode


def hex_patch(rings: int, gap: float) -> np.ndarray:
    d = 2 * R + gap
    return np.array([(d * (q + 0.5 * s), d * s * np.sqrt(3) / 2)
                     for q in range(-rings, rings + 1) for s in range(-rings, rings + 1)
                     if abs(q + s) <= rings])


def colliding_clusters() -> bondem.Simulation:
    rng = np.random.default_rng(1)
    patch = hex_patch(2, 0.02 * R)
    n1 = len(patch)
    xa, xb = patch + (-5.5 * R, -1.5 * R), patch + (5.5 * R, 1.5 * R)
    x = np.vstack([xa, xb])
    omega = np.r_[np.full(n1, 10.0), np.full(n1, -5.0)]  # each cluster spins rigidly
    rel = np.vstack([xa - xa.mean(0), xb - xb.mean(0)])
    v = np.vstack([np.tile((0.1, 0.0), (n1, 1)), np.tile((-0.1, 0.0), (n1, 1))])
    v += omega[:, None] * np.column_stack([-rel[:, 1], rel[:, 0]]) + (0.01, -0.004)
    contact = bondem.contact.Luding(k1=2e5, k2=1e6, kc=2e5, friction=0.4, damping_ratio=0.05,
                                    rolling_stiffness=1e-3, rolling_friction=0.05)
    sim = bondem.Simulation(contact=contact, safety=SAFETY, threads=1)
    sim.add_particles(x=x, radius=R * rng.uniform(0.9, 1.0, len(x)), density=2500.0, v=v,
                      omega=omega)
    model = bonds.BondModel(law=bonds.LinearElastic(kn=1e6, kt=4e5, kr=0.05),
                            criterion=bonds.TensionOnly(fn_c=5.0))
    nb = len(sim.bond_touching(model, gap=0.2 * R))
    sim.bonds.strength[:, 0] *= rng.uniform(0.3, 1.0, nb)
    return sim


def invariants(sim) -> dict[str, float | np.ndarray]:
    """Momenta and the scales of their round-off (see the test)."""
    p = sim.particles
    m = p.mass
    P = (m[:, None] * p.v).sum(axis=0)
    xc = (m[:, None] * p.x).sum(axis=0) / m.sum()
    vc = P / m.sum()
    d, u = p.x - xc, p.v - vc
    L = float(np.sum(m * (d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0]) + p.inertia * p.omega))
    speed = np.hypot(*p.v.T)
    return {"P": P, "L": L, "S_P": float(np.sum(m * speed)),
            "S_L": float(np.sum(m * np.hypot(*p.x.T) * speed + p.inertia * abs(p.omega))),
            "balance": sim.energy()["balance"], "contacts": len(sim.contacts()["i"])}


def test_a_million_steps_conserve_momenta_and_keep_the_energy_balance():
    sim = colliding_clusters()
    n_bonds = len(sim.bonds)
    first = invariants(sim)
    e0 = sim.energy()
    energy_in = e0["kinetic"] + e0["elastic"]  # no work is done on an isolated system
    rec: list[tuple[int, dict]] = []
    sim.run(STEPS, callback=lambda s: rec.append((s.step, invariants(s))), every=EVERY)
    assert sim.step == STEPS and len(rec) == STEPS // EVERY

    # the run exercised bonds, their failure, and contacts
    e = sim.energy()
    broken = int((~sim.bonds.intact).sum())
    assert 10 <= broken <= n_bonds - 20, broken  # some bonds broke, most fragments hold
    assert sim.breaks["step"].max() > STEPS // 10  # failures long after the impact too
    assert e["dissipated_plastic_contacts"] > 0.1 * energy_in
    assert e["dissipated_friction"] > 0 and e["dissipated_damping"] > 0
    assert e["released_bond_breaks"] > 0 and e["dissipated_rolling"] > 0
    assert max(r["contacts"] for _, r in rec) >= 1 and rec[-1][1]["contacts"] >= 1

    # Momenta. Each step rounds every position once (x += dt v) and every velocity and spin
    # twice (the two half kicks): errors of at most eps |x|, eps |v|, eps |ω| per particle,
    # i.e. at most eps S_P of linear and ~2 eps S_L of angular momentum per step, S_P =
    # Σ m|v|, S_L = Σ (m |x| |v| + I |ω|) (|x| from the origin, where x is rounded). Forces
    # come in exact action-reaction pairs whose lever arms add up to the centre distance, so
    # nothing else changes the momenta. The roundings have random signs: they add up like a
    # random walk, ~ eps S sqrt(n) after n steps, and linearly (eps S n: 1000 x more here)
    # only if they were biased. Bound: 10 eps S_max sqrt(n). Measured: at most 0.14 (linear)
    # and 0.8 (angular) eps S_max sqrt(n), so the bound has a margin of > 10, while a bias
    # of a few % of eps S per step would break it.
    s_p = s_l = 0.0
    worst_p = worst_l = 0.0
    for n, r in rec:
        s_p, s_l = max(s_p, r["S_P"]), max(s_l, r["S_L"])
        dp = float(np.hypot(*(r["P"] - first["P"])))
        dl = abs(r["L"] - first["L"])
        worst_p = max(worst_p, dp / (EPS * s_p * np.sqrt(n)))
        worst_l = max(worst_l, dl / (EPS * s_l * np.sqrt(n)))
    print(f"momentum errors / (eps S sqrt(n)): linear {worst_p:.3f}, angular {worst_l:.3f}; "
          f"{broken} of {n_bonds} bonds broke")
    assert worst_p < 10.0 and worst_l < 10.0

    # Energy. The balance is exact but for the integration error, which is first order in
    # dt here: dashpot and hysteresis dissipation are evaluated on half-step velocities and
    # discrete overlaps. Measured on this run: 2.0 %, 1.0 % and 0.5 % of the initial energy
    # at safety 0.1, 0.05 and 0.025, nearly all of it during the impact; afterwards the
    # undamped fragments vibrate and the balance only fluctuates (velocity Verlet's bounded
    # error, ~(ω dt)²/4 of the vibration energy) plus what the late failures add: 0.25 %
    # over the last 9 x 10^5 steps. Bounds: 3 % overall, 1 % after the impact; nothing
    # grows with the number of steps.
    drift = np.array([r["balance"] - first["balance"] for _, r in rec]) / energy_in
    late = drift[len(drift) // 10:] - drift[len(drift) // 10]
    print(f"energy balance drift / initial energy: max {abs(drift).max():.2e}, after the "
          f"impact {abs(late).max():.2e}")
    assert abs(drift).max() < 0.03
    assert abs(late).max() < 0.01
