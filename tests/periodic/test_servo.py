"""The periodic cell under stress control (issue 16 b): isotropic compaction to a pressure,
a biaxial test at a held confinement, the boundary work in the energy balance."""

from __future__ import annotations

import numpy as np
import pytest

import bondem
from bondem import Stress, generation
from bondem.contact import Linear
from bondem.validation import BondemInputError

P = 1e5  # confining pressure [Pa]
KN = 1e8  # contact stiffness [N/m]: overlaps of ~1e-3 of a radius at P


@pytest.fixture(scope="module")
def packing():
    """400 disks, R in [0.8, 1.2] mm, compacted in a periodic cell (no walls) to P."""
    rng = np.random.default_rng(5)
    r = generation.radii(400, "uniform", rng, rmin=0.8e-3, rmax=1.2e-3)
    return generation.compact_periodic(r, 1.0, Linear(kn=KN, damping_ratio=0.3), 2500.0, P,
                                       rng, friction=0.1)


def test_periodic_compaction_reaches_the_pressure(packing):
    """Both stresses within the 1 % tolerance asked; a dense, jammed packing (porosity of
    a compacted 2D polydisperse packing 0.15-0.20, coordination above 3)."""
    assert packing.info["periodic"]
    assert packing.pressure == pytest.approx(P, rel=0.01)
    assert 0.14 < packing.porosity < 0.21
    assert packing.coordination > 3.0
    assert np.all((packing.x >= 0) & (packing.x <= [packing.box[1], packing.box[3]]))


def _biaxial(packing, every=10):
    sim = bondem.Simulation(Linear(kn=KN, kt=0.5 * KN, friction=0.5, damping_ratio=0.3),
                            local_damping=0.1)
    sim.add_particles(packing.x, packing.radius, density=2500.0)
    cell = sim.set_cell([[packing.box[1], 0.0], [0.0, packing.box[3]]])
    cell.control(xx=Stress(-P), yy=-0.5, every=every)
    return sim, cell


def test_biaxial_servo_holds_the_confinement_within_one_percent(packing):
    """σ_xx held at -P (every 200 steps, after the first 1 % of axial strain, to 2.5 %)
    while the sample is compressed along y at 0.5 /s: the servo follows the lateral
    dilation (its integral term) within 1 %; the cell stays rectangular (rate 0 on xy),
    the stress symmetric (no net couple), the test quasi-static."""
    sim, cell = _biaxial(packing)
    seen = []

    def watch(s):
        st = s.cell.stress()["total"]
        seen.append((-s.cell.strain()[1, 1], st[0, 0], st[0, 1] - st[1, 0],
                     s.cell.inertial_number()))

    sim.compute_forces()
    e0 = sim.energy()
    sim.run(44_000, callback=watch, every=200)
    a = np.array(seen)
    late = a[:, 0] > 0.01
    assert a[-1, 0] > 0.025 and late.sum() > 100
    assert np.abs(a[late, 1] / -P - 1.0).max() <= 0.01
    assert np.abs(a[:, 2]).max() <= 1e-3 * P  # the couples' sum: nil but for inertia
    assert cell.h[0, 1] == 0.0 and cell.strain()[0, 0] > 0.0  # the sample dilated laterally
    assert a[:, 3].max() < 1e-3
    # energy: kinetic + elastic + dissipated - work (the cell's included) stays at its
    # start: measured 1.5e-4 of the work (friction, 82 % of it dissipated, is booked to
    # first order in dt); bounded at 1e-3
    e = sim.energy()
    assert e["work_cell"] > 0.0 and e["dissipated_friction"] > 0.5 * e["work_cell"]
    assert abs(e["balance"] - e0["balance"]) <= 1e-3 * e["work_cell"]


def test_control_input_is_checked(packing):
    sim, cell = _biaxial(packing)
    with pytest.raises(BondemInputError, match="unknown components"):
        cell.control(zz=Stress(-P))
    with pytest.raises(BondemInputError, match="gain"):
        Stress(-P, gain=2.0)
    with pytest.raises(BondemInputError, match="xy="):
        cell.control(xy="fast")
