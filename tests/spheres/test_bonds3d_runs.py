"""Runs of bonded spheres (issue 33): determinism for any thread count, bitwise resume,
the hand-over to the contact law across rebuilds, re-bonding, and the moment balance with
plastic slip; the peers' bond bugs as regressions (LAMMPS #3448, #3558)."""

from __future__ import annotations

import numpy as np
import pytest
from test_bonds3d import DT, KB, KN, KT, KTW, RHO, R, compose, pair, put

import bondem
from bondem.bonds import BondModel, LinearElastic, Paraboloid, Plasticity, Thresholds
from bondem.spheres import Simulation


def block(threads=None):
    """A 6 x 6 x 6 lattice of spheres (spacing 2.04 R, jittered), bonded to the neighbours
    within 0.1 R (about 540 bonds: several groups of the pass), converging on its centre fast
    enough to break some bonds (paraboloid, dashpots, rolling and twisting contacts)."""
    rng = np.random.default_rng(7)
    g = np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = g * 2.04 * R + rng.uniform(-0.01 * R, 0.01 * R, g.shape)
    c = x.mean(0)
    v = -(x - c) * 60.0 + rng.normal(0, 0.3, x.shape)  # [1/s] × [m], [m/s]
    contact = bondem.contact.Linear(kn=1e4, friction=0.4, damping_ratio=0.1,
                                    rolling_stiffness=2e-5, rolling_friction=0.05,
                                    twisting_stiffness=1e-5, twisting_friction=0.05)
    sim = Simulation(contact, dt=DT, threads=threads)
    sim.add_particles(x, R * rng.uniform(0.98, 1.0, len(x)), density=RHO, v=v,
                      omega=rng.normal(0, 100.0, x.shape))
    law = LinearElastic(KN, KT, KB, damping_ratio=0.05, ktw=KTW)
    sim.bond_touching(BondModel(law, Paraboloid(0.3, 0.3, 2e-4, mt_c=3e-4)), gap=0.1 * R)
    return sim


def fingerprint(sim) -> bytes:
    p, b = sim.particles, sim.bonds
    br = sim.breaks
    return b"".join(a.tobytes() for a in (p.x, p.v, p.q, p.omega, p.force, p.torque, b.st,
                                          b.int, br["step"], br["bond"], br["fn"]))


def test_one_and_two_threads_give_the_same_bits_and_break_log():
    """The bonds' compute-then-reduce pass and the fixed-order books: the trajectory, the
    bond state and the break log are bitwise those of one thread."""
    runs = []
    for threads in (1, 2):
        sim = block(threads)
        assert len(sim.bonds) > 2 * 64
        sim.run(400)
        runs.append((fingerprint(sim), sim.energy()))
    assert runs[0][0] == runs[1][0]
    assert runs[0][1] == runs[1][1]
    assert len(sim.breaks["bond"]) > 0  # the test exercises breaks
    assert flags_follow_the_history(sim) == int(sim.bonds.intact.sum())


def test_a_resumed_run_continues_bitwise(tmp_path):
    """LAMMPS #3448 (the bond reference not restored on restart): run, save, load, run on
    gives the bits of the uninterrupted run, the break log included."""
    straight = block()
    straight.run(400)
    sim = block()
    sim.run(200)
    sim.save_checkpoint(tmp_path / "c.npz")
    back = Simulation.load_checkpoint(tmp_path / "c.npz")
    np.testing.assert_array_equal(back.bonds.ref, sim.bonds.ref)
    back.run(200)
    assert fingerprint(back) == fingerprint(straight)
    assert back.energy() == straight.energy()


def flags_follow_the_history(sim) -> int:
    """The list's bond flags (``_pflag``: the pair passes skip a flagged pair without
    reading its history) are exactly the rows whose history says BONDED; returns how many."""
    from bondem.spheres.bonds.table import BONDED
    from bondem.spheres.pair import H3_BOND

    rows = int(sim._start[-1])
    bonded = sim._hist[:rows, H3_BOND] == BONDED
    assert np.array_equal(sim._pflag[:rows] == 1, bonded)
    return int(bonded.sum())


