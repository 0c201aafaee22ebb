"""The bonded-pair test of the experiments (seed, section 3, Figs. 4-5): load one bond along
displacement paths, record its force-displacement curves and failure points, and compare them
with the analytic failure surface κ = 0 in the (f_n, f_t, M) space.

This is how the seed's paraboloid was fitted (tension, compression, shear and torque tests on
pairs of glued cylinders), and what a user runs to verify a criterion or to calibrate one.

Set-up of one path
------------------
Two disks bonded at exact contact: particle 2 (id 1) fixed at the origin, particle 1 (id 0)
at (d0, 0), d0 = R1 + R2 (+ ``gap`` for a bond across an interposed binder); the bond point P
is on the line of centres at a1 = R1 + gap/2 from C1 and a2 = R2 + gap/2 from C2. A path is a
direction d = (d_n, d_t, d_θ) in the space of the bond's own displacements (eqs. 4-6); the
load parameter λ grows linearly in time and the target is (δn, δt, θ) = λ d.

Prescribed motion (the lever arm)
---------------------------------
Turning particle 1 about its own centre moves its material point I1 by a1 θ along t: a
"pure rotation" that way is rotation plus shear. The driver inverts the bond kinematics
exactly instead. With particle 2 fixed, C1 = ρ (cos β, sin β) and particle 1 turned by φ:

    δn = ρ - d0,    θ = φ,    δt = a1 sin(φ - β) - a2 sin β,

so the pose that realises (δn, δt, θ) is ρ = d0 + δn, φ = θ and

    β = ψ - arcsin(δt / R_c),   ψ = atan2(A, B),   R_c = sqrt(A² + B²),
    A = a1 sin θ,   B = a1 cos θ + a2.

Pure shear is then an orbit of C1 about C2 at constant distance without spin (no second-order
stretch: δn = 0 exactly); pure rotation is particle 1 *rolling without slip* over particle 2
(C1 orbits by β ≈ a1 θ / (a1 + a2), half of θ for equal radii), which keeps I1 on I2 (δt = 0).
Particle 1 is fully kinematic: every ``every`` steps the callback of ``Simulation.run`` sets its
velocity and spin so that it lands exactly on the pose of the next record (a feedback on the
position: no drift); within a chunk it moves along the chord of its target curve, a
second-order deviation (ρ Δβ²/8 along n, |Δρ Δβ|/4 along t, Δρ and Δβ the changes of one
chunk: 1e-9 to 1e-7 of the failure load with the defaults) that the tests bound.

Both particles being kinematic, inertia plays no role: the test is exactly quasi-static at any
rate. The rate only sets the resolution: λ grows by λ*/(``steps`` + 1/2) per step, λ* the
analytic failure load of the path, so that the surface falls in the middle of step
``steps`` + 1 (no floating-point tie on κ = 0) and the first step with κ >= 0, where the bond
breaks (forces logged by ``sim.breaks``), overshoots it by half an increment: the measured
failure load exceeds the analytic one by 0.5/(``steps`` + 1/2) relative (at most one
increment, 1/``steps``, whatever the criterion). Bond dashpots (``damping_ratio`` > 0) add
c δ̇ to the recorded forces (``curves``), a share c / (k ``steps`` dt) = 2ζ / (ω dt ``steps``)
of the failure force (5ζ/``steps`` to 10ζ/``steps`` at the default time step); the criterion,
and so the failure point, uses the elastic forces only.

A path that does not fail (compression of a paraboloid, shear of a tension-only bond, a
threshold that is infinite) is driven until its force reaches ``max_load`` times the reference
strengths and reported as "no failure up to ..." (or stops at a geometric cap: displacements
of a quarter radius, a rotation of 0.5 rad).

Normalisation: the reference strengths are the criterion's thresholds (f_n^c for tension,
f_c^c for compression, f_t^c, M^c), an infinite one replaced by a finite one (f_n^c, then f_t^c,
f_c^c; M^c by that force times the lever arm min(a1, a2)). Default paths are unit vectors in
these normalised force coordinates, so their λ is the load in units of the strengths.

Conventions as ``sim.bonds`` reports them (the README's table): f_n tension-positive, f_t and
M the work conjugates of δt and θ (f_t = k_t δt, M = k_r θ): the default paths load with
positive f_t and M (the rotation path turns particle 1 counter-clockwise, θ > 0).
"""

