"""Mixed strain-rate / stress control of the periodic cell, per component (YADE's
``PeriTriaxController``): ``sim.cell.control(xx=..., yy=..., xy=...)``.

The components act on the velocity gradient L = [[L_xx, L_xy], [0, L_yy]]: xx and yy are
the stretch rates, xy the shear rate γ̇ (x velocity growing with y, the cell does not spin
as a whole). Each is a ``StrainRate`` (L component prescribed) or a ``Stress`` target of
the matching component of the cell's symmetric Love–Weber stress (static + kinetic,
tension-positive: a confining pressure p is ``Stress(-p)``).

The servo runs every ``every`` steps, at fixed step numbers (a run's chunking never moves
it: trajectories stay bitwise the same with or without outputs and checkpoints). For a
stress component c it sets

    L_c = gain (σ_target - σ_c) / (K_c  every dt),   |L_c| <= max_rate,

plus an integral term (the running sum of ``integral`` times those corrections, which
learns the rate a steady test needs, e.g. the lateral expansion of a dilating biaxial
sample), with K_c = dσ_c/dε_c the packing's affine stiffness (contacts and intact bonds, their
normal and tangential stiffness: ``affine_stiffness``). The affine estimate is an upper
bound of the real (relaxed) stiffness, so with gain < 1 each correction undershoots: the
stress approaches the target from one side instead of ringing. The cap defaults to the
strain rate at which the inertial number I = ε̇ d sqrt(ρ/|σ|) reaches ``QUASI_STATIC``:
the servo never drives the sample out of the quasi-static regime.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..bonds import layout as BL
from ..contact.normal import HERTZ
from ..contact.pair import C_KN, C_KT, H_BOND, contact_reach
from ..kernel_cache import keyed
from ..validation import BondemInputError, finite, integer, positive
from . import cell as C

QUASI_STATIC = 1e-3  # inertial number below which a granular flow is quasi-static
COMPONENTS = ("xx", "yy", "xy")
_SLOT = {"xx": C.CV_L, "yy": C.CV_L + 3, "xy": C.CV_L + 1}  # in cellv
_DIRECTION = {"xx": (0, 0), "yy": (1, 1), "xy": (0, 1)}  # (a, b): L = α e_a ⊗ e_b


class StrainRate:
    """A prescribed rate [1/s]: L_xx, L_yy, or the shear rate γ̇ = L_xy."""

    def __init__(self, rate: float):
        self.rate = finite("rate", rate)

    def __repr__(self) -> str:
        return f"StrainRate({self.rate!r})"


class Stress:
    """A target stress [Pa] of the component (tension-positive), reached by the servo.

    max_rate [1/s]: cap of the servo's strain rate (default: the quasi-static limit, see
    the module doc); gain [-] in (0, 1]: the fraction of the affine estimate of the needed
    strain applied per control interval; integral [-] in [0, 1]: the fraction of that
    correction added each interval to the integral term (the rate a steady loading needs:
    without it a proportional servo lags a ramp by rate K τ / gain)."""

    def __init__(self, target: float, max_rate: float | None = None, gain: float = 0.3,
                 integral: float = 0.1):
        self.target = finite("target", target)
        self.max_rate = None if max_rate is None else positive("max_rate", max_rate)
        self.gain = positive("gain", gain)
        if self.gain > 1.0:
            raise BondemInputError(f"gain={gain!r}: must be in (0, 1]")
        self.integral = positive("integral", integral, allow_zero=True)
        if self.integral > 1.0:
            raise BondemInputError(f"integral={integral!r}: must be in [0, 1]")
        self.rate_integral = 0.0  # the servo's integral term [1/s]

    def __repr__(self) -> str:
        return f"Stress({self.target!r}, max_rate={self.max_rate!r}, gain={self.gain!r})"


@keyed  # compiles in other files' code and constants (kernel_cache.py)
@njit(cache=True)
def affine_stiffness(x, radius, mat, start, partner, hist, pshift, img, idx, law, coef,
                     bond_l, bpar, intact, a, b):
    """Σ over touching contacts and intact bonds of the stress change [N m] per unit of the
    affine gradient α e_a ⊗ e_b (sym. part ab): each pair's relative displacement G l
    (l its branch, G = e_a ⊗ e_b) loads its normal and tangential springs, k_n (n·G l) n +
    k_t (t·G l) t, times l (the virial), component (a, b) symmetrised. ``bond_l``: the
    bonds' branch vectors x2 + h s - x1 [m]."""
    total = 0.0
    n = idx.shape[0]
    for r in range(n):
        i = idx[r]
        for k in range(start[r], start[r + 1]):
            off = hist[k, H_BOND]
            if off < 0.0:
                continue
            j = idx[partner[k]]
            lx = x[j, 0] + img[pshift[k], 0] - x[i, 0]
            ly = x[j, 1] + img[pshift[k], 1] - x[i, 1]
            d = math.sqrt(lx * lx + ly * ly)
            ov = contact_reach(radius[i], radius[j], off) - d
            if ov <= 0.0:
                continue
            c = coef[mat[i], mat[j]]
            kn, kt = c[C_KN], c[C_KT]
            if law == HERTZ:
                s = math.sqrt(radius[i] * radius[j] / (radius[i] + radius[j]) * ov)
                kn, kt = 1.5 * kn * s, kt * s
            total += _pair_term(lx, ly, d, kn, kt, a, b)
    for q in range(bond_l.shape[0]):
        if not intact[q]:
            continue
        lx, ly = bond_l[q, 0], bond_l[q, 1]
        d = math.sqrt(lx * lx + ly * ly)
        total += _pair_term(lx, ly, d, bpar[q, BL.P_KN], bpar[q, BL.P_KT], a, b)
    return total