def test_a_broken_bond_hands_over_to_the_contact_across_rebuilds():
    """LAMMPS #3558 (a break after the last neighbour build forgotten): a bond made with an
    overlap breaks in tension; the pair, pushed back, is a frictional contact measured from
    where the bond stood (the reference overlap), also after the list was rebuilt, and the
    bond does not come back."""
    sim = pair(Thresholds(fn_c=0.5), x2=(1.9 * R, 0.0, 0.0))  # made with 0.1 R overlap
    sim.prescribe([1], velocity=(0.5, 0.0, 0.0))  # [m/s]: 5e-8 m a step
    builds = sim.n_rebuilds
    sim.run(200)  # 1e-5 m: k_n δ = 1 N > 0.5 N
    assert not sim.bonds.intact[0] and sim.breaks["mode"][0] == "tension"
    # broken mid-run, no rebuild after the run's entry: the step's bond pass unflagged the
    # pair itself
    assert sim.n_rebuilds <= builds + 1 and flags_follow_the_history(sim) == 0
    sim.prescribe([1], velocity=(-0.5, 0.0, 0.0))
    sim.run(4000)  # back by 1e-4 m: 0.1 R past the bonding distance, several rebuilds
    assert sim.n_rebuilds > builds
    assert not sim.bonds.intact[0]
    c = sim.contacts()
    assert len(c["i"]) == 1  # the pair touches as a contact (overlap from the reference)
    # the overlap counted from the bonding distance 1.9 R (the hand-over offset 0.1 R)
    assert c["overlap"][0] == pytest.approx(1.9 * R - sim.particles.x[1, 0], rel=1e-9)
    assert sim.particles.force[1, 0] > 0.0  # pushed back by the contact


def test_a_rebonding_bond_forms_again_unstressed_when_the_particles_touch():
    """``rebond=True``: the broken bond re-forms, unstressed, when the spheres touch again."""
    sim = pair(Thresholds(fn_c=0.5), x2=(2 * R, 0.0, 0.0), rebond=True)
    sim.prescribe([1], velocity=(0.5, 0.0, 0.0))
    sim.run(200)
    assert not sim.bonds.intact[0]
    sim.prescribe([1], velocity=(-0.5, 0.0, 0.0))
    builds = sim.n_rebuilds
    sim.run(300)  # back into contact
    assert sim.bonds.intact[0]
    assert sim.n_rebuilds <= builds + 1 and flags_follow_the_history(sim) == 1  # again
    assert sim.bonds.ref[0, 0] < 2 * R  # the new reference: the distance at re-bonding


def test_plastic_slip_in_two_directions_keeps_the_moment_balance():
    """Perfectly plastic shear (thresholds), sheared along y past the yield load, then along
    z: the plastic vector and δt are no longer parallel, yet the loads have no net force
    nor net moment (the torque of the plastic vectors' frame; to round-off, 1e-12 of the
    load times the lever) and T stays at the yield load."""
    ft = 0.2
    sim = pair(Thresholds(ft_c=ft), plasticity=Plasticity())
    for x2 in ([2 * R, 2e-5, 0.0], [2 * R, 2e-5, 1e-5], [2 * R, 2e-5, 2.5e-5]):
        put(sim, x2=x2)
        sim.run(1)  # commit the flow at this state
        f, t = put(sim)
        p = sim.particles
        assert np.linalg.norm(sim.bonds.ft[0]) == pytest.approx(ft, rel=1e-9)
        np.testing.assert_allclose(f.sum(0), 0.0, atol=1e-15)
        moment = np.cross(p.x, f).sum(0) + t.sum(0)
        np.testing.assert_allclose(moment, 0.0, atol=1e-12 * ft * R)
    assert sim.energy()["dissipated_bond_plastic"] > 0.0


