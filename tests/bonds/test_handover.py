"""Bond failure hands the pair over to the contact law without a force jump (YADE's unp):
a bond made with an overlap leaves its contact measuring from where the bond stood."""

from __future__ import annotations

import numpy as np
import pytest

import bondem

R = 1e-3
OVERLAP0 = 2e-6  # the pair is bonded overlapping (as after a compaction)
SQUEEZE = 1e-6  # then compressed a further 1 µm: the bond carries k_n · 1 µm = 1 N


def sheared_pair(kn_bond=1e6):
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6, friction=0.5), safety=0.1)
    sim.add_particles(x=[[0.0, 0.0], [2 * R - OVERLAP0, 0.0]], radius=R, density=2500.0)
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=kn_bond, kt=5e5, kr=1e-3),
        criterion=bondem.bonds.Thresholds(fn_c=10.0, ft_c=0.05, m_c=1.0))
    sim.bond([[0, 1]], model)
    sim.particles.x[0, 0] += SQUEEZE
    sim.fix([1])
    sim.prescribe([0], velocity=(0.0, 1e-3), omega=0.0)  # shear at constant distance
    return sim


def normal_force_history(sim, steps):
    fn = []

    def record(s):
        p = s.particles
        n = (p.x[0] - p.x[1]) / np.hypot(*(p.x[0] - p.x[1]))
        fn.append(float(p.force[0] @ n))  # repulsive positive, on particle 1

    sim.run(steps, callback=record, every=1)
    return np.array(fn)


def test_shear_failure_under_compression_keeps_the_normal_force():
    sim = sheared_pair()
    fn = normal_force_history(sim, 400)
    assert not sim.bonds.intact[0] and sim.bonds.mode[0] == "shear"
    k = int(sim.breaks["step"][0]) - 1  # index of the first step after the break
    # the bond carried k_n SQUEEZE = 1 N; the contact (same k_n) takes it over: the only
    # change is the overlap change of one step (v dt ~ 1e-10 m → 1e-4 N at most)
    assert abs(fn[k - 1] - 1.0) < 1e-3
    assert abs(fn[k] - fn[k - 1]) < 1e-3
    # measured from R1 + R2 instead, the contact would push with k_n (OVERLAP0 + SQUEEZE)
    assert fn[k] < 1.0 + 0.5 * OVERLAP0 * 1e6
    c = sim.contacts()
    assert np.isclose(c["overlap"][0], SQUEEZE, rtol=1e-3)  # the overlap the law sees


@pytest.mark.parametrize("kn_bond", [1e6, 5e6, 2e5])
def test_handover_keeps_the_energy_balance(kn_bond):
    sim = sheared_pair(kn_bond)
    sim.compute_forces()
    b0 = sim.energy()["balance"]  # the squeeze stored ½ k_n SQUEEZE² without work
    sim.run(400)
    e = sim.energy()
    # the bond's energy less what the contact stores at the hand-over is released_bond_breaks
    # (negative when the contact is stiffer: the force jumps up): the balance holds to the
    # integrator's error, whatever the two stiffnesses (≪ the ~4e-6 J involved)
    scale = abs(e["work"]) + e["elastic"] + e["dissipated"]
    assert abs(e["balance"] - b0) < 1e-3 * scale


def test_a_gap_bond_hands_over_to_an_ordinary_contact():
    """A bond made across a gap (interposed binder) and compressed past it: the contact, which
    measures from R1 + R2, carries the part of the compression beyond the gap."""
    sim = bondem.Simulation(contact=bondem.contact.Linear(kn=1e6, friction=0.5), safety=0.1)
    gap = 4e-6
    sim.add_particles(x=[[0.0, 0.0], [2 * R + gap, 0.0]], radius=R, density=2500.0)
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=1e6, kt=5e5, kr=1e-3),
        criterion=bondem.bonds.Thresholds(fn_c=10.0, ft_c=0.05, m_c=1.0))
    sim.bond([[0, 1]], model)
    sim.particles.x[0, 0] += gap + 1e-6  # 1 µm of overlap beyond the gap
    sim.fix([1])
    sim.prescribe([0], velocity=(0.0, 1e-3), omega=0.0)
    sim.compute_forces()
    b0 = sim.energy()["balance"]
    fn = normal_force_history(sim, 400)
    k = int(sim.breaks["step"][0]) - 1
    assert abs(fn[k - 1] - 5.0) < 1e-3  # the bond: k_n (gap + 1 µm)
    assert abs(fn[k] - 1.0) < 1e-3  # the contact: k_n · 1 µm (the jump the model implies)
    e = sim.energy()
    scale = abs(e["work"]) + e["elastic"] + e["dissipated"]
    assert abs(e["balance"] - b0) < 1e-3 * scale
