"""95 % intervals of a probability estimated as a fraction ``k / n`` of independent samples.

:func:`clopper_pearson` is exact (it never covers less than the level, whatever ``p``): the
interval the sampling estimators report. :func:`wilson` is shorter and nearly exact away from 0
and 1. Both are vectorised over arrays of counts (one per time step).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

LEVEL = 0.95


def clopper_pearson(k: np.ndarray | int, n: np.ndarray | int, level: float = LEVEL) -> np.ndarray:
    """The exact (Clopper-Pearson) interval of a binomial proportion: shape ``(*k.shape, 2)``.

    Examples
    --------
    >>> np.round(clopper_pearson(0, 1000), 5).tolist()  # no event in 1000: up to 0.37 %
    [0.0, 0.00368]
    >>> lo, hi = clopper_pearson(np.array([50]), 100)[0]
    >>> from scipy.stats import binomtest
    >>> ci = binomtest(50, 100).proportion_ci(0.95, method="exact")
    >>> bool(np.isclose(lo, ci.low) and np.isclose(hi, ci.high))
    True
    """
    k = np.asarray(k, dtype=float)
    n = np.broadcast_to(np.asarray(n, dtype=float), k.shape)
    alpha = 1.0 - level
    with np.errstate(invalid="ignore", divide="ignore"):
        low = np.where(k > 0, stats.beta.ppf(alpha / 2, k, n - k + 1), 0.0)
        high = np.where(k < n, stats.beta.ppf(1 - alpha / 2, k + 1, n - k), 1.0)
    out = np.stack([low, high], axis=-1)
    out[n == 0] = np.nan
    return out


def wilson(k: np.ndarray | int, n: np.ndarray | int, level: float = LEVEL) -> np.ndarray:
    """The Wilson score interval of a binomial proportion: shape ``(*k.shape, 2)``.

    Examples
    --------
    >>> np.round(wilson(50, 100), 4).tolist()
    [0.4038, 0.5962]
    """
    k = np.asarray(k, dtype=float)
    n = np.broadcast_to(np.asarray(n, dtype=float), k.shape)
    z = stats.norm.ppf(0.5 + level / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        p = k / n
        centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
        half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / (1 + z**2 / n)
    return np.stack([np.clip(centre - half, 0, 1), np.clip(centre + half, 0, 1)], axis=-1)