def test_bonds_made_with_rotated_particles_are_unstressed():
    """Particles rotated before bonding do not pre-stress the bond (the reference keeps
    q1⁰, q2⁰): loads 0 at bonding, whatever the orientations."""
    sim = pair(q1=compose([0.3, 0.1, -1.2]), q2=compose([-2.0, 0.4, 0.7]),
               x2=(2.1 * R, 0.2 * R, 0.0))
    f, t = put(sim)
    np.testing.assert_allclose(f, 0.0, atol=1e-12 * KN * R)
    np.testing.assert_allclose(t, 0.0, atol=1e-12 * KN * R * R)


def test_the_2d_bond_refuses_what_acts_in_3d_only():
    """A twist strength, LinearSum, Beam or a twisting stiffness have no meaning for disks:
    the 2D bond refuses them, naming the parameter."""
    from bondem.bonds import Beam, LinearSum
    from bondem.validation import BondemInputError

    sim = bondem.Simulation(bondem.contact.Linear(kn=1e4, friction=0.5))
    sim.add_particles([[0.0, 0.0], [2 * R, 0.0]], R, density=RHO)
    law = LinearElastic(KN, KT, KB)
    for crit, word in ((Thresholds(fn_c=1.0, mt_c=1e-3), "3D only"),
                       (LinearSum(1.0, 1.0, 1.0, 1.0), "3D only"),
                       (Beam(1e6, 1e6, 30.0), "3D only")):
        with pytest.raises(BondemInputError, match=word):
            sim.bond([[0, 1]], BondModel(law, crit))
    with pytest.raises(BondemInputError, match="ktw"):
        sim.bond([[0, 1]], BondModel(LinearElastic(KN, KT, KB, ktw=KTW), Thresholds(1.0)))


def test_bonds_enter_the_stress_and_the_coordination():
    """Love–Weber with a bond: two spheres stretched by δ carry N = k_n δ, so
    σ_xx = d N / V (tension-positive; d = 2R + δ the branch) and the other components 0;
    the bond counts as an interaction (mean coordination 2 × 1 / 2 = 1)."""
    from bondem.spheres.measure import coordination_number, stress

    sim = pair()
    delta = 2e-6
    put(sim, x2=(2 * R + delta, 0.0, 0.0))
    volume = 1e-8  # [m³]
    sig = stress(sim, volume=volume)
    expected = np.zeros((3, 3))
    expected[0, 0] = (2 * R + delta) * KN * delta / volume
    np.testing.assert_allclose(sig, expected, rtol=1e-9, atol=1e-12 * expected[0, 0])
    z = coordination_number(sim)
    assert z["bonds"] == 1 and z["mean"] == 1.0


def test_bonds_are_written_for_paraview(tmp_path):
    """``bonds_*.vtu``: one line cell per bond between the two centres, with the loads."""
    import meshio

    from bondem.spheres.vtk import write_frame

    sim = pair()
    put(sim, x2=(2 * R + 2e-6, 0.0, 0.0))
    files = write_frame(sim, tmp_path, 0)
    bonds = [f for f in files if f.name.startswith("bonds_")]
    assert len(bonds) == 1
    m = meshio.read(bonds[0])
    assert m.cells[0].data.tolist() == [[0, 1]]
    assert m.cell_data["fn"][0][0] == pytest.approx(KN * 2e-6, rel=1e-6)
    assert m.cell_data["intact"][0][0] == 1