from __future__ import annotations

import copy
import math
import time

import numpy as np

from ... import contact as _contact
from ...bonds import BondModel
from ...simulation import Simulation
from ...validation import BondemInputError, positive
from .geometry import (
    Path,
    _as_paths,
    _Geometry,
    _geometry,
    default_paths,
    normalised_load,
    ray_failure,
)
from .results import CURVE_FIELDS, EnvelopeResult, PathResult

GEOMETRIC_CAP = (0.25, 0.25, 0.5)  # |δn|, |δt| in radii (the smaller), |θ| in rad


class _StopPathError(Exception):
    """Raised by the run callback to end a path (failure or end of the drive)."""


_NAN_FAILURE = {"step": -1, "lam": math.nan, "fn": math.nan, "ft": math.nan, "M": math.nan,
                "dn": math.nan, "dt": math.nan, "theta": math.nan, "kappa": math.nan,
                "kappa_n": math.nan, "kappa_t": math.nan, "kappa_m": math.nan}


# ---------------------------------------------------------------------- the driver
def envelope(model: BondModel, radius=(1e-3, 1e-3), density: float = 2500.0, paths=None,
             steps: int = 1000, every: int | None = None, max_load: float = 10.0,
             overshoot: float = 1.5, gap: float = 0.0, contact=None,
             thickness: float = 1.0) -> EnvelopeResult:
    """Load a bonded pair along each path and record its curves and failure point.

    model: the bond model under test; radius (R1, R2) [m] (or one radius); density [kg/m³]
    (masses only set the time step: the pair is driven kinematically); paths: None (the
    default set, ``default_paths``) or a list of ``Path``, (name, (d_n, d_t, d_θ)) or bare
    directions; steps: steps to the analytic failure load of each path (the resolution of the
    failure point, 1/steps relative); every: steps between records (default steps // 100);
    max_load: paths that do not fail are driven up to this load in units of the reference
    strengths; overshoot: a failing path stops without failure at this multiple of its
    analytic failure load (a damaged bond: at least 1.2 s_f times); gap [m]: bond across an
    interposed binder; contact: the contact law after the break (default linear, the bond's
    k_n, friction 0.5, undamped); thickness [m] of the disks. A model with ``rebond=True`` is
    run without re-bonding: each path ends at its first break.
    """
    t0 = time.perf_counter()
    g = _geometry(model, radius, gap)
    density, every, max_load, overshoot = drive_arguments(density, steps, every, max_load,
                                                          overshoot)
    contact = contact or _contact.Linear(kn=g.kn, friction=0.5, damping_ratio=0.0)
    plist = default_paths(model, (g.r1, g.r2), gap) if paths is None else _as_paths(paths)
    res = EnvelopeResult(model=model, radius=(g.r1, g.r2), gap=gap, density=density,
                         dt=math.nan, steps=int(steps), every=every, max_load=max_load,
                         scales=g.scales, stiffness=(g.kn, g.kt, g.kr))
    for p in plist:
        pr, dt = _drive(model, g, p, density, int(steps), every, max_load, overshoot, contact,
                        thickness)
        res.paths.append(pr)
        res.dt = dt
    res.wall_time = time.perf_counter() - t0
    return res


