"""The reduced output basis of a kriging surrogate: principal components of each output variable.

An output variable with ``C`` columns (time steps x wheels) over ``n`` runs, ``Y`` ``(n, C)``, is
written ``Y = m + Z W`` with ``m`` the mean over the runs, ``W`` ``(k, C)`` the leading ``k`` right
singular vectors of ``Y - m`` and ``Z = (Y - m) W^T`` the components the GPs model. ``k`` is the
smallest count whose components hold ``1 - 1e-4`` of the variance over the runs (at most
:data:`MAX_COMPONENTS` and ``n - 1``), or the ``components`` setting. A scalar output is its own
single component.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Variance share the default number of components keeps.
KEPT_VARIANCE = 1 - 1e-4
#: Most components kept by default.
MAX_COMPONENTS = 20


@dataclass(frozen=True)
class OutputBasis:
    """``mean`` ``(C,)``, ``vectors`` ``(k, C)`` and the variance share the components keep."""

    mean: np.ndarray
    vectors: np.ndarray
    kept_variance: float

    @property
    def n_components(self) -> int:
        return int(self.vectors.shape[0])

    def project(self, y: np.ndarray) -> np.ndarray:
        """Components ``(n, k)`` of outputs ``(n, C)``."""
        return (y - self.mean) @ self.vectors.T

    def reconstruct(self, z: np.ndarray) -> np.ndarray:
        """Outputs ``(n, C)`` from components ``(n, k)``."""
        return self.mean + z @ self.vectors


def output_basis(y: np.ndarray, components: int | None = None) -> OutputBasis:
    """The principal-component basis of ``y`` ``(n, C)``.

    Examples
    --------
    >>> t = np.linspace(0, 1, 50)
    >>> y = np.outer([1.0, 2.0, 3.0, 4.0], t) + np.outer([0.5, -0.5, 0.2, 0.0], t**2)
    >>> basis = output_basis(y)
    >>> basis.n_components, bool(np.allclose(basis.reconstruct(basis.project(y)), y))
    (2, True)
    """
    mean = y.mean(axis=0)
    if y.shape[1] == 1:
        return OutputBasis(mean, np.ones((1, 1)), 1.0)
    _, s, vt = np.linalg.svd(y - mean, full_matrices=False)
    energy = s**2
    total = energy.sum()
    if total == 0:
        return OutputBasis(mean, vt[:1], 1.0)
    share = np.cumsum(energy) / total
    if components is None:
        k = int(np.searchsorted(share, KEPT_VARIANCE) + 1)
        k = min(k, MAX_COMPONENTS, max(1, y.shape[0] - 1))
    else:
        k = min(int(components), vt.shape[0])
    return OutputBasis(mean, vt[:k], float(share[k - 1]))


__all__ = ["KEPT_VARIANCE", "MAX_COMPONENTS", "OutputBasis", "output_basis"]