def test_weibull_scattered_strengths_in_3d():
    """``generation.bond_packing`` (dimension-free) scatters each 3D bond's five strengths
    by one Weibull factor of mean 1: the ratios of a bond's strengths stay those of the
    model, and the factors' mean is 1 within 4 standard errors (Weibull m = 5:
    CV = 0.229, 4 × 0.229/sqrt(k))."""
    from bondem.generation import bond_packing

    sim = block()  # its packing and bond count
    n0 = len(sim.bonds)
    law = LinearElastic(KN, KT, KB, ktw=KTW)
    model = BondModel(law, Thresholds(fn_c=1.0, fc_c=2.0, ft_c=3.0, m_c=4.0, mt_c=5.0))
    sim2 = Simulation(bondem.contact.Linear(kn=1e4, friction=0.4), dt=DT)
    sim2.add_particles(sim.particles.x, sim.particles.radius, density=RHO)
    new = bond_packing(sim2, model, gap=0.1 * R, weibull_modulus=5.0,
                       rng=np.random.default_rng(1))
    assert len(new) == n0
    s = sim2.bonds.strength
    np.testing.assert_allclose(s / s[:, :1], [[1, 2, 3, 4, 5]] * len(new), rtol=1e-12)
    assert abs(s[:, 0].mean() - 1.0) < 4 * 0.229 / np.sqrt(len(new))


def test_the_default_time_step_accounts_for_the_bonds():
    """Bonds stiffer than the contacts set the stable step: for two equal spheres bonded at
    contact (lever lengths R) the two-body modes are normal k_n 2/m, shear
    k_t (2/m + 2R²/I), bending k_b 2/I and twist k_tw 2/I; dt_c = 2/ω of the stiffest
    (undamped), below the contacts' own."""
    import math

    sim = pair()
    p = sim.particles
    m, inertia = p.mass[0], p.inertia[0]
    lever = R  # lever length of a bond made at contact
    w2 = max(KN * 2 / m, KT * (2 / m + 2 * lever**2 / inertia), KB * 2 / inertia,
             KTW * 2 / inertia)
    assert sim.critical_dt() == pytest.approx(2 / math.sqrt(w2), rel=1e-12)
    soft = Simulation(bondem.contact.Linear(kn=1e4, friction=0.5))
    soft.add_particles(p.x, R, density=RHO)
    assert sim.critical_dt() < soft.critical_dt()


def test_the_books_close_through_breaks():
    """The bonded block converging and breaking (dashpots, breaks handed over to contacts):
    kinetic + elastic (bonds and contacts) + dissipated (the bonds' dashpots, the energy
    released by breaks, the contacts' books) stays at its start: measured drift 2.5e-4 to
    4.5e-4 of the initial kinetic energy over 800 steps (dt² effects of the fast, breaking
    block); bound 2e-3."""
    sim = block()
    b0 = sim.energy()["balance"]
    sim.run(800)
    e = sim.energy()
    assert len(sim.breaks["bond"]) > 20
    assert e["released_bond_breaks"] > 0 and e["dissipated_bond_damping"] > 0
    assert abs(e["balance"] - b0) < 2e-3 * b0


def test_failed_groups_are_skipped_alike_on_one_and_two_threads():
    """A group of the pass whose bonds are all broken (none re-bonds) is skipped: no loads.
    The two-thread pass keeps one load row a bond that its particles sum later, the
    one-thread pass adds the loads at once and writes no row, so a row written on two
    threads while the bonds held must not come back after they failed on one thread:
    intact for 20 steps on two threads, every bond broken (strengths cut to ~0) within 10
    steps on one, then on two again gives the bits of the same run on one thread
    throughout."""
    runs = []
    for threads in ((2, 1, 2), (1, 1, 1)):
        sim = block(threads[0])
        sim.run(20)
        assert sim.bonds.intact.all()
        sim.bonds.strength[:, :3] = 1e-9  # [N]
        sim.bonds.strength[:, 3:] = 1e-12  # [N m]
        sim.threads = threads[1]
        sim.run(10)
        assert not sim.bonds.intact.any()  # every group of the pass failed
        sim.threads = threads[2]
        sim.run(100)
        runs.append(fingerprint(sim))
    assert runs[0] == runs[1]