def _drive(model, g: _Geometry, path: Path, density, steps, every, max_load, overshoot,
           contact, thickness):
    crit = model.criterion
    d = np.asarray(path.direction, float)
    f = g.force_of(d)
    norm = float(normalised_load(g.scales, *f))
    if not norm > 0.0:
        raise BondemInputError(f"path {path.name!r}: direction {tuple(d)} loads no stiff DOF "
                               f"(k_n, k_t, k_r = {g.kn}, {g.kt}, {g.kr})")
    d, f = d / norm, f / norm  # λ is now the load in units of the reference strengths
    lam_star = float(ray_failure(crit, *f))
    # end of the drive: past the analytic failure, or the load / geometric cap
    cap = np.array(GEOMETRIC_CAP) * np.array([min(g.r1, g.r2), min(g.r1, g.r2), 1.0])
    with np.errstate(divide="ignore"):
        lam_geom = float(np.min(np.where(d != 0, cap / np.abs(d), np.inf)))
    lam_end, stop, dlam = drive_end(model, lam_star, lam_geom, overshoot, max_load, steps)
    n_chunks = max(1, math.ceil(lam_end / (dlam * every) - 1e-9))
    n_total = n_chunks * every

    sim = Simulation(contact=contact, thickness=thickness, threads=1)
    sim.add_particles(x=[[g.d0, 0.0], [0.0, 0.0]], radius=[g.r1, g.r2], density=density)
    first_failure = copy.copy(model)  # the failure point is the first break: no re-bonding
    first_failure.rebond = False
    sim.bond([[0, 1]], first_failure)
    sim.fix([1])
    dt = sim.dt
    chunk_time = every * dt
    rows: list[tuple] = []

    def record(s):
        b, p = s.bonds, s.particles
        rows.append((s.step, s.step * dlam, b.dn[0], b.dt[0], b.theta[0], b.fn[0], b.ft[0],
                     b.moment[0] + 0.0, b.kappa[0], p.x[0, 0], p.x[0, 1], p.theta[0], 1.0))

    def aim(s):  # velocity and spin that land particle 1 on the pose of the next record
        x, y, phi = g.pose(*((s.step + every) * dlam * d))
        p = s.particles
        s.prescribe([0], velocity=((x - p.x[0, 0]) / chunk_time, (y - p.x[0, 1]) / chunk_time),
                    omega=(phi - p.theta[0]) / chunk_time)

    def callback(s):
        if not s.bonds.intact[0]:
            raise _StopPathError
        record(s)
        if s.step >= n_total:
            raise _StopPathError
        aim(s)

    sim.compute_forces()
    record(sim)
    aim(sim)
    try:
        sim.run(n_total, callback=callback, every=every)
    except _StopPathError:
        pass
    failed = not bool(sim.bonds.intact[0])
    failure, mode = dict(_NAN_FAILURE), "none"
    if failed:
        log = sim.breaks
        step = int(log["step"][0])
        b = sim.bonds  # δ of the failure step are kept in the bond state
        failure = {"step": step, "lam": step * dlam, "fn": float(log["fn"][0]),
                   "ft": float(log["ft"][0]), "M": float(log["moment"][0]) + 0.0,
                   "dn": float(b.dn[0]), "dt": float(b.dt[0]), "theta": float(b.theta[0]),
                   "kappa": float(b.kappa[0]), "kappa_n": float(log["kappa_n"][0]),
                   "kappa_t": float(log["kappa_t"][0]), "kappa_m": float(log["kappa_m"][0])}
        mode = str(log["mode"][0])
        p = sim.particles  # back from the end of the chunk to the failure step (chord)
        back = (sim.step - step) * dt
        rows.append((step, step * dlam, failure["dn"], failure["dt"], failure["theta"],
                     failure["fn"], failure["ft"], failure["M"], failure["kappa"],
                     p.x[0, 0] - back * p.v[0, 0], p.x[0, 1] - back * p.v[0, 1],
                     p.theta[0] - back * p.omega[0], 0.0))
    curves = {k: np.array(col) for k, col in zip(CURVE_FIELDS, zip(*rows, strict=True),
                                                  strict=True)}
    curves["step"] = curves["step"].astype(np.int64)
    curves["intact"] = curves["intact"].astype(bool)
    # the measured displacements against the prescribed λ d (in force units, normalised)
    lam = curves["lam"]
    meas = np.stack([curves["dn"], curves["dt"], curves["theta"]])
    err = g.force_of(meas - lam * d[:, None])
    ok = lam > 0
    dev = normalised_load(g.scales, *err)[ok] / lam[ok] if ok.any() else np.zeros(1)
    fm = np.array([failure["fn"], failure["ft"], failure["M"]])
    s_m = float(ray_failure(crit, *fm)) if failed else math.nan
    if math.isfinite(s_m):
        predicted = {"fn": s_m * fm[0], "ft": s_m * fm[1], "M": s_m * fm[2],
                     "rel_error": 1.0 / s_m - 1.0}
    else:  # intact, or a damaged bond that broke carrying (almost) nothing
        predicted = {"fn": math.nan, "ft": math.nan, "M": math.nan, "rel_error": math.nan}
    fp = lam_star * f if math.isfinite(lam_star) else np.full(3, math.nan)
    path_err = (float(normalised_load(g.scales, *(fm - fp)) / normalised_load(g.scales, *fp))
                if failed and math.isfinite(lam_star) else math.nan)
    path_predicted = {"lam": lam_star, "fn": fp[0], "ft": fp[1], "M": fp[2],
                      "rel_error": path_err}
    load = np.where(curves["intact"], normalised_load(g.scales, curves["fn"], curves["ft"],
                                                       curves["M"]), -1.0)
    top = int(np.argmax(load))
    reached = float(load[top])
    largest = {k: float(curves[k][top]) for k in ("fn", "ft", "M")}
    if failed:
        stop = "failure"
    return PathResult(
        name=path.name, direction=d, force_direction=f, failed=failed, mode=mode,
        failure=failure, predicted=predicted, path_predicted=path_predicted, curves=curves,
        path_deviation=float(np.max(dev)), reached=reached, largest=largest, stop=stop,
        steps=int(sim.step), dlam=dlam, rates=d * dlam / dt), dt


