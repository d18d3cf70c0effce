"""The orthonormal polynomial basis of a PCE, in the standard space of a :class:`ParameterSpace`.

A term ``Phi_alpha(xi) = prod_i p^(i)_{alpha_i}(xi_i)`` is a product of univariate polynomials
orthonormal for the standard variable of parameter ``i`` (Hermite for normal and lognormal
inputs, Legendre for uniform, Jacobi for beta, and Stieltjes' family for the truncated
normal). The multi-indices ``alpha`` run over total degree ``|alpha| <= q`` in chaospy's graded
reverse-lexicographic order, so for two normal inputs and ``q = 2`` the terms are those of the
paper's eq. (8) up to normalisation: ``1, xi_2, xi_1, (xi_2^2 - 1)/sqrt 2, xi_1 xi_2,
(xi_1^2 - 1)/sqrt 2``.

The univariate families come from chaospy's three-term recurrence coefficients
(``chaospy.stieltjes``: analytic where chaospy knows them, discretised Stieltjes otherwise),
evaluated by the recurrence itself, which is stable and vectorised; they equal
``chaospy.generate_expansion(q, dist, normed=True)``.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import chaospy as cp
import numpy as np
from scipy.linalg import eigh_tridiagonal

from uqmob.parameters import ParameterSpace


def number_of_terms(dimension: int, order: int) -> int:
    """``(d + q)! / (d! q!)``: terms of a total-degree-``q`` expansion in ``d`` variables.

    Examples
    --------
    >>> number_of_terms(2, 2)
    6
    """
    return math.comb(dimension + order, order)


def _recurrence(dist: Any, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Monic recurrence coefficients ``alpha_k, beta_k`` for ``k = 0..order``.

    The analytic coefficients (``dist.ttr``) where chaospy has them: ``chaospy.stieltjes`` builds
    numpoly polynomials on the way and took 0.4 s per input at degree 16. ``beta_0`` (only a
    normalisation, unused here) is set to 1 as ``stieltjes`` does.
    """
    try:
        coefficients = np.asarray(dist.ttr(np.arange(order + 1)), dtype=float).reshape(2, order + 1)
    except cp.UnsupportedFeature:  # e.g. the truncated normal: discretised Stieltjes
        coefficients = np.asarray(cp.stieltjes(order, dist)[0], dtype=float)[:, 0, : order + 1]
    alpha, beta = coefficients[0].copy(), coefficients[1].copy()
    beta[0] = 1.0
    return alpha, beta


def gauss_nodes(dist: object, n_nodes: int) -> np.ndarray:
    """Roots of the degree-``n_nodes`` orthogonal polynomial of ``dist`` (Golub-Welsch), ascending.

    For a standard normal these are the roots of the Hermite polynomial He_n.

    Examples
    --------
    >>> import chaospy as cp
    >>> np.round(gauss_nodes(cp.Normal(0, 1), 3), 6).tolist()
    [-1.732051, 0.0, 1.732051]
    """
    alpha, beta = _recurrence(dist, n_nodes)
    if n_nodes == 1:
        return alpha[:1].copy()
    nodes = eigh_tridiagonal(alpha[:n_nodes], np.sqrt(beta[1:n_nodes]), eigvals_only=True)
    # Symmetric families give a middle root of ~1e-16; make it exactly the centre.
    nodes[np.abs(nodes) < 1e-12] = 0.0
    return np.sort(nodes)


