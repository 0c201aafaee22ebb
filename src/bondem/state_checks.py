"""Validation of a simulation's state before a run: what the kernels cannot handle is
refused with a message naming the array, the index, the value and what is allowed.

``Simulation`` inherits ``StateChecks`` (a mixin, as ``RunContext``); the run entry calls
``_validate_state`` unless nothing changed since the last run left.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .materials import Material
from .neighbors import pairs_within
from .validation import (
    COINCIDENT_TOLERANCE,
    BondemInputError,
    check_coordinates,
    finite_array,
    positive_per_particle,
)


class StateChecks:
    """Mixin of ``Simulation``: checks of particles, bonds and geometry before a run.

    It has no public method: ``Simulation.run``, ``compute_forces`` and ``bond`` call
    ``_validate_state``, which raises ``bondem.validation.BondemInputError`` naming the
    array, the index, the value and what is allowed: non-finite state, radii, masses or
    inertias not > 0 [m], [kg], [kg m²], a material index out of range, bond strengths not
    > 0 [N], [N m], coordinates beyond ±1e9 smallest radii [m], coincident centres, or a
    centre on or behind a wall.
    """

    def _validate_state(self, particles: bool = True) -> None:
        """Refuse bad state with a clear message. ``particles`` False: the particle arrays
        are as the last run left them (validated at its start, then advanced by the engine,
        which stops on a blow-up), so only the bonds' writable strengths are checked."""
        if particles:
            self._validate_particles()
        self._validate_bonds()
        if self._cellv.shape[0]:
            self._validate_periodic()

    def _validate_particles(self) -> None:
        p = self.particles
        n = p.n
        for name in ("x", "v", "ext_force"):
            setattr(p, name, finite_array(f"particles.{name}", getattr(p, name), (2,), n))
        for name in ("theta", "omega", "ext_torque"):
            setattr(p, name, finite_array(f"particles.{name}", getattr(p, name), (), n))
        check_masses(self)
        if n:
            self._validate_geometry()

    def _validate_bonds(self) -> None:
        if len(self.bonds):  # ``strength`` is writable per bond
            st = self.bonds.strength
            bad = ~(st > 0.0)  # NaN compares false; inf: never reached
            if bad.any():
                b, c = (int(v) for v in np.argwhere(bad)[0])
                name = ("fn_c", "fc_c", "ft_c", "m_c")[c]
                raise BondemInputError(
                    f"bonds.strength[{b}, {c}]={float(st[b, c])!r}: bond strengths ({name} "
                    "of bond " f"{b}) must be > 0 (inf: never reached)")

    def _validate_geometry(self) -> None:
        """Refuse what the kernels cannot handle: coordinates too large for float64 to
        resolve the radii, coincident centres (no contact normal) and centres on or behind a
        wall (the wall would push them through with a force of the order of k_n × distance).
        A large but finite overlap is left to the contact law (the disks are pushed apart;
        a run that blows up stops with FloatingPointError)."""
        p = self.particles
        rmin = float(p.radius.min())
        check_coordinates("particles.x", p.x, rmin)
        if self._skin_user is not None and self._skin_user < 1e-12 * rmin:
            raise BondemInputError(f"skin={self._skin_user!r}: must be >= 1e-12 × the smallest "
                                   f"radius ({1e-12 * rmin:.6g} m)")
        check_walls(self)
        if p.n > 1:
            pairs = pairs_within(p.x, p.radius, 0.0)
            if len(pairs):
                i, j = pairs[:, 0], pairs[:, 1]
                d = np.hypot(p.x[i, 0] - p.x[j, 0], p.x[i, 1] - p.x[j, 1])
                close = d <= COINCIDENT_TOLERANCE * np.minimum(p.radius[i], p.radius[j])
                if close.any():
                    k = int(np.argmax(close))
                    a, b = sorted((int(i[k]), int(j[k])))
                    raise BondemInputError(
                        f"particles.x: particles {a} and {b} have coincident centres "
                        f"({p.x[a].tolist()} and {p.x[b].tolist()}, distance {float(d[k])!r} m "
                        f"<= {COINCIDENT_TOLERANCE:g} × the smaller radius): a contact has no "
                        "normal; remove the duplicate or move it")


def check_masses(sim) -> None:
    """Refuse radii, masses or inertias that are not finite and > 0 [m], [kg], [kg m²], and
    material indices out of the range of ``sim.materials`` (2D and 3D alike)."""
    p = sim.particles
    for name in ("radius", "mass", "inertia"):
        a = finite_array(f"particles.{name}", getattr(p, name), (), p.n)
        if (a <= 0).any():
            k = int(np.argmax(a <= 0))
            raise BondemInputError(f"particles.{name}[{k}]={float(a[k])!r}: must be > 0")
        setattr(p, name, a)
    if p.n and (p.material.min() < 0 or p.material.max() >= len(sim.materials)):
        raise BondemInputError("particles.material: index out of range of sim.materials")


def check_walls(sim) -> None:
    """Refuse a particle centre on or behind a wall, or inside a rigid body (2D and 3D
    alike: ``wall.distance(x, radius)``, the centres' signed distance [m] to its surface)."""
    p = sim.particles
    for w, wall in enumerate(sim.walls):
        dist = wall.distance(p.x, p.radius)
        behind = ~(dist > 0.0)
        if behind.any():
            k = int(np.argmax(behind))
            raise BondemInputError(
                f"particles.x[{k}]={p.x[k].tolist()}: the centre of particle {k} is on or "
                f"behind wall {w} ({wall!r}; signed distance {float(dist[k]):.6g} m to "
                "its surface); a wall pushes the particles on the side its normal points "
                "to, a rigid body outwards: move the particle or the wall, or flip the "
                "normal")