def drive_end(model, lam_star: float, lam_geom: float, overshoot: float, max_load: float,
              steps: int) -> tuple[float, str, float]:
    """Where a path's drive ends and its load increment (2D and 3D alike): past the
    analytic failure λ* by ``overshoot`` (damage: past its softening, 1.2 s_f; plasticity:
    to ``max_load``, its failure not on κ = 0), else at ``max_load``, or at the geometric
    cap ``lam_geom``, whichever comes first. Returns (λ_end, why it stops: "overshoot",
    "max_load" or "geometry", Δλ); Δλ = λ*/(``steps`` + ½) puts κ = 0 mid-step (no
    floating-point tie)."""
    if math.isfinite(lam_star):
        factor = overshoot
        if model.damage is not None:
            factor = max(factor, 1.2 * model.damage.softening_ratio)
        if model.plasticity is not None:
            factor = max_load / lam_star  # ductile: its failure is not on κ = 0
        lam_end, stop = factor * lam_star, "overshoot"
        dlam = lam_star / (steps + 0.5)
    else:
        lam_end, stop = max_load, "max_load"
        dlam = max_load / steps
    if max_load < lam_end:
        lam_end, stop = max_load, "max_load"
    if lam_geom < lam_end:
        lam_end, stop = lam_geom, "geometry"
    return lam_end, stop, dlam


def drive_arguments(density, steps, every, max_load, overshoot) -> tuple:
    """The checked (density [kg/m³], records every ``every`` steps, max_load [-],
    overshoot [-]) of an envelope run, 2D and 3D alike (``steps`` an integer >= 1; ``every``
    None: ``steps`` // 100)."""
    density = positive("density", density)
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
        raise BondemInputError(f"steps={steps!r}: must be an integer >= 1")
    every = max(1, int(steps) // 100) if every is None else int(every)
    if every < 1:
        raise BondemInputError(f"every={every!r}: must be >= 1")
    max_load = positive("max_load", max_load)
    overshoot = positive("overshoot", overshoot)
    if overshoot <= 1.0:
        raise BondemInputError(f"overshoot={overshoot!r}: must be > 1")
    return density, every, max_load, overshoot

