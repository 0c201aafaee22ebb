"""Particle materials. Contact models mix them once into per-pair coefficient tables."""

from __future__ import annotations

from dataclasses import dataclass

from .validation import BondemInputError, in_range, positive, real


@dataclass(frozen=True)
class Material:
    """A particle (or wall) material, SI units.

    density [kg/m³]; young E [Pa] and poisson ν [-] (Hertz contacts); friction μ [-] and
    restitution e [-], used by a contact model that does not set them itself. Pair values are
    mixed as YADE does: μ = min(μ1, μ2); e = min(e1, e2) (the more dissipative).

    Parameters
    ----------
    density : float, optional
        Density [kg/m³], > 0; default 2500.
    young : float, optional
        Young's modulus E [Pa], > 0 (Hertz contacts).
    poisson : float, optional
        Poisson's ratio ν [-], in (-1, 0.5) (Hertz contacts).
    friction : float, optional
        Coulomb friction coefficient μ [-], >= 0.
    restitution : float, optional
        Normal restitution e [-], in [0, 1].
    name : str, optional
        A label, used in messages.
    """

    density: float = 2500.0
    young: float | None = None
    poisson: float | None = None
    friction: float | None = None
    restitution: float | None = None
    name: str = ""

    def __post_init__(self):
        positive("Material.density", self.density)
        if self.young is not None:
            positive("Material.young", self.young)
        if self.poisson is not None:
            nu = real("Material.poisson", self.poisson)
            if not -1.0 < nu < 0.5:
                raise BondemInputError(f"Material.poisson={self.poisson!r}: must be in (-1, 0.5)")
        if self.friction is not None:
            positive("Material.friction", self.friction, allow_zero=True)
        if self.restitution is not None:
            in_range("Material.restitution", self.restitution, 0.0, 1.0)
        if not isinstance(self.name, str):
            raise BondemInputError(f"Material.name={self.name!r}: expected a string")
