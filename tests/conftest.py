"""Shared helpers for the tests."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

import bondem

# Hypothesis profiles. ``make test`` (CI) draws the same cases on every run (derandomize: a
# seed from each test's own source), so a new draw never turns an unrelated commit red;
# ``make fuzz`` (BONDEM_HYPOTHESIS_PROFILE=fuzz) draws new ones and keeps the failures it
# finds in the example database (.hypothesis/), to be replayed until fixed.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("fuzz", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("BONDEM_HYPOTHESIS_PROFILE", "ci"))


def pair_sim(model, r=1e-3, density=2500.0, gap=1e-6, v=1.0, **kw):
    """Two disks on the x axis approaching head-on at relative speed ``v`` [m/s]."""
    sim = bondem.Simulation(contact=model, **kw)
    x = np.array([[0.0, 0.0], [2 * r + gap, 0.0]])
    sim.add_particles(x=x, radius=r, density=density, v=[[0.5 * v, 0.0], [-0.5 * v, 0.0]])
    return sim


def record_collision(sim, max_steps):
    """Step until the pair separates; returns (normal force per step, overlap per step)."""
    f, ov = [], []

    def cb(s):
        p = s.particles
        d = np.hypot(*(p.x[1] - p.x[0]))
        f.append(-p.force[0, 0])
        ov.append(p.radius.sum() - d)

    sim.run(max_steps, callback=cb, every=1)
    return np.array(f), np.array(ov)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_packing(rng, n=300, box=0.05, rmin=0.8e-3, rmax=1.2e-3):
    """Non-overlapping random disks by sequential rejection (small n only)."""
    xs, rs = [], []
    while len(xs) < n:
        r = rng.uniform(rmin, rmax)
        p = rng.uniform(r, box - r, 2)
        if all(np.hypot(*(p - q)) >= r + s for q, s in zip(xs, rs, strict=True)):
            xs.append(p)
            rs.append(r)
    return np.array(xs), np.array(rs)
