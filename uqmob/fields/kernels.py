"""Correlation kernels of stationary random fields, with unit variance at zero lag.

With lags ``dx, dy`` [m], ``r = sqrt(dx^2 + dy^2)`` and correlation length ``l`` [m]:

====================== ===================================== ==========================
kernel                 rho(dx, dy)                           separable (product of 1-D)
====================== ===================================== ==========================
``squared-exponential`` ``exp(-r^2 / (2 l^2))``               yes (exactly)
``exponential``         ``exp(-(|dx| + |dy|) / l)``            yes: the product of 1-D
                                                             exponentials (L1 distance)
``matern-3/2``          ``(1 + sqrt(3) r / l) exp(-sqrt(3) r / l)`` no
====================== ===================================== ==========================

The exponential kernel is the product form used in the KL literature (its 1-D factors are the
Ornstein-Uhlenbeck correlation); along either axis it is the usual ``exp(-|d| / l)``. On a
tensor grid a separable kernel's covariance matrix is the Kronecker product of two 1-D ones,
which is what makes a 256 x 256 KL expansion cheap (:mod:`uqmob.fields.kl`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from uqmob.errors import did_you_mean

KERNELS: tuple[str, ...] = ("squared-exponential", "exponential", "matern-3/2")
SEPARABLE: frozenset[str] = frozenset({"squared-exponential", "exponential"})
Array = npt.NDArray[np.float64]


def kernel_problem(kernel: object) -> str | None:
    """A message for an unknown kernel name, or None.

    Examples
    --------
    >>> print(kernel_problem("matern32"))  # doctest: +ELLIPSIS
    kernel = 'matern32': must be one of squared-exponential, ... (did you mean 'matern-3/2'?)
    """
    if kernel in KERNELS:
        return None
    return f"kernel = {kernel!r}: must be one of {', '.join(KERNELS)}{did_you_mean(str(kernel), KERNELS)}"


def correlation_1d(kernel: str, lag: npt.ArrayLike, length: float) -> Array:
    """The 1-D factor of a separable kernel at lags ``lag`` [m].

    Examples
    --------
    >>> correlation_1d("exponential", [0.0, 2.0], 2.0).round(4).tolist()
    [1.0, 0.3679]
    """
    d = np.abs(np.asarray(lag, dtype=np.float64)) / length
    if kernel == "squared-exponential":
        return np.exp(-0.5 * d * d)
    if kernel == "exponential":
        return np.exp(-d)
    raise ValueError(f"kernel {kernel!r} is not separable")


def correlation(kernel: str, dx: npt.ArrayLike, dy: npt.ArrayLike, length: float) -> Array:
    """``rho(dx, dy)`` of any kernel (lags broadcast together).

    Examples
    --------
    >>> float(correlation("squared-exponential", 1.0, 1.0, 1.0)) == float(np.exp(-1.0))
    True
    >>> round(float(correlation("matern-3/2", 0.0, 1.0, 1.0)), 4)
    0.4834
    """
    dx, dy = np.asarray(dx, dtype=np.float64), np.asarray(dy, dtype=np.float64)
    if kernel in SEPARABLE:
        return correlation_1d(kernel, dx, length) * correlation_1d(kernel, dy, length)
    if kernel == "matern-3/2":
        s = np.sqrt(3.0) * np.hypot(dx, dy) / length
        return (1.0 + s) * np.exp(-s)
    raise ValueError(kernel_problem(kernel))
