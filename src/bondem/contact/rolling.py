"""Rolling-resistance role: a rotational spring with a Coulomb-type limit (PFC/YADE style).

M_r* = M_r - k_r (ω_i - ω_j) dt, capped at μ_r R* f_n. The moment acts +M_r on the first
particle of the pair and -M_r on the second, so it changes sign when the pair is swapped.
It uses the same incremental update as the tangential spring.
"""

from __future__ import annotations

from .tangential import coulomb_spring as rolling_spring

__all__ = ["rolling_spring"]
