"""Bootstrap intervals of a PCE's Sobol indices: resample the runs, refit, recompute.

Each of ``n_boot`` resamples draws the runs with replacement and refits every column by least
squares on the terms that column's fit kept (for a sparse fit the selection is not repeated:
the bootstrap of Marelli & Sudret 2018 keeps the basis and measures the coefficients'
uncertainty). A resample whose design matrix is rank deficient (too few distinct runs) is
dropped. The 95 % interval is the 2.5-97.5 percentile range of the resampled indices.
"""

from __future__ import annotations

import numpy as np

from uqmob.pce.fit import single_blas_thread

#: Bootstrap resamples of a PCE's indices (PCE setting ``sobol_bootstrap``).
DEFAULT_PCE_BOOTSTRAP = 200


def pce_bootstrap_indices(
    psi: np.ndarray,
    y: np.ndarray,
    kept: np.ndarray,
    masks: np.ndarray,
    n_boot: int,
    seed: int = 0,
    constant: int = 0,
) -> np.ndarray:
    """``(n_boot, len(masks), n_columns)`` shares of variance in each mask's terms, per resample.

    Parameters
    ----------
    psi
        ``(n_runs, n_terms)`` design matrix of the successful runs.
    y
        ``(n_runs, n_columns)`` outputs.
    kept
        ``(n_terms, n_columns)`` terms each column's fit uses (the constant must be kept).
    masks
        ``(k, n_terms)`` terms of each index (:meth:`uqmob.pce.basis.Basis.first_order_mask`, ...).
    n_boot
        Resamples.
    seed
        Seed of the resampling.
    constant
        Index of the constant term (left out of the variance).

    Examples
    --------
    ``y = 3 xi`` plus a little noise: the first-order index of ``xi`` is near 1 in every resample.

    >>> rng = np.random.default_rng(0)
    >>> xi = rng.uniform(-1, 1, 40)
    >>> psi = np.column_stack([np.ones(40), xi])
    >>> y = (3 * xi + 0.01 * rng.normal(size=40))[:, None]
    >>> draws = pce_bootstrap_indices(psi, y, np.ones((2, 1), bool), np.array([[False, True]]), 50)
    >>> draws.shape, bool(draws.min() > 0.999)
    ((50, 1, 1), True)
    """
    n, _ = psi.shape
    rng = np.random.default_rng(seed)
    out = np.full((n_boot, masks.shape[0], y.shape[1]), np.nan)
    patterns, group = np.unique(np.asarray(kept, dtype=bool).T, axis=0, return_inverse=True)
    group = np.asarray(group).ravel()
    masks_f = masks.astype(float)
    with single_blas_thread():
        for b in range(n_boot):
            rows = rng.integers(0, n, n)
            psi_b, y_b = psi[rows], y[rows]
            for g, pattern in enumerate(patterns):
                cols = np.flatnonzero(group == g)
                terms = np.flatnonzero(pattern)
                a = psi_b[:, terms]
                u, s, vt = np.linalg.svd(a, full_matrices=False)
                if s.size < terms.size or s[-1] <= s[0] * 1e-10:
                    continue  # too few distinct runs in this resample to determine the terms
                c = vt.T @ ((u.T @ y_b[:, cols]) / s[:, None])
                squared = c**2
                var = squared[terms != constant].sum(axis=0)
                with np.errstate(divide="ignore", invalid="ignore"):
                    out[b][:, cols] = (masks_f[:, terms] @ squared) / var
    return out


__all__ = ["DEFAULT_PCE_BOOTSTRAP", "pce_bootstrap_indices"]
