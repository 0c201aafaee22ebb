"""Bonded-pair tests in tension, compression, shear and torque: failure points of every
criterion, the break log, and the hand-over to frictional contact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import KN, KR, KT, R, bonded_pair, drive

import bondem
from bondem.bonds import Elliptic, Paraboloid, TensionOnly, Thresholds

FN, FC, FT, MC = 2.0, 20.0, 1.0, 4e-4
V = 1e-3  # driving speed [m/s]: quasi-static for these stiffnesses (see below)
W = 2.0  # driving spin [rad/s]


def first_break(rec):
    k = int(np.argmax(rec[:, 8] == 0.0))
    assert rec[k, 8] == 0.0, "the bond did not break"
    return k


def step_increment(sim, k):
    # one step moves the force by k * V * dt (or k_r W dt): the resolution of a break point
    return k * V * sim.dt


@pytest.mark.parametrize("crit", [TensionOnly(FN), Thresholds(FN, FC, FT, MC),
                                  Elliptic(FN, FC, FT, MC), Paraboloid(FN, FT, MC)],
                         ids=["tension", "thresholds", "elliptic", "paraboloid"])
def test_tension_breaks_at_fn_c(crit):
    sim = bonded_pair(crit)
    rec = drive(sim, velocity=(V, 0.0), steps=int(1.5 * FN / KN / V / bonded_pair(crit).dt))
    k = first_break(rec)
    # the last intact step carries N just below fn_c; the step it breaks, just above
    assert rec[k - 1, 4] < FN <= rec[k - 1, 4] + 1.01 * step_increment(sim, KN)
    log = sim.breaks
    assert list(log["mode"]) == ["tension"]
    assert log["fn"][0] == pytest.approx(FN, abs=1.01 * step_increment(sim, KN))
    assert log["x"][0] == pytest.approx(R + 0.5 * FN / KN, rel=1e-2)  # the bond point
    assert (log["i"][0], log["j"][0]) == (0, 1)
    assert sim.bonds.counts_by_mode()["tension"] == 1
    # after the break the pair carries no tension at all
    assert rec[k:, 9].max() == 0.0


def test_tension_only_never_breaks_in_shear_or_torsion():
    sim = bonded_pair(TensionOnly(FN))
    rec = drive(sim, velocity=(0.0, V), steps=4000, every=100)
    assert rec[-1, 8] == 1.0 and abs(rec[-1, 5]) > 10 * FT  # far beyond any shear strength
    sim = bonded_pair(TensionOnly(FN))
    rec = drive(sim, omega=W, steps=4000, every=100)
    assert rec[-1, 8] == 1.0 and abs(rec[-1, 6]) > 10 * MC


@pytest.mark.parametrize("crit", [Thresholds(FN, FC, FT, MC), Elliptic(FN, FC, FT, MC),
                                  Paraboloid(FN, FT, MC)],
                         ids=["thresholds", "elliptic", "paraboloid"])
def test_torque_breaks_at_m_c(crit):
    sim = bonded_pair(crit)
    # opposite spins about fixed centres: the material points move together (δt = 0), so
    # the bond carries a pure moment k_r θ with θ = W t
    rec = drive(sim, omega=-0.5 * W, omega0=0.5 * W, steps=20000)
    k = first_break(rec)
    assert np.abs(rec[:k, 2]).max() < 1e-15  # no shear
    log = sim.breaks
    assert log["mode"][0] == "moment"
    assert abs(log["moment"][0]) == pytest.approx(MC, abs=1.01 * KR * W * sim.dt)


def test_paraboloid_pure_shear_failure_point():
    # shear the bond with the rotations held: f_t alone drives κ = (f_t/f_t^c)² - 1
    sim = bonded_pair(Paraboloid(FN, FT, MC))
    sim.prescribe([1], velocity=(0.0, V), omega=0.0)
    rec = drive(sim, velocity=(0.0, V), steps=20000)
    first_break(rec)
    log = sim.breaks
    assert log["mode"][0] == "shear"
    # within one step's force increment of the closed form f_t = f_t^c sqrt(1 - N/f_n^c),
    # N being the second-order stretch of the pair as it shears
    expected = FT * math.sqrt(1.0 - log["fn"][0] / FN)
    assert abs(log["ft"][0]) - expected == pytest.approx(0.0, abs=1.01 * KT * V * sim.dt)


def test_compression_crushes_only_with_a_finite_threshold():
    sim = bonded_pair(Thresholds(FN, FC, FT, MC))
    rec = drive(sim, velocity=(-V, 0.0), steps=int(1.5 * FC / KN / V / sim.dt))
    k = first_break(rec)
    assert sim.breaks["mode"][0] == "compression"
    assert -rec[k - 1, 4] < FC <= -rec[k - 1, 4] + 1.01 * step_increment(sim, KN)
    # the paraboloid (compression threshold infinite) never breaks in compression
    sim = bonded_pair(Paraboloid(FN, FT, MC))
    rec = drive(sim, velocity=(-V, 0.0), steps=int(1.5 * FC / KN / V / sim.dt), every=50)
    assert rec[-1, 8] == 1.0 and -rec[-1, 4] > FC


def test_compression_lowers_paraboloid_kappa():
    # tension-positive N: a compressed bond holds more shear (κ = (f_t/f_t^c)² + N/f_n^c - 1)
    sim = bonded_pair(Paraboloid(FN, FT, MC))
    sim.particles.x[1, 0] -= 0.5 * FN / KN  # N = -FN / 2
    sim.particles.x[1, 1] += 1.1 * FT / KT  # f_t = 1.1 f_t^c: beyond the shear strength
    sim.compute_forces()
    assert sim.bonds.kappa[0] == pytest.approx(1.1**2 - 0.5 - 1, abs=1e-2)
    assert sim.bonds.kappa[0] < 0  # still intact: compression raised the shear strength


def test_broken_bond_becomes_frictional_contact():
    contact = bondem.contact.Linear(kn=2 * KN, friction=0.3, damping_ratio=0.0)
    sim = bonded_pair(TensionOnly(FN), contact=contact)
    drive(sim, velocity=(V, 0.0), steps=int(1.2 * FN / KN / V / sim.dt))
    assert not sim.bonds.intact[0]
    # pulled apart: no force at all
    sim.compute_forces()
    assert np.abs(sim.particles.force).max() == 0.0
    # pushed together: the contact law's repulsion, k_n^contact × overlap
    sim.particles.x[1] = (2 * R - 1e-6, 0.0)
    sim.compute_forces()
    assert sim.particles.force[1, 0] == pytest.approx(2 * KN * 1e-6, rel=1e-9)
    # and it slides with Coulomb friction, not with the bond's shear stiffness
    # slide 3 µm, 5x the elastic tangential displacement at slip (μ f_n / k_t = 0.6 µm)
    sim.prescribe([1], velocity=(0.0, 3e-6 / (3000 * sim.dt)), omega=0.0)
    sim.fix([0])
    sim.run(3000)
    c = sim.contacts()
    assert abs(c["ft"][0]) == pytest.approx(0.3 * 2 * KN * c["overlap"][0], rel=1e-9)


def test_break_releases_the_same_step_without_force_jump():
    # a bond in shear breaks while compressed: the contact law takes over in the same step
    contact = bondem.contact.Linear(kn=KN, friction=0.3)
    sim = bonded_pair(Thresholds(ft_c=FT), contact=contact)
    sim.particles.x[1, 0] -= 1e-6  # compressed by 1 µm: bond and contact both give KN × 1 µm
    sim.prescribe([1], velocity=(0.0, V), omega=0.0)
    rec = drive(sim, velocity=(0.0, V), steps=int(1.5 * FT / KT / V / sim.dt))
    k = first_break(rec)
    # normal force continuous across the break (same normal stiffness for bond and contact)
    assert rec[k, 9] == pytest.approx(rec[k - 1, 9], rel=1e-3)


def test_rebonding_when_particles_touch_again():
    sim = bonded_pair(TensionOnly(FN), rebond=True)
    drive(sim, velocity=(V, 0.0), steps=int(1.2 * FN / KN / V / sim.dt))
    assert not sim.bonds.intact[0]
    sim.prescribe([1], velocity=(-V, 0.0))
    sim.run(int(1.5 * FN / KN / V / sim.dt))  # back past contact
    assert sim.bonds.intact[0]  # re-formed on touching, unstressed then
    assert len(sim.breaks["step"]) == 1


def test_breaks_are_logged_with_time_and_counts():
    sim = bonded_pair(TensionOnly(FN))
    drive(sim, velocity=(V, 0.0), steps=int(1.2 * FN / KN / V / sim.dt))
    log = sim.breaks
    assert log["time"][0] == pytest.approx(log["step"][0] * sim.dt, rel=1e-12)
    assert sim.bonds.broken_fraction == 1.0
    assert math.isfinite(log["kappa_n"][0])


def test_strength_lowered_between_runs_takes_effect_at_once():
    # the bond pass reads a copy of the parameters made at each run entry: a strength set
    # between two runs must act on the very next step (here: the bond carries 0.5 fn_c, the
    # new threshold is a quarter of that, so it breaks on the first step)
    sim = bonded_pair(Thresholds(FN, FC, FT, MC))
    steps = int(0.5 * FN / KN / V / sim.dt)
    rec = drive(sim, velocity=(V, 0.0), steps=steps)
    # both particles are prescribed: the bond force is k_n × the imposed opening, exactly
    # up to round-off (1e-9 leaves room for the ~1e-11 of the accumulated positions)
    carried = KN * V * sim.dt * steps
    assert rec[-1, 8] == 1.0 and rec[-1, 4] == pytest.approx(carried, rel=1e-9)
    sim.bonds.strength[0, 0] = 0.125 * FN
    sim.run(1)
    assert not sim.bonds.intact[0]
    # it breaks on that step, carrying the opening of one step more
    assert sim.breaks["fn"][0] == pytest.approx(KN * V * sim.dt * (steps + 1), rel=1e-9)


def test_compute_forces_is_a_probe_unless_failure_is_asked():
    sim = bonded_pair(TensionOnly(FN))
    sim.run(3)
    sim.particles.x[1, 0] += 1.5 * FN / KN  # an imposed opening beyond the strength
    sim.compute_forces()
    # the probe reports the state beyond the surface (κ = N/f_n^c - 1 = 0.5) and keeps it
    assert sim.bonds.intact[0] and sim.bonds.kappa[0] == pytest.approx(0.5, rel=1e-9)
    assert len(sim.breaks["step"]) == 0
    assert sim.particles.force[1, 0] == pytest.approx(-1.5 * FN, rel=1e-9)
    sim.compute_forces(failure=True)
    log = sim.breaks
    assert not sim.bonds.intact[0] and list(log["mode"]) == ["tension"]
    assert log["step"][0] == sim.step == 3 and log["time"][0] == sim.time
    assert log["fn"][0] == pytest.approx(1.5 * FN, rel=1e-9)
    assert np.abs(sim.particles.force).max() == 0.0  # handed over at once: apart, no force
    sim.run(10)
    assert len(sim.breaks["step"]) == 1
    with pytest.raises(bondem.BondemInputError, match="failure="):
        sim.compute_forces(failure="yes")
