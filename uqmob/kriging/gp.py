"""Gaussian-process regression of a few output components on scaled inputs.

Each component ``z_k`` (a scalar output, or one principal component of a time series) is
modelled as ``z_k(x) = t_k(x) + s_k g_k(x)``: a trend ``t_k`` fitted by least squares first
(``"constant"``: the mean; ``"linear"``: an affine function of the inputs), and a zero-mean
Gaussian process ``g_k`` on the standardised residuals with kernel ``C * k(x, x')``, ``k`` a Matérn
(``nu`` = 5/2 or 3/2) or squared-exponential kernel with one length scale per input (ARD). The
hyperparameters maximise the log marginal likelihood (scikit-learn's L-BFGS-B with ``restarts``
extra random starts). The trend is fitted before the GP rather than jointly as in universal
kriging: simpler, and for a smooth trend the difference is small.

Inputs are the parameters' standard variables (:meth:`uqmob.parameters.ParameterSpace.to_standard`)
centred and scaled to unit variance, so one length-scale range suits every input. A tiny fixed
jitter (``1e-10`` of the standardised variance) keeps the kernel matrix positive definite: the
simulators are deterministic, so the predictor interpolates the runs.

The leave-one-out residual of run ``i`` with the hyperparameters kept is
``[K^-1 r]_i / [K^-1]_ii`` (Dubrule 1983), exact for the GP part (the trend is not refitted).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_solve
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Kernel, Matern

from uqmob.errors import unknown_name_message
from uqmob.pce.fit import single_blas_thread

KERNELS = ("matern-5/2", "matern-3/2", "squared-exponential")
TRENDS = ("constant", "linear")
#: Fixed jitter on the standardised kernel diagonal.
JITTER = 1e-10


def make_kernel(name: str, dimension: int) -> Kernel:
    """The kernel ``C * k`` called ``name``, one length scale per input, bounds for scaled inputs."""
    scales = np.ones(dimension)
    bounds = (1e-2, 1e3)
    if name == "matern-5/2":
        k: Kernel = Matern(scales, bounds, nu=2.5)
    elif name == "matern-3/2":
        k = Matern(scales, bounds, nu=1.5)
    elif name == "squared-exponential":
        k = RBF(scales, bounds)
    else:
        raise ValueError(unknown_name_message("kernel", name, KERNELS))
    return ConstantKernel(1.0, (1e-3, 1e3)) * k


def _trend_matrix(x: np.ndarray, trend: str) -> np.ndarray:
    if trend == "constant":
        return np.ones((x.shape[0], 1))
    return np.column_stack([np.ones(x.shape[0]), x])


@dataclass
class ComponentGPs:
    """Fitted GPs of the components ``z`` ``(n, k)`` on scaled inputs ``x`` ``(n, d)``."""

    gps: list[GaussianProcessRegressor]
    trend: str
    beta: np.ndarray  # (n_trend, k) trend coefficients
    scale: np.ndarray  # (k,) std of the residuals the GPs model
    loo_residuals: np.ndarray  # (n, k)

    def predict(self, x: np.ndarray, return_std: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """Mean ``(m, k)`` (and predictive std ``(m, k)``) of every component at ``x`` ``(m, d)``."""
        base = _trend_matrix(x, self.trend) @ self.beta
        means, stds = [], []
        with single_blas_thread():
            for gp in self.gps:
                if return_std:
                    mu, sd = gp.predict(x, return_std=True)
                    stds.append(sd)
                else:
                    mu = gp.predict(x)
                means.append(mu)
        mean = base + np.column_stack(means) * self.scale
        std = np.column_stack(stds) * self.scale if return_std else None
        return mean, std


def fit_components(
    x: np.ndarray,
    z: np.ndarray,
    kernel: str = "matern-5/2",
    trend: str = "linear",
    restarts: int = 1,
    seed: int = 0,
) -> ComponentGPs:
    """Fit one GP per column of ``z`` ``(n, k)`` on scaled inputs ``x`` ``(n, d)``.

    Examples
    --------
    >>> x = np.linspace(-2, 2, 12)[:, None]
    >>> model = fit_components(x, np.sin(2 * x), restarts=0)
    >>> mean, std = model.predict(x, return_std=True)
    >>> bool(np.abs(mean - np.sin(2 * x)).max() < 1e-6), bool(std.max() < 1e-3)
    (True, True)
    """
    n, d = x.shape
    basis = _trend_matrix(x, trend)
    beta, *_ = np.linalg.lstsq(basis, z, rcond=None)
    residual = z - basis @ beta
    scale = residual.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    gps, loo = [], np.empty_like(z, dtype=float)
    rng = np.random.default_rng(seed)
    with single_blas_thread(), warnings.catch_warnings():
        # a length scale at its bound is a fact about the data (an input that does not matter)
        warnings.simplefilter("ignore", ConvergenceWarning)
        for k in range(z.shape[1]):
            gp = GaussianProcessRegressor(
                make_kernel(kernel, d),
                alpha=JITTER,
                n_restarts_optimizer=restarts,
                random_state=int(rng.integers(2**31)),
            )
            gp.fit(x, residual[:, k] / scale[k])
            gps.append(gp)
            k_inv = cho_solve((gp.L_, True), np.eye(n))
            loo[:, k] = gp.alpha_ / np.diag(k_inv) * scale[k]
    return ComponentGPs(gps, trend, beta, scale, loo)


__all__ = ["JITTER", "KERNELS", "TRENDS", "ComponentGPs", "fit_components", "make_kernel"]