class Basis:
    """Total-degree orthonormal basis over a parameter space (or a chosen subset of its terms).

    Parameters
    ----------
    space
        The uncertain parameters; the basis lives in their standard space.
    order
        Total degree ``q``.
    multi_indices
        Optional ``(n_terms, dimension)`` exponents of a subset of the total-degree-``order`` terms
        (a sparse fit's kept terms, see :meth:`subset`); default: all of them.

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> standard_normal = {"distribution": "normal", "mean": 0.0, "std": 1.0}
    >>> space = ParameterSpace.from_mapping({"a": standard_normal, "b": standard_normal})
    >>> basis = Basis(space, 2)
    >>> basis.n_terms, basis.multi_indices.tolist()
    (6, [[0, 0], [0, 1], [1, 0], [0, 2], [1, 1], [2, 0]])
    >>> np.round(basis.evaluate(np.array([[1.0], [2.0]])), 4).tolist()
    [[1.0, 2.0, 1.0, 2.1213, 2.0, 0.0]]
    """

    def __init__(self, space: ParameterSpace, order: int, multi_indices: np.ndarray | None = None) -> None:
        if order < 0:
            raise ValueError(f"order must be >= 0, got {order}")
        self.space = space
        self.order = int(order)
        if multi_indices is not None:
            alpha = np.asarray(multi_indices, dtype=int).reshape(-1, space.dimension)
            if alpha.size and (alpha.min() < 0 or alpha.sum(axis=1).max() > self.order):
                raise ValueError(f"multi_indices must have total degree <= {self.order}")
            self.__dict__["multi_indices"] = alpha  # fills the cached property

    @cached_property
    def multi_indices(self) -> np.ndarray:
        """``(n_terms, dimension)`` integer exponents, one row per term."""
        return np.asarray(
            cp.glexindex(
                start=0, stop=self.order + 1, dimensions=self.space.dimension, graded=True, reverse=True
            ),
            dtype=int,
        ).reshape(-1, self.space.dimension)

    def subset(self, terms: np.ndarray) -> Basis:
        """The basis of the terms selected by ``terms`` (boolean mask or indices), same order.

        Examples
        --------
        >>> from uqmob.parameters import ParameterSpace
        >>> space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0, "upper": 1}})
        >>> Basis(space, 4).subset(np.array([0, 3])).multi_indices.ravel().tolist()
        [0, 3]
        """
        return Basis(self.space, self.order, self.multi_indices[np.asarray(terms)])

    @property
    def n_terms(self) -> int:
        return int(self.multi_indices.shape[0])

    @cached_property
    def _recurrences(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [_recurrence(p.standard, max(self.order, 1)) for p in self.space.parameters]

    def term_labels(self) -> list[str]:
        """Readable labels such as ``"1"``, ``"xi[cohesion]^2"``, ``"xi[a] xi[b]"``."""
        labels = []
        for alpha in self.multi_indices:
            factors = [
                f"P{k}[{name}]" if k > 1 else f"P1[{name}]"
                for name, k in zip(self.space.names, alpha, strict=True)
                if k > 0
            ]
            labels.append(" ".join(factors) or "1")
        return labels

    def univariate(self, dim: int, xi: np.ndarray) -> np.ndarray:
        """Orthonormal polynomials ``p_0..p_q`` of parameter ``dim`` at ``xi``: shape ``(q + 1, n)``."""
        alpha, beta = self._recurrences[dim]
        xi = np.asarray(xi, dtype=float)
        values = np.empty((self.order + 1, xi.size))
        values[0] = 1.0
        if self.order >= 1:
            values[1] = (xi - alpha[0]) / np.sqrt(beta[1])
        for k in range(1, self.order):
            values[k + 1] = ((xi - alpha[k]) * values[k] - np.sqrt(beta[k]) * values[k - 1]) / np.sqrt(
                beta[k + 1]
            )
        return values

    def evaluate(self, xi: np.ndarray) -> np.ndarray:
        """The design matrix ``Psi[n, term] = Phi_term(xi[:, n])`` for standard points ``(dimension, n)``."""
        xi = np.asarray(xi, dtype=float)
        if xi.ndim != 2 or xi.shape[0] != self.space.dimension:
            raise ValueError(f"xi must have shape ({self.space.dimension}, n), got {xi.shape}")
        psi = np.ones((xi.shape[1], self.n_terms))
        for dim in range(self.space.dimension):
            exponents = self.multi_indices[:, dim]
            if not exponents.any():
                continue
            values = self.univariate(dim, xi[dim])
            psi *= values[exponents].T
        return psi

    # -- which terms carry which parameters (for Sobol indices) ----------------------------------
    def first_order_mask(self) -> np.ndarray:
        """``(dimension, n_terms)``: term depends on parameter ``i`` alone."""
        active = self.multi_indices > 0
        alone = active.sum(axis=1) == 1
        return (active & alone[:, None]).T

    def total_order_mask(self) -> np.ndarray:
        """``(dimension, n_terms)``: term depends on parameter ``i`` (possibly with others)."""
        return (self.multi_indices > 0).T
