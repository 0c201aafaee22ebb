"""The surrogate of a calibration: one Gaussian process per target over the free parameters
(scikit-learn's ``GaussianProcessRegressor``).

Inputs are the parameters mapped to the unit cube (``calibrate.Parameter``: log-bounded
parameters in ln(value)). Each output is standardised (``normalize_y``) and modelled as is
or, when all its observations are > 0, in ln(value) (moduli and strengths follow power laws
of the micro-parameters, straight lines there), whichever gives the observations the higher
likelihood (the marginal likelihood with the Jacobian of the ln: a Box–Cox choice). The
kernel is a constant times an anisotropic Matérn 5/2 (one length scale per parameter, within
[0.02, 20] of the cube's side) plus a white noise, which absorbs the scatter over packing
seeds and the roughness of a simulator; its hyper-parameters maximise the marginal
likelihood, from a few restarts drawn with a fixed seed, so the same observations always
give the same surrogate.
"""

from __future__ import annotations

import warnings

import numpy as np

NOISE_BOUNDS = (1e-8, 0.5)  # white noise variance, in units of the standardised output
LENGTH_BOUNDS = (0.02, 20.0)  # length scales, in units of the unit cube's side
RESTARTS = 3  # optimiser restarts of the marginal likelihood


def _log_density(gp, t: np.ndarray, y: np.ndarray, log: bool) -> float:
    """ln p(y) of the observations under a GP fitted to t = y or ln y (standardised): its
    log marginal likelihood less the Jacobians of the standardisation and of the ln."""
    sd = float(np.std(t)) or 1.0
    value = gp.log_marginal_likelihood_value_ - len(t) * np.log(sd)
    return float(value - np.sum(np.log(y))) if log else float(value)


class Surrogate:
    """Gaussian processes ``targets -> (mean, sd)`` over points of the unit cube ``[0, 1]^d``.

    ``fit(X, Y)``: X (n, d) in the unit cube, Y (n, m) observations (NaN: missing, that
    target's GP ignores the point). ``predict(X)`` -> (mean, sd), each (k, m), in the units
    of Y (the sd of a log-modelled output is its delta-method value, mean × sd of ln)."""

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self.models: list = []
        self.log: list[bool] = []

    def fit(self, X: np.ndarray, Y: np.ndarray) -> Surrogate:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        X = np.atleast_2d(np.asarray(X, float))
        Y = np.asarray(Y, float).reshape(len(X), -1)
        d = X.shape[1]
        self.models, self.log = [], []
        for j in range(Y.shape[1]):
            ok = np.isfinite(Y[:, j])
            if ok.sum() < 2:
                raise ValueError(f"target {j}: {int(ok.sum())} finite observation(s); a "
                                 "surrogate needs at least 2")
            y = Y[ok, j]
            fits = []
            for log in ((False, True) if np.all(y > 0) else (False,)):
                kernel = (ConstantKernel(1.0, (1e-3, 1e3))
                          * Matern(np.full(d, 0.5), LENGTH_BOUNDS, nu=2.5)
                          + WhiteKernel(1e-4, NOISE_BOUNDS))
                gp = GaussianProcessRegressor(kernel, normalize_y=True,
                                              n_restarts_optimizer=RESTARTS,
                                              random_state=self.seed)
                t = np.log(y) if log else y
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    gp.fit(X[ok], t)
                fits.append((_log_density(gp, t, y, log), log, gp))
            _, log, gp = max(fits, key=lambda f: f[0])
            self.models.append(gp)
            self.log.append(log)
        return self

    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.atleast_2d(np.asarray(X, float))
        mean = np.empty((len(X), len(self.models)))
        sd = np.empty_like(mean)
        for j, (gp, log) in enumerate(zip(self.models, self.log, strict=True)):
            mu, s = gp.predict(X, return_std=True)
            if log:
                mu = np.exp(mu)
                s = mu * s
            mean[:, j], sd[:, j] = mu, s
        return mean, sd

    def describe(self) -> list[dict]:
        """The fitted kernel of each target (its text) and whether it was fitted in ln."""
        return [{"kernel": str(gp.kernel_), "log_output": log}
                for gp, log in zip(self.models, self.log, strict=True)]
