"""Health checks of 3D runs name the step, the particles and the likely cause."""

from __future__ import annotations

import numpy as np
import pytest
from sphere_cases import pile

from bondem.health import BlowUpError
from bondem.spheres import health


def test_sound_pile_passes_and_symptoms_are_named():
    sim = pile()
    sim.run(600)
    health.check(sim)
    ref = sim.energy()
    sim.particles.v[3, 1] = np.nan
    with pytest.raises(BlowUpError, match=r"NaN or Inf in the state of particles \[3\]") as e:
        health.check(sim)
    assert "critical step" in str(e.value) and e.value.particles == [3]
    sim.particles.v[3, 1] = 0.0
    sim.particles.v[:, 2] += 1.0  # kinetic energy from nowhere (x50 gravity's work)
    with pytest.raises(BlowUpError, match="grew without a source"):
        health.check(sim, reference=ref)
    err = health.diagnose(sim, FloatingPointError("step 7: boom"))
    assert str(err).startswith("step 7: boom; particles involved")


def test_overlaps_beyond_the_limit():
    sim = pile(n=(2, 2, 1))
    sim.particles.x[1] = sim.particles.x[0] + [0.8 * sim.particles.radius[0], 0, 0]
    sim.compute_forces()
    with pytest.raises(BlowUpError, match=r"overlap of particles \[0, 1\]"):
        health.check(sim)
    sim = pile(n=(2, 2, 1))
    sim.particles.x[2, 2] = 0.3 * sim.particles.radius[2]
    sim.compute_forces()
    with pytest.raises(BlowUpError, match="particle 2 overlaps wall 0"):
        health.check(sim)
