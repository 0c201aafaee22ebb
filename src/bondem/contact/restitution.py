"""Closed forms and calibrations linking damping parameters to the restitution coefficient.

Non-cohesive contacts never attract: the total normal force f_e + f_d is clipped at zero, so a
collision ends when the force vanishes, *before* the overlap returns to zero (Schwager &
Pöschel 2007). The closed forms below are for that clipped model, which is the one bondem
integrates; the unclipped textbook value e = exp(-πζ/sqrt(1-ζ²)) is given for reference.
"""

from __future__ import annotations

import math

from numba import njit


def linear_clipped_collision(zeta: float) -> tuple[float, float]:
    """Restitution e and dimensionless duration ω0 t_c of a clipped linear spring-dashpot.

    With ω0 = sqrt(k/m*), γ = ζ ω0, ω = ω0 sqrt(1-ζ²) and overlap x(t) = v0/ω e^{-γt} sin ωt,
    the force k x + c x' vanishes at ω t_c = φ = π/2 - atan((2ζ² - 1) / (2ζ sqrt(1-ζ²))), and
    e = e^{-γ t_c} (γ sin φ - ω cos φ) / ω. Valid for 0 <= ζ < 1.
    """
    if not 0.0 <= zeta < 1.0:
        raise ValueError(f"damping ratio zeta={zeta!r}: the closed form needs 0 <= zeta < 1")
    if zeta == 0.0:
        return 1.0, math.pi
    s = math.sqrt(1.0 - zeta * zeta)
    phi = 0.5 * math.pi - math.atan((2.0 * zeta * zeta - 1.0) / (2.0 * zeta * s))
    e = math.exp(-zeta * phi / s) * (zeta * math.sin(phi) - s * math.cos(phi)) / s
    return e, phi / s


def linear_unclipped_restitution(zeta: float) -> float:
    """Textbook restitution of a linear spring-dashpot whose dashpot may pull."""
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))


def _bisect(fun, lo: float, hi: float, target: float, decreasing: bool = True,
            iters: int = 80) -> float:
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if (fun(mid) > target) == decreasing:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


LINEAR_ZETA_MAX = 0.999  # above it the clipped closed form loses accuracy (critical damping)
LINEAR_E_MIN = linear_clipped_collision(LINEAR_ZETA_MAX)[0]


def linear_zeta_for_restitution(e: float) -> float:
    """Damping ratio ζ giving restitution ``e`` in the clipped linear model (bisection)."""
    if not LINEAR_E_MIN <= e <= 1.0:
        raise ValueError(f"restitution={e!r}: allowed range for the linear contact is "
                         f"[{LINEAR_E_MIN:.4f}, 1]")
    if e == 1.0:
        return 0.0
    return _bisect(lambda z: linear_clipped_collision(z)[0], 0.0, LINEAR_ZETA_MAX, e)


@njit(cache=True)
def _hertz_rhs(x: float, v: float, a: float) -> float:
    xp = x if x > 0.0 else 0.0
    f = xp * math.sqrt(xp) + a * math.sqrt(math.sqrt(xp)) * v
    return -f if f > 0.0 else 0.0


@njit(cache=True)
def hertz_damped_collision(a: float, h: float = 2e-5) -> tuple[float, float]:
    """Restitution e and dimensionless duration τ_c of X'' = -(X^{3/2} + a X^{1/4} X')⁺.

    This is the Hertz collision with the dashpot c = a sqrt(m* k_H) ov^{1/4} in units where
    m* = k_H = v0 = 1 (the restitution depends on ``a`` only). RK4 with step ``h``; the
    contact ends when the clipped force vanishes while separating or the overlap is zero.
    """
    x, v, t = 0.0, 1.0, 0.0
    while True:
        k1x, k1v = v, _hertz_rhs(x, v, a)
        k2x, k2v = v + 0.5 * h * k1v, _hertz_rhs(x + 0.5 * h * k1x, v + 0.5 * h * k1v, a)
        k3x, k3v = v + 0.5 * h * k2v, _hertz_rhs(x + 0.5 * h * k2x, v + 0.5 * h * k2v, a)
        k4x, k4v = v + h * k3v, _hertz_rhs(x + h * k3x, v + h * k3v, a)
        xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        t += h
        if xn <= 0.0:
            # interpolate the crossing of x = 0 (force is zero beyond it)
            frac = x / (x - xn)
            return -(v + frac * (vn - v)), t - h + frac * h
        if vn < 0.0 and _hertz_rhs(xn, vn, a) == 0.0:
            return -vn, t
        x, v = xn, vn


HERTZ_A_MAX = 5.0


def hertz_damping_for_ratio(zeta: float) -> float:
    """Dimensionless Hertz dashpot ``a`` of a damping ratio ζ on the tangent stiffness.

    Tsuji et al. (1992): c = 2ζ sqrt(m* df_e/dov) with df_e/dov = 2E* sqrt(R* ov) = 3/2 k_H
    sqrt(ov), k_H = 4/3 E* sqrt(R*); the kernel's c = a sqrt(m* k_H) ov^{1/4} then has
    a = 2ζ sqrt(3/2) = sqrt(6) ζ. The restitution is ``hertz_damped_collision(a)[0]``.
    """
    return 2.0 * math.sqrt(1.5) * zeta


def hertz_damping_for_restitution(e: float) -> float:
    """Dimensionless Hertz dashpot ``a`` giving restitution ``e`` (bisection on the ODE)."""
    e_min = hertz_damped_collision(HERTZ_A_MAX)[0]
    if not e_min <= e <= 1.0:
        raise ValueError(f"restitution={e!r}: allowed range for the Hertz contact is "
                         f"[{e_min:.4f}, 1]")
    if e == 1.0:
        return 0.0
    return _bisect(lambda a: hertz_damped_collision(a)[0], 0.0, HERTZ_A_MAX, e, iters=50)


def hertz_collision_closed_form(m_eff: float, r_eff: float, e_star: float, v: float
                                ) -> tuple[float, float]:
    """Undamped Hertz collision: duration t_c [s] and maximum overlap [m].

    t_c = 2.868 (m*² / (R* E*² v))^{1/5},  δ_max = (15 m* v² / (16 E* sqrt(R*)))^{2/5}.
    """
    tc = 2.868 * (m_eff**2 / (r_eff * e_star**2 * v)) ** 0.2
    dmax = (15.0 * m_eff * v**2 / (16.0 * e_star * math.sqrt(r_eff))) ** 0.4
    return tc, dmax
