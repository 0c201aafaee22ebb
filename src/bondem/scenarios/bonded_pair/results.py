"""The results of the bonded-pair envelope (``bonded_pair``): ``PathResult`` (one path: its
failure point, predictions and curves) and ``EnvelopeResult`` (all paths, with the table of
envelope.csv and the summary of envelope.json)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...bonds import BondModel
from ...bonds.criteria import Criterion
from ...io import json_safe
from .geometry import CRITERIA

CURVE_FIELDS = ("step", "lam", "dn", "dt", "theta", "fn", "ft", "M", "kappa", "x1", "y1",
                "phi1", "intact")


# ---------------------------------------------------------------------- results
@dataclass
class PathResult:
    """One path: its unit-load displacement ``direction`` and elastic ``force_direction``
    (tension-positive f_n, f_t, M per unit λ), whether it ``failed`` and in which ``mode``,
    the ``failure`` point (dict: step, lam, fn, ft, M, dn, dt, theta, kappa, kappa_n, kappa_t,
    kappa_m; NaN when intact), the analytic failure point ``predicted`` along the measured force
    direction (fn, ft, M, rel_error = load factor - 1), the analytic failure point of the
    prescribed path ``path_predicted`` (lam, fn, ft, M, rel_error), ``curves`` (arrays of
    CURVE_FIELDS: every record and the failure step), the largest normalised deviation of the
    measured displacements from λ d (``path_deviation``), the normalised load ``reached`` and
    the forces of the intact record of largest load (``largest``: fn, ft, M; the peak of the
    curve, i.e. the strength, of a damaged or plastic bond) and why the
    drive stopped (``stop``: "failure", "max_load", "geometry" or "overshoot"); ``steps`` run,
    the load increment ``dlam`` per step and the displacement ``rates``."""

    name: str
    direction: np.ndarray
    force_direction: np.ndarray
    failed: bool
    mode: str
    failure: dict
    predicted: dict
    path_predicted: dict
    curves: dict
    path_deviation: float
    reached: float
    largest: dict
    stop: str
    steps: int
    dlam: float
    rates: np.ndarray  # (δn, δt, θ) per second [m/s, m/s, rad/s]

    @property
    def status(self) -> str:
        if self.failed:
            return (f"failed ({self.mode}) at fn={self.failure['fn']:.6g} N, "
                    f"ft={self.failure['ft']:.6g} N, M={self.failure['M']:.6g} N m")
        g = self.largest
        return (f"no failure up to fn={g['fn']:.6g} N, ft={g['ft']:.6g} N, M={g['M']:.6g} N m "
                f"({self.reached:.4g} x the reference strengths; stop: {self.stop})")


@dataclass
class EnvelopeResult:
    """All paths of an ``envelope`` run, with the model, geometry and time step."""

    model: BondModel
    radius: tuple[float, float]
    gap: float
    density: float
    dt: float
    steps: int
    every: int
    max_load: float
    scales: tuple[float, float, float, float]
    stiffness: tuple[float, float, float]
    paths: list[PathResult] = field(default_factory=list)
    wall_time: float = 0.0

    @property
    def criterion(self) -> Criterion:
        return self.model.criterion

    def __getitem__(self, name: str) -> PathResult:
        for p in self.paths:
            if p.name == name:
                return p
        raise KeyError(name)

    def table(self) -> list[dict]:
        """One row per path (the columns of envelope.csv)."""
        rows = []
        for p in self.paths:
            f, pr, pp = p.failure, p.predicted, p.path_predicted
            rows.append({
                "path": p.name,
                "dir_dn": p.direction[0], "dir_dt": p.direction[1], "dir_theta": p.direction[2],
                "dir_fn": p.force_direction[0], "dir_ft": p.force_direction[1],
                "dir_M": p.force_direction[2],
                "failed": int(p.failed), "mode": p.mode, "step": f["step"], "lam": f["lam"],
                "fn": f["fn"], "ft": f["ft"], "M": f["M"],
                "dn": f["dn"], "dt": f["dt"], "theta": f["theta"],
                "kappa": f["kappa"], "kappa_n": f["kappa_n"], "kappa_t": f["kappa_t"],
                "kappa_m": f["kappa_m"],
                "pred_fn": pr["fn"], "pred_ft": pr["ft"], "pred_M": pr["M"],
                "rel_error": pr["rel_error"],
                "path_lam": pp["lam"], "path_pred_fn": pp["fn"], "path_pred_ft": pp["ft"],
                "path_pred_M": pp["M"], "path_rel_error": pp["rel_error"],
                "path_deviation": p.path_deviation, "reached_load": p.reached, "stop": p.stop,
                "status": p.status})
        return rows

    def summary(self) -> dict:
        """Settings and accuracy figures (JSON-safe: non-finite numbers become None)."""
        c, law = self.criterion, self.model.law
        failed = [p for p in self.paths if p.failed]

        def worst(vals):
            vals = [abs(v) for v in vals if math.isfinite(v)]
            return max(vals) if vals else None

        s = {
            "criterion": {"name": _criterion_name(c), "fn_c": c.fn_c, "fc_c": c.fc_c,
                          "ft_c": c.ft_c, "m_c": c.m_c},
            "law": {"kn": self.stiffness[0], "kt": self.stiffness[1], "kr": self.stiffness[2],
                    "damping_ratio": law.damping_ratio},
            "inelastic": ("damage" if self.model.damage else
                          "plasticity" if self.model.plasticity else "brittle"),
            "radius": list(self.radius), "gap": self.gap, "density": self.density,
            "dt": self.dt, "steps_to_failure": self.steps, "record_every": self.every,
            "max_load": self.max_load,
            "reference_strengths": dict(zip(("fn", "fc", "ft", "M"), self.scales, strict=True)),
            "resolution_rel": 1.0 / self.steps,
            "n_paths": len(self.paths), "n_failed": len(failed),
            "max_rel_error": worst(p.predicted["rel_error"] for p in failed),
            "max_path_rel_error": worst(p.path_predicted["rel_error"] for p in failed),
            "max_kappa_at_failure": worst(p.failure["kappa"] for p in failed),
            "max_path_deviation": worst(p.path_deviation for p in self.paths),
            "paths": [{"name": p.name, "failed": p.failed, "mode": p.mode,
                       "fn": p.failure["fn"], "ft": p.failure["ft"], "M": p.failure["M"],
                       "rel_error": p.predicted["rel_error"],
                       "path_rel_error": p.path_predicted["rel_error"],
                       "reached_load": p.reached, "status": p.status} for p in self.paths],
        }
        return json_safe(s)


def _criterion_name(c: Criterion) -> str:
    for name, cls in CRITERIA.items():
        if type(c) is cls or c.kind == cls.kind:
            return name
    return type(c).__name__