@njit(cache=True, inline="always")
def _pair_term(lx, ly, d, kn, kt, a, b):
    nx, ny = lx / d, ly / d
    tx, ty = -ny, nx
    la = lx if b == 0 else ly  # (G l) = e_a l_b
    gx = la if a == 0 else 0.0
    gy = la if a == 1 else 0.0
    fn = kn * (nx * gx + ny * gy)
    ft = kt * (tx * gx + ty * gy)
    fx, fy = fn * nx + ft * tx, fn * ny + ft * ty
    fa, fb = (fx if a == 0 else fy), (fx if b == 0 else fy)
    return 0.5 * (fa * (lx if b == 0 else ly) + fb * (lx if a == 0 else ly))


class CellControl:
    """The cell's controller (``sim.cell.control``): a ``StrainRate`` or ``Stress`` per
    component, applied every ``every`` steps."""

    def __init__(self, every: int, **components):
        self.every = integer("every", every, 1, 10**9)
        self.components = {}
        for name in COMPONENTS:
            c = components.pop(name, None)
            if c is None:
                c = StrainRate(0.0)
            if isinstance(c, int | float) and not isinstance(c, bool):
                c = StrainRate(c)
            if not isinstance(c, StrainRate | Stress):
                raise BondemInputError(f"{name}={c!r}: expected a rate [1/s], "
                                       "bondem.StrainRate or bondem.Stress")
            self.components[name] = c
        if components:
            raise BondemInputError(f"control: unknown components {sorted(components)}; "
                                   f"expected {list(COMPONENTS)}")
        self.last_stress = None  # the symmetric stress the last update saw [Pa]

    def steps_to_next(self, step: int) -> int:
        """Steps from ``step`` to the next control instant."""
        return self.every - step % self.every

    def apply_rates(self, cellv: np.ndarray) -> None:
        """Prescribed rates into L (at ``control`` and after every update)."""
        for name, c in self.components.items():
            if isinstance(c, StrainRate):
                cellv[_SLOT[name]] = c.rate
        cellv[C.CV_L + 2] = 0.0

    def update(self, sim) -> None:
        """The servo at a control instant (module doc)."""
        cv = sim._cellv
        self.apply_rates(cv)
        stress = sim.cell.stress()["total"]
        sym = 0.5 * (stress + stress.T)
        self.last_stress = sym
        servos = {n: c for n, c in self.components.items() if isinstance(c, Stress)}
        if not servos:
            return
        p = sim.particles
        vol = sim.cell.area * sim.thickness
        tau = self.every * sim._dt_last  # the run's step (sim.dt would recompute it)
        img = sim._cell_images()
        b = sim.bonds
        ids = b.int[:, :2]  # = rows of the id-ordered arrays
        bond_l = -C.minimum_image(cv, p.x[ids[:, 0]] - p.x[ids[:, 1]])
        rho = float(np.mean(p.mass / (math.pi * p.radius**2 * sim.thickness)))
        diameter = 2.0 * float(np.mean(p.radius))
        for name, c in servos.items():
            a_, b_ = _DIRECTION[name]
            k = affine_stiffness(p.x, p.radius, p.material, sim._start, sim._partner,
                                 sim._hist, sim._pshift, img, sim._internal_pid,
                                 sim.contact.law, sim._coefficients(), bond_l, b.par,
                                 b.intact, a_, b_) / vol
            cap = c.max_rate
            if cap is None:  # quasi-static: I = ε̇ d sqrt(ρ/|σ|) <= QUASI_STATIC
                cap = QUASI_STATIC / (diameter * math.sqrt(rho / max(abs(c.target), 1.0)))
            error = c.target - sym[a_, b_]
            if k > 0.0:
                prop = c.gain * error / (k * tau)
                c.rate_integral = max(-cap, min(cap, c.rate_integral + c.integral * prop))
                rate = prop + c.rate_integral
            else:  # nothing touches yet: close in at the cap
                rate = math.copysign(cap, error)
            cv[_SLOT[name]] = max(-cap, min(cap, rate))

    def __repr__(self) -> str:
        return f"CellControl(every={self.every}, {self.components})"


def inertial_number(sim) -> float:
    """I = max|ε̇| d sqrt(ρ/p) [-] of the cell's current strain rates (d the mean diameter,
    ρ the mean density, p the mean pressure -tr σ/2 of the cell's stress); < 1e-3:
    quasi-static. inf when p <= 0 (no confinement)."""
    p = sim.particles
    lg = sim.cell.velocity_gradient
    s = sim.cell.stress()["total"]
    pressure = -0.5 * float(np.trace(s))
    rate = float(np.abs(lg).max())
    if pressure <= 0.0:
        return math.inf if rate > 0.0 else 0.0
    rho = float(np.mean(p.mass / (math.pi * p.radius**2 * sim.thickness)))
    return rate * 2.0 * float(np.mean(p.radius)) * math.sqrt(rho / pressure)

