"""Bonded-pair set-ups shared by the bond tests."""

from __future__ import annotations

import math

import numpy as np

import bondem

R = 1e-3
RHO = 2500.0
KN, KT, KR = 1e6, 5e5, 0.2
M = RHO * math.pi * R**2


def bonded_pair(criterion, damage=None, plasticity=None, rebond=False, contact=None,
                kn=KN, kt=KT, kr=KR, zeta=0.0, x2=(2 * R, 0.0), theta=(0.0, 0.0), **kw):
    """Two disks of radius R bonded at contact; particle 0 at the origin."""
    contact = contact or bondem.contact.Linear(kn=KN, friction=0.3, damping_ratio=0.3)
    sim = bondem.Simulation(contact=contact, **kw)
    sim.add_particles(x=[[0.0, 0.0], list(x2)], radius=R, density=RHO, theta=list(theta))
    model = bondem.bonds.BondModel(
        law=bondem.bonds.LinearElastic(kn=kn, kt=kt, kr=kr, damping_ratio=zeta),
        criterion=criterion, damage=damage, plasticity=plasticity, rebond=rebond)
    sim.bond([[0, 1]], model)
    return sim


def drive(sim, velocity=(0.0, 0.0), omega=0.0, steps=1000, every=1, omega0=0.0):
    """Hold particle 0 (spinning at ``omega0``), move particle 1 at a prescribed velocity /
    spin; record the bond state every ``every`` steps."""
    sim.prescribe([0], velocity=(0.0, 0.0), omega=omega0)
    sim.prescribe([1], velocity=velocity, omega=omega)
    rec = []

    def cb(s):
        b = s.bonds
        rec.append((s.step, b.dn[0], b.dt[0], b.theta[0], b.fn[0], b.ft[0], b.moment[0],
                    b.damage[0], bool(b.intact[0]), -s.particles.force[1, 0]))

    sim.run(steps, callback=cb, every=every)
    return np.array(rec, dtype=float)


def rotation(phi):
    return np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
