"""The forward model of a calibration: a PCE of every observed value, and how wrong it may be.

The surrogate is a least-squares PCE (:func:`uqmob.pce.fit.fit_ols`) of the ``n_observations``
model values the likelihood compares with the data, fitted once for all of them (one SVD).
It may be built in *local* coordinates ``z = L^-1 (xi - centre)``: for the second, refined
design of :func:`uqmob.calibration.workflow.calibrate`, ``centre`` and ``L L^T`` are the first
posterior's mean and (inflated) covariance in the inputs' standard space, and ``z`` are standard
normals, so the polynomial is accurate where the posterior is rather than over the whole prior.

Its error enters the likelihood: the leave-one-out residuals give each observed value's mean
squared surrogate error, added to the noise variance (a Gaussian surrogate-error model, as in
UQLab's Bayesian module with a discrepancy term). That is the error averaged over the runs the
surrogate was fitted on, not at the posterior itself: :func:`uqmob.calibration.workflow.calibrate`
therefore also reruns the true model at posterior draws and reports the surrogate's error there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uqmob.errors import SimulationError
from uqmob.parameters import ParameterSpace, UncertainParameter
from uqmob.pce.basis import Basis, number_of_terms
from uqmob.pce.fit import constant_columns, fit_ols, spread_about_mean


def local_space(dimension: int) -> ParameterSpace:
    """``dimension`` independent standard normals ``z_1 ... z_d`` (the local coordinates)."""
    return ParameterSpace(
        [UncertainParameter(f"z_{i + 1}", "normal", {"mean": 0.0, "std": 1.0}) for i in range(dimension)]
    )


@dataclass(frozen=True)
class ObservedSurrogate:
    """A PCE of the observed values, ``xi (n, d) -> (n, n_observations)``.

    Attributes
    ----------
    basis
        The orthonormal basis, over the study's standard variables (``centre = 0``, ``L = I``)
        or over standard normal local coordinates.
    coefficients
        ``(n_terms, n_observations)``.
    centre, cholesky
        ``xi = centre + cholesky @ z``.
    loo_mse
        Each observed value's leave-one-out mean squared error (absolute, in the output's units
        squared): the surrogate's error variance in the likelihood.
    loo_error
        The same, relative to the value's spread over the runs (0 perfect, 1 no better than the mean).
    n_runs
        Runs the surrogate was fitted on.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "normal", "mean": 0, "std": 1}})
    >>> xi = np.linspace(-2, 2, 9)[None, :]
    >>> y = np.column_stack([1 + 2 * xi[0], xi[0] ** 2])
    >>> s = fit_observed_surrogate(space, xi, y, order=2)
    >>> np.round(s(np.array([[0.5]])), 12).tolist(), bool(np.all(s.loo_mse < 1e-20))
    ([[2.0, 0.25]], True)
    """

    basis: Basis
    coefficients: np.ndarray
    centre: np.ndarray
    cholesky: np.ndarray
    loo_mse: np.ndarray
    loo_error: np.ndarray
    n_runs: int

    def local(self, xi: np.ndarray) -> np.ndarray:
        """Local coordinates ``z`` of standard points ``xi`` of shape ``(n, d)``: shape ``(d, n)``."""
        import scipy.linalg

        return scipy.linalg.solve_triangular(self.cholesky, (np.atleast_2d(xi) - self.centre).T, lower=True)

    def __call__(self, xi: np.ndarray) -> np.ndarray:
        return self.basis.evaluate(self.local(xi)) @ self.coefficients

    @property
    def order(self) -> int:
        return int(self.basis.multi_indices.sum(axis=1).max())


def fit_observed_surrogate(
    space: ParameterSpace,
    xi: np.ndarray,
    values: np.ndarray,
    order: int,
    centre: np.ndarray | None = None,
    cholesky: np.ndarray | None = None,
) -> ObservedSurrogate:
    """Fit the surrogate to runs at standard points ``xi`` (``(d, n)``) with ``values`` (``(n, m)``).

    Without ``centre``/``cholesky`` the basis is the study's (over ``space``'s standard
    variables); with them, Hermite polynomials of the local coordinates. The order is lowered
    when the runs cannot support it (fewer than 1.5 runs per term), so a small budget still gives
    a surrogate whose LOO error says how good it is.
    """
    d, n = xi.shape
    while order > 1 and number_of_terms(d, order) * 1.5 > n:
        order -= 1
    if number_of_terms(d, order) >= n:
        raise SimulationError(
            f"calibration: {n} successful runs cannot fit even a degree-{order} surrogate of {d} inputs "
            f"({number_of_terms(d, order)} terms): give more runs"
        )
    if centre is None or cholesky is None:
        basis = Basis(space, order)
        centre, cholesky = np.zeros(d), np.eye(d)
        z = xi
    else:
        import scipy.linalg

        basis = Basis(local_space(d), order)
        z = scipy.linalg.solve_triangular(cholesky, xi - centre[:, None], lower=True)
    fit = fit_ols(basis.evaluate(z), values)
    # A column whose runs all agree (the start of a path) has no LOO error: the surrogate is exact
    # there. Any other NaN means the fit interpolates its runs and its error is unknown: refuse it.
    constant = constant_columns(values)
    unknown = np.isnan(fit.loo_error) & ~constant
    if unknown.any():
        raise SimulationError(
            f"calibration: the degree-{order} surrogate interpolates its {n} runs, so its error is unknown "
            f"for {int(unknown.sum())} observed values: give more runs ([calibration].runs, refine_runs)"
        )
    relative = np.where(constant, 0.0, fit.loo_error)
    mse = relative * spread_about_mean(values) / n
    return ObservedSurrogate(
        basis, fit.coefficients, np.asarray(centre), np.asarray(cholesky), mse, relative, n
    )