def particle_inputs(x, radius, density, mass, material, dim: int, radius_before: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The checked arguments of ``add_particles`` (2D and 3D alike).

    Parameters
    ----------
    x : (n, dim) array_like of float
        Centres [m].
    radius : float or (n,) array_like of float
        Radii [m], > 0.
    density : float or (n,) array_like of float or None
        Densities [kg/m³], > 0.
    mass : float or (n,) array_like of float or None
        Masses [kg], > 0 (not with ``density``).
    material : Material or None
        The particles' material (its density when neither ``density`` nor ``mass``).
    dim : int
        The dimension [-], 2 or 3.
    radius_before : (m,) ndarray of float
        The radii of the particles already there [m] (the coordinate limit counts them).

    Returns
    -------
    x : (n, dim) ndarray of float
        [m]
    r : (n,) ndarray of float
        [m]
    rho : (n,) ndarray of float or None
        Densities [kg/m³], None when the masses are given.
    m_given : (n,) ndarray of float or None
        Masses [kg], or None.

    Raises
    ------
    BondemInputError
        A non-finite or out-of-range value, both ``density`` and ``mass``, or none of the
        three sources of mass.
    """
    x = finite_array("x", x, (dim,))
    n = x.shape[0]
    if n == 0:
        raise BondemInputError(f"x: no particles given (shape (0, {dim}))")
    r = finite_array("radius", radius, (), n)
    if (r <= 0).any():
        k = int(np.argmax(r <= 0))
        raise BondemInputError(f"radius[{k}]={float(r[k])!r}: radii must be > 0")
    if density is not None and mass is not None:
        raise BondemInputError("add_particles: give density= or mass=, not both "
                               "(material= may go with either: its contact properties)")
    if material is None and density is None and mass is None:
        raise BondemInputError("add_particles: give density=, mass= or material=")
    if material is not None and not isinstance(material, Material):
        raise BondemInputError(f"material={material!r}: expected bondem.Material")
    rho = None if density is None else positive_per_particle("density", density, n)
    m_given = None if mass is None else positive_per_particle("mass", mass, n)
    rmin = min(float(r.min()), float(radius_before.min()) if radius_before.shape[0]
               else math.inf)
    check_coordinates("x", x, rmin)
    if m_given is None and rho is None:
        rho = np.full(n, float(material.density))
    return x, r, rho, m_given


def label_material(density, rho: np.ndarray | None, mass: np.ndarray,
                   volume: Callable[[], np.ndarray]) -> Material:
    """The material of particles added without one: only its density set, a label (2D and
    3D alike).

    Parameters
    ----------
    density : float or array_like or None
        The ``density`` given to ``add_particles``.
    rho : (n,) ndarray of float or None
        The checked densities [kg/m³].
    mass : (n,) ndarray of float
        The particles' masses [kg].
    volume : callable
        Returns the particles' volumes [m³] (called only when needed).

    Returns
    -------
    Material
        ``density`` itself when a scalar, else the mean of the particles' densities
        m/volume [kg/m³] (the default density if that is not a finite number > 0).
    """
    if rho is not None and np.ndim(density) == 0:
        label = float(rho[0])  # the material a scalar density always made
    else:
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):
            label = float(np.mean(mass / volume()))
    return Material(density=label if math.isfinite(label) and label > 0
                    else Material.density)


def disk_masses(r, thickness, rho, m_given) -> tuple[np.ndarray, np.ndarray]:
    """Masses and moments of inertia of uniform disks (cylinders of thickness t).

    Parameters
    ----------
    r : (n,) ndarray of float
        Radii R [m].
    thickness : float
        Thickness t of the disks [m].
    rho : (n,) ndarray of float or None
        Densities ρ [kg/m³] (m = ρ π R² t); unused when ``m_given`` is given.
    m_given : (n,) ndarray of float or None
        Masses [kg], or None to take them from ``rho``.

    Returns
    -------
    mass : (n,) ndarray of float
        Masses m [kg].
    inertia : (n,) ndarray of float
        Moments of inertia I = m R²/2 [kg m²].

    Raises
    ------
    BondemInputError
        A mass or inertia that is not a finite number > 0 in float64.
    """
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        mass = m_given if m_given is not None else rho * math.pi * r**2 * thickness
        inertia = 0.5 * mass * r**2
    bad = ~(np.isfinite(mass) & (mass > 0) & np.isfinite(inertia) & (inertia > 0))
    if bad.any():
        k = int(np.argmax(bad))
        if m_given is not None:
            raise BondemInputError(
                f"mass[{k}]={float(mass[k])!r}: with radius[{k}]={float(r[k])!r} m the "
                f"inertia mR²/2 = {float(inertia[k])!r} kg m² is not a finite number > 0 "
                "in float64 (SI units: kg, metres)")
        raise BondemInputError(
            f"radius[{k}]={float(r[k])!r}: with density {float(rho[k])!r} kg/m³ and "
            f"thickness {thickness!r} m the mass ρπR²t = {float(mass[k])!r} kg or "
            f"the inertia mR²/2 = {float(inertia[k])!r} kg m² is not a finite number > 0 "
            "in float64 (SI units: metres, kg/m³)")
    return mass, inertia
