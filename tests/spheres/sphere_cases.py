"""Small 3D systems shared by the tests of bondem.spheres (no initial overlaps)."""

from __future__ import annotations

import numpy as np

import bondem
from bondem.spheres import PlaneWall, Simulation

R = 1e-3  # mean radius [m]


def lattice(nx: int, ny: int, nz: int, spacing: float = 2.3 * R, jitter: float = 0.05 * R,
            seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Centres on a jittered cubic lattice and radii in [0.9, 1.0] R: no two overlap
    (spacing - 2 max radius > 2 √3 jitter)."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                 -1).reshape(-1, 3) * spacing
    x = g + rng.uniform(-jitter, jitter, g.shape) + 1.2 * R
    r = rng.uniform(0.9 * R, R, len(x))
    return x, r


def model(**kw):
    args = dict(kn=1e4, friction=0.4, damping_ratio=0.2, rolling_stiffness=2e-5,
                rolling_friction=0.05, twisting_stiffness=1e-5, twisting_friction=0.05)
    args.update(kw)
    return bondem.contact.Linear(**args)


def cloud(threads=None, n=(5, 5, 5), seed=1, **kw) -> Simulation:
    """A cloud of spheres converging on its centre with random spins, no gravity, no walls
    (frictional, rolling and twisting contacts)."""
    x, r = lattice(*n, seed=seed)
    rng = np.random.default_rng(seed + 100)
    c = x.mean(axis=0)
    v = -(x - c) * 40.0 + rng.normal(0, 0.02, x.shape)  # [1/s] × [m]: ~0.1 m/s inward
    w = rng.normal(0, 50.0, x.shape)
    sim = Simulation(model(**kw), threads=threads)
    sim.add_particles(x, r, density=2500.0, v=v, omega=w)
    return sim


def pile(threads=None, n=(6, 6, 4), seed=2, local_damping=0.0) -> Simulation:
    """Spheres settling under gravity in an open box of plane walls."""
    x, r = lattice(*n, seed=seed)
    sim = Simulation(model(), gravity=(0.0, 0.0, -9.81), threads=threads,
                     local_damping=local_damping)
    sim.add_particles(x, r, density=2500.0)
    hi = x.max(axis=0) + 1.2 * R
    for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)),
                          ((hi[0], 0, 0), (-1, 0, 0)), ((0, 0, 0), (0, 1, 0)),
                          ((0, hi[1], 0), (0, -1, 0))):
        sim.add_wall(PlaneWall(point, normal))
    return sim


def state(sim) -> np.ndarray:
    """Every float of the particles' state and the energy books, in id order."""
    p = sim.particles
    e = sim.energy()
    return np.concatenate([p.x.ravel(), p.v.ravel(), p.q.ravel(), p.omega.ravel(),
                           p.force.ravel(), p.torque.ravel(), p.radius, p.mass,
                           [e[k] for k in sorted(e)],
                           *[w.force for w in sim.walls]])
