"""The calibration loop: free parameters -> evaluations -> a surrogate -> the next batch,
until the targets are met within their spreads or the budget is spent.

The loop is pure: it takes ``evaluate(points) -> results`` (``points``: a list of
``{key: value}``; ``results``: one ``{target name: value or (mean, sd)}`` per point, NaN
or a missing name where a run gave nothing), so an analytic stand-in runs the same loop as
the campaigns of ``bondem calibrate`` (``calibrate_cli``: each batch a campaign on Dask).

* Misfit of a point: z_j = (y_j − v_j) / s_j per target (v the value, s its measured
  spread), misfit = sqrt(mean z_j²); the targets are *met* where every |z_j| ≤ 1.
* First batch: ``initial`` scrambled Sobol (or Latin-hypercube) points of the parameter box,
  log-bounded parameters uniform in ln(value) (``scipy.stats.qmc``).
* Then, per batch: a Gaussian process per target over the unit cube (``surrogate``), and
  from a dense candidate set (Sobol points plus a cloud around the best point so far) first
  the candidate of least predicted misfit (exploitation), then those of least optimistic
  misfit sqrt(mean max(|μ_j − v_j| − κ σ_j, 0)² / s_j²) (exploration: large σ lowers it),
  ties broken by the larger uncertainty, each at least ``spacing`` (unit-cube distance)
  from the others of the batch and ``SAME`` from any point already run.
* Compatible set: the points of a dense sample (Sobol plus a cloud around the best point)
  whose surrogate-predicted targets all lie within value ± spread, and the points run that
  met the targets; its per-parameter min–max is the parameters' range.
* Micro–macro relations (``suggest_bounds``, ``power_law_fit``): a bonded packing's modulus
  scales with the bond stiffness and the coordination, E ≈ 2 Z (1 − n) k_n / (3 π t)
  (Voigt's estimate for normal springs: Z coordination, n porosity, t thickness); its
  strengths with the bond strength over d t (UCS ≈ 1.5 f_c / (d t), BTS ≈ 0.4 f_c / (d t)
  for the flagship's paraboloid bonds, d the mean diameter). They give default bounds (a
  decade either side), and the first batch's fitted exponents say how far they hold.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..validation import BondemInputError
from .surrogate import Surrogate

DIGITS = 6  # significant digits of a point's parameters (the case keys do not hang on the
# last bits of a floating-point draw)
SAME = 1e-3  # [unit cube] a candidate this close to a point already run is not run again
DESIGNS = ("sobol", "lhs")
# the micro-macro relations: Voigt's 2D modulus with Z0, n0 typical of a compacted packing
VOIGT_Z, VOIGT_N = 4.0, 0.18
STRENGTH_FACTOR = {"peak_stress_Pa": 1.5, "splitting_tensile_strength_Pa": 0.4}
STIFFNESS_KEYS = ("bond.kn", "contact.kn", "bond.binder_young")
STRENGTH_KEYS = ("bond.fn_c", "bond.ft_c", "bond.fc_c")
MODULUS_TARGET_KEYS = ("young_modulus_Pa",)


@dataclass(frozen=True)
class Parameter:
    """A free parameter: a dotted scenario key within [low, high], uniform in ln if ``log``."""

    key: str
    low: float
    high: float
    log: bool = False

    def __post_init__(self) -> None:
        ok = (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high
              and (not self.log or self.low > 0))
        if not ok:
            need = "0 < low < high" if self.log else "finite low < high"
            raise BondemInputError(f"parameters.{self.key}: bounds [{self.low!r}, "
                                   f"{self.high!r}]: expected {need}")

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, float)
        if self.log:
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def to_unit(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, float)
        if self.log:
            return (np.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (v - self.low) / (self.high - self.low)


@dataclass(frozen=True)
class Target:
    """A target: ``value`` with its measured ``spread`` (> 0, same unit); ``test`` and
    ``key`` say where a run reports it (a test and a key of its ``summary.json``, or with
    ``confining_stress``: ``c_Pa`` or ``phi_deg`` of the Mohr–Coulomb fit over the test at
    those confinements, see ``calibrate_targets``)."""

    name: str
    value: float
    spread: float
    test: str | None = None
    key: str | None = None
    confining_stress: tuple[float, ...] = ()  # [Pa] a Mohr–Coulomb target's confinements
    state: str = "peak"  # its state: "peak" or "residual"
    plane: str = "s1s3"  # its fit's plane: "s1s3" or "st" (``strength.fit``)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.value) and math.isfinite(self.spread) and self.spread > 0):
            raise BondemInputError(f"targets.{self.name}: value={self.value!r}, spread="
                                   f"{self.spread!r}: expected finite numbers, spread > 0")

    @property
    def fitted(self) -> bool:
        """A Mohr–Coulomb target: c [Pa] or φ [deg] of a fit over its confinements."""
        return bool(self.confining_stress)

    @property
    def where(self) -> str:
        """Where a run reports it, in words."""
        if not self.fitted:
            return f"{self.test}: {self.key}"
        return (f"{self.test}: {self.key} of the {self.state} Mohr–Coulomb fit ({self.plane}"
                " plane) at confining_stress = "
                + ", ".join(f"{p:.4g}" for p in self.confining_stress) + " Pa")


@dataclass
class Settings:
    """How the loop runs: ``budget`` parameter points at most (first batch included),
    ``initial`` points in the first batch (default 2 d + 2), ``batch`` per later batch,
    ``design`` of the first batch, ``seed`` of every draw, ``kappa`` the exploration weight,
    ``spacing`` the least unit-cube distance between two points of a batch, ``candidates``
    and ``dense`` the sizes of the candidate and compatible-set samples."""

    budget: int = 24
    initial: int | None = None
    batch: int = 4
    design: str = "sobol"
    seed: int = 0
    kappa: float = 2.0
    spacing: float = 0.1
    candidates: int = 4096
    dense: int = 16384
    stop_when_met: bool = True

    def check(self, d: int) -> None:
        for name in ("budget", "batch", "candidates", "dense"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise BondemInputError(f"settings.{name}={v!r}: expected an integer >= 1")
        n0 = self.first(d)
        if not isinstance(n0, int) or n0 < 2:
            raise BondemInputError(f"settings.initial={self.initial!r}: expected an integer "
                                   ">= 2")
        if self.design not in DESIGNS:
            raise BondemInputError(f"settings.design={self.design!r}: expected one of "
                                   f"{', '.join(DESIGNS)}")
        if not (self.kappa >= 0 and 0 <= self.spacing < 1):
            raise BondemInputError(f"settings.kappa={self.kappa!r} / spacing={self.spacing!r}"
                                   ": expected kappa >= 0 and 0 <= spacing < 1")

    def first(self, d: int) -> int:
        return min(self.initial if self.initial is not None else 2 * d + 2, self.budget)


@dataclass
class Result:
    """What the loop did. ``X`` (n, d) the points run (unit cube), ``values`` their
    parameters, ``mean``/``sd`` (n, m) the achieved targets (mean and scatter over seeds),
    ``misfit`` (n,), ``iteration`` (n,), ``best`` the index of least misfit, ``met``,
    ``compatible`` per parameter {low, high} (None: empty set), ``surrogate`` the last one."""

    parameters: list[Parameter]
    targets: list[Target]
    X: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    misfit: np.ndarray
    iteration: np.ndarray
    extras: list[dict] = field(default_factory=list)
    best: int = -1
    met: bool = False
    compatible: dict[str, dict | None] = field(default_factory=dict)
    compatible_fraction: float = 0.0
    surrogate: Surrogate | None = None
    batches: list[dict] = field(default_factory=list)

    @property
    def values(self) -> list[dict[str, float]]:
        return [point(self.parameters, x) for x in self.X]

    @property
    def best_values(self) -> dict[str, float]:
        return point(self.parameters, self.X[self.best])


def point(params: Sequence[Parameter], u: np.ndarray) -> dict[str, float]:
    """The parameters ``{key: value}`` of a unit-cube point."""
    return {p.key: float(f"{float(p.from_unit(u[j])):.{DIGITS}g}")
            for j, p in enumerate(params)}


def misfit(mean: np.ndarray, targets: Sequence[Target]) -> tuple[np.ndarray, np.ndarray]:
    """(misfit (n,), met (n,)) of achieved targets ``mean`` (n, m); NaN counts as unmet."""
    v = np.array([t.value for t in targets])
    s = np.array([t.spread for t in targets])
    z = (np.atleast_2d(mean) - v) / s
    bad = ~np.all(np.isfinite(z), axis=1)
    m = np.sqrt(np.mean(np.where(np.isfinite(z), z, 0.0) ** 2, axis=1))
    m[bad] = np.inf
    met = ~bad & np.all(np.abs(np.where(np.isfinite(z), z, np.inf)) <= 1.0, axis=1)
    return m, met


def unit_points(kind: str, d: int, n: int, seed: int) -> np.ndarray:
    """n scrambled points of the design ``kind`` in [0, 1)^d (``designs._unit_points``)."""
    from .designs import _unit_points

    return _unit_points(kind, d, n, seed)


def _results(raw: Sequence[dict], targets: Sequence[Target]):
    mean = np.full((len(raw), len(targets)), np.nan)
    sd = np.full_like(mean, np.nan)
    extras = []
    names = {t.name for t in targets}
    for i, r in enumerate(raw):
        for j, t in enumerate(targets):
            v = r.get(t.name)
            if isinstance(v, tuple | list):
                mean[i, j], sd[i, j] = float(v[0]), float(v[1])
            elif v is not None:
                mean[i, j] = float(v)
        extras.append({k: v for k, v in r.items() if k not in names})
    return mean, sd, extras


def _cloud(center: np.ndarray, n: int, scale: float, rng) -> np.ndarray:
    return np.clip(center + rng.normal(0.0, scale, (n, len(center))), 0.0, 1.0)


def _pick(cand: np.ndarray, mu: np.ndarray, sd: np.ndarray, X: np.ndarray,
          targets: Sequence[Target], k: int, st: Settings) -> np.ndarray:
    """The next ``k`` points among the candidates (the module's text)."""
    v = np.array([t.value for t in targets])
    s = np.array([t.spread for t in targets])
    exploit = np.sqrt(np.mean(((mu - v) / s) ** 2, axis=1))
    lcb = np.sqrt(np.mean((np.maximum(np.abs(mu - v) - st.kappa * sd, 0.0) / s) ** 2, axis=1))
    unc = np.sqrt(np.mean((sd / s) ** 2, axis=1))
    far = np.min(np.linalg.norm(cand[:, None, :] - X[None, :, :], axis=2), axis=1) > SAME
    chosen: list[int] = []
    orders = [np.argsort(exploit, kind="stable"),
              np.lexsort((-unc, np.round(lcb, 6)))]
    for n_pass, order in enumerate(orders):
        for i in order:
            if len(chosen) >= (1 if n_pass == 0 else k):
                break
            if not far[i]:
                continue
            if chosen and np.min(np.linalg.norm(cand[chosen] - cand[i], axis=1)) < st.spacing:
                continue
            chosen.append(int(i))
    return cand[chosen]


def run(params: Sequence[Parameter], targets: Sequence[Target],
        evaluate: Callable[[list[dict[str, float]]], Sequence[dict]],
        settings: Settings | None = None, echo: Callable[[str], Any] = print) -> Result:
    """Calibrate ``params`` on ``targets`` with ``evaluate`` (the module's text)."""
    st = settings or Settings()
    params, targets = list(params), list(targets)
    d = len(params)
    if d < 1 or not targets:
        raise BondemInputError("a calibration needs at least one free parameter and one "
                               "target")
    st.check(d)
    rng = np.random.default_rng(st.seed)
    X = unit_points(st.design, d, st.first(d), st.seed)
    res = Result(params, targets, np.empty((0, d)), np.empty((0, len(targets))),
                 np.empty((0, len(targets))), np.empty(0), np.empty(0, int))
    it = 0
    batch = X
    while len(batch):
        raw = list(evaluate([point(params, u) for u in batch]))
        if len(raw) != len(batch):
            raise ValueError(f"evaluate returned {len(raw)} results for {len(batch)} points")
        mean, sd, extras = _results(raw, targets)
        res.X = np.vstack([res.X, batch])
        res.mean, res.sd = np.vstack([res.mean, mean]), np.vstack([res.sd, sd])
        res.extras += extras
        res.iteration = np.concatenate([res.iteration, np.full(len(batch), it)])
        res.misfit, met = misfit(res.mean, targets)
        res.best = int(np.argmin(res.misfit))
        res.met = bool(met.any())
        if res.met:
            res.best = int(np.flatnonzero(met)[np.argmin(res.misfit[met])])
        res.batches.append({"iteration": it, "points": len(batch),
                            "best_misfit": float(res.misfit[res.best]), "met": res.met})
        echo(f"calibration: iteration {it}, {len(res.X)} points, best misfit "
             f"{res.misfit[res.best]:.3g}" + (" (targets met)" if res.met else ""))
        left = st.budget - len(res.X)
        if (res.met and st.stop_when_met) or left <= 0:
            break
        res.surrogate = _fit(res, st)
        it += 1
        cand = np.vstack([unit_points("sobol", d, st.candidates, st.seed + it),
                          _cloud(res.X[res.best], st.candidates // 4, 0.05, rng)])
        mu, sdp = res.surrogate.predict(cand)
        batch = _pick(cand, mu, sdp, res.X, targets, min(st.batch, left), st)
    res.surrogate = _fit(res, st)
    _compatible(res, st, rng)
    return res


def _fit(res: Result, st: Settings) -> Surrogate | None:
    ok = np.isfinite(res.mean).sum(axis=0)
    if ok.min() < 2:
        return None
    return Surrogate(st.seed).fit(res.X, res.mean)


def _compatible(res: Result, st: Settings, rng) -> None:
    """The compatible set's per-parameter range (the module's text)."""
    res.compatible = {p.key: None for p in res.parameters}
    if res.surrogate is None:
        return
    d = len(res.parameters)
    sample = unit_points("sobol", d, st.dense, st.seed + 7919)
    cloud = _cloud(res.X[res.best], st.dense // 2, 0.05, rng)
    mu, _ = res.surrogate.predict(np.vstack([sample, cloud]))
    v = np.array([t.value for t in res.targets])
    s = np.array([t.spread for t in res.targets])
    inside = np.all(np.abs(mu - v) <= s, axis=1)
    res.compatible_fraction = float(inside[:len(sample)].mean())
    _, met = misfit(res.mean, res.targets)
    pts = np.vstack([np.vstack([sample, cloud])[inside], res.X[met]])
    if not len(pts):
        return
    for j, p in enumerate(res.parameters):
        vals = p.from_unit(pts[:, j])
        res.compatible[p.key] = {"low": float(vals.min()), "high": float(vals.max())}


def suggest_bounds(key: str, targets: Sequence[Target], diameter: float,
                   thickness: float) -> tuple[float, float] | None:
    """Default log bounds of parameter ``key`` from the micro–macro relations and the
    targets (a decade either side of the estimate), or None where no relation applies.
    ``diameter`` [m] the mean particle diameter, ``thickness`` [m] the disks' length."""
    est = []
    for t in targets:
        if key in STIFFNESS_KEYS[:2] and t.key in MODULUS_TARGET_KEYS:
            est.append(t.value * thickness * 3 * math.pi / (2 * VOIGT_Z * (1 - VOIGT_N)))
        elif key == "bond.binder_young" and t.key in MODULUS_TARGET_KEYS:
            est.append(t.value * 3 * math.pi / (2 * VOIGT_Z * (1 - VOIGT_N)))
        elif key in STRENGTH_KEYS and t.key in STRENGTH_FACTOR:
            est.append(t.value * diameter * thickness / STRENGTH_FACTOR[t.key])
    if not est:
        return None
    centre = math.exp(float(np.mean(np.log(est))))
    return centre / 10.0, centre * 10.0


def power_law_fit(values: Sequence[dict[str, float]], mean: np.ndarray,
                  targets: Sequence[Target], extras: Sequence[dict] | None = None) -> dict:
    """ln y = a + Σ b_k ln p_k (+ c ln Z where ``extras`` give the coordination Z and it
    varies) over the points given, per target: the exponents b_k (and c), R², and what the
    relations expect (stiffness exponents summing to ~1 for a modulus, strength exponents
    summing to ~1 for a strength)."""
    keys = [k for k in values[0] if all(v[k] > 0 for v in values)]
    out = {}
    for j, t in enumerate(targets):
        y = np.asarray(mean)[:, j]
        ok = np.isfinite(y) & (y > 0)
        cols = [np.log([values[i][k] for i in range(len(values))]) for k in keys]
        names = list(keys)
        z = [e.get("coordination") for e in (extras or [])]
        if len(z) == len(values) and all(isinstance(a, float) and a > 0 for a in z):
            lz = np.log(z)
            if np.ptp(lz) > 0.02:
                cols.append(lz)
                names.append("coordination")
        if ok.sum() < len(cols) + 2:
            out[t.name] = None
            continue
        A = np.column_stack([np.ones(len(values))] + cols)[ok]
        coef, *_ = np.linalg.lstsq(A, np.log(y[ok]), rcond=None)
        fit = A @ coef
        ly = np.log(y[ok])
        ss = float(np.sum((ly - ly.mean()) ** 2))
        r2 = 1.0 - float(np.sum((ly - fit) ** 2)) / ss if ss > 0 else None
        exps = {n: float(c) for n, c in zip(names, coef[1:], strict=True)}
        group = (STIFFNESS_KEYS if t.key in MODULUS_TARGET_KEYS
                 else STRENGTH_KEYS if t.key in STRENGTH_FACTOR else ())
        mine = [n for n in exps if n in group]
        out[t.name] = {"exponents": exps, "r2": r2, "points": int(ok.sum()),
                       "expected": ("sum of the stiffness exponents ~ 1 (E ∝ Z k_n)"
                                    if t.key in MODULUS_TARGET_KEYS else
                                    "sum of the strength exponents ~ 1 (σ ∝ f_c / (d t))"
                                    if t.key in STRENGTH_FACTOR else None),
                       "sum_of_related": float(sum(exps[n] for n in mine)) if mine else None}
    return out
