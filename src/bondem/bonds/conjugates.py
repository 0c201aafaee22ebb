"""Bond loads as the exact work conjugates of the bond's displacements (eqs. 4-6).

With q = (C1, C2, θ1, θ2), n = C2C1/|C2C1| = (C1 - C2)/d, t = n rotated by +90°, and the
material points I1 = C1 + r1, I2 = C2 + r2 (r = R(θ) b, b fixed in the body frames):

    δn = d - d0,   δt = (I2 - I1)·t = (r2 - r1)·t,   θ = (θ1 - θ1⁰) - (θ2 - θ2⁰).

Their gradients are ∂δn/∂C1 = n, ∂δt/∂C1 = -g t with g = (r2 - r1)·n / d (= 1 + s/d,
s = (I2 - I1)·n), ∂δt/∂θ1 = -r1·n, ∂δt/∂θ2 = r2·n, ∂θ/∂θ1 = 1, ∂θ/∂θ2 = -1, and the
C2 gradients are minus the C1 ones. The bond's loads (N, T, M) are tension-positive
conjugates: N = ∂U/∂δn, T = ∂U/∂δt, M = ∂U/∂θ for an elastic energy U, so the generalised
forces on the particles are Q = -(N ∂δn/∂q + T ∂δt/∂q + M ∂θ/∂q). Then the work the bond
does on the particles is exactly -∫ N dδn + T dδt + M dθ whatever the rotations (an elastic
bond does no work over a closed path), and since δn, δt, θ are invariant under rigid motions
the loads carry no net force nor net moment: momentum and angular momentum are conserved.
f_n gives no torque; the torques come from T through the lever arms r·n and from M.

The rates used by the dashpots are the exact time derivatives δ̇ = (∂δ/∂q)·q̇, zero under
any rigid motion (a stretched bond spinning rigidly is not damped).
"""

from __future__ import annotations

from numba import njit

from ..kernel_cache import keyed


@keyed
@njit(cache=True, inline="always")
def lever_factor(nx, ny, d, r1x, r1y, r2x, r2y):
    """g = (r2 - r1)·n / d [-]: -∂δt/∂C1 = g t (1 for a bond in its reference state)."""
    return ((r2x - r1x) * nx + (r2y - r1y) * ny) / d


@keyed
@njit(cache=True, inline="always")
def conjugate_loads(N, T, M, nx, ny, g, r1x, r1y, r2x, r2y):
    """Loads of a bond carrying (N [N], T [N], M [N m]): (fx, fy) on particle 1 (minus that
    on particle 2), torque on particle 1, torque on particle 2 [N m]."""
    tg = T * g
    fx = -N * nx - tg * ny  # -N n + T g t, t = (-ny, nx)
    fy = -N * ny + tg * nx
    tau1 = T * (r1x * nx + r1y * ny) - M
    tau2 = M - T * (r2x * nx + r2y * ny)
    return fx, fy, tau1, tau2


@keyed
@njit(cache=True, inline="always")
def conjugate_rates(v1x, v1y, w1, v2x, v2y, w2, nx, ny, g, r1x, r1y, r2x, r2y):
    """Exact rates (δ̇n [m/s], δ̇t [m/s], θ̇ [rad/s]) of a bond from the particles' velocities."""
    dvx = v1x - v2x
    dvy = v1y - v2y
    dn_dot = dvx * nx + dvy * ny
    dt_dot = g * (dvx * ny - dvy * nx) + (r2x * nx + r2y * ny) * w2 - (r1x * nx + r1y * ny) * w1
    return dn_dot, dt_dot, w1 - w2
