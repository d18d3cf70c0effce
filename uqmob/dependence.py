"""Correlated inputs: a Gaussian copula over any marginals, and its map to independent normals.

A study's ``[correlation]`` table correlates its ``[parameters]``:

.. code-block:: toml

    [correlation]
    pairs = [{pair = ["cohesion", "friction_angle"], rho = -0.5}]
    # or, in the order of [parameters]:
    # matrix = [[1.0, -0.5], [-0.5, 1.0]]

``rho`` is the correlation of the Gaussian copula: of the normal scores ``u_i = Phi^-1(F_i(x_i))``
of the inputs (OpenTURNS' ``NormalCopula`` takes the same matrix). For normal marginals it is the
inputs' own (Pearson) correlation; for others the Pearson correlation is somewhat smaller in size.
The matrix must be symmetric with a unit diagonal and positive definite.

The map to the independent standard space is the Nataf transform: ``z = L^-1 u`` with ``R = L L^T``
(Cholesky), so every input's standard variable is a standard normal (Hermite polynomials) and every
design and the PCE work in ``z`` unchanged. Monte Carlo and Latin hypercube designs drawn in ``z``
are samples of the dependent inputs. **Sobol indices are those of the independent variables z**:
``z_1`` is the first input's normal score, ``z_2`` the part of the second input's score independent
of the first, and so on in the order of ``[parameters]`` (the "full" first index of the first input
and the "independent" indices of the later ones in the sense of Mara & Tarantola, 2012, Reliab. Eng.
Syst. Saf. 107:115-121); reorder ``[parameters]`` to ask another question.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import chaospy as cp
import numpy as np
import scipy.special
import xarray as xr

from uqmob.contract import is_real_number
from uqmob.errors import ParameterError, did_you_mean
from uqmob.parameters import ParameterSpace, UncertainParameter


def _phi(u: np.ndarray) -> np.ndarray:
    return 0.5 * scipy.special.erfc(-u / math.sqrt(2.0))


def _phi_inverse(p: np.ndarray) -> np.ndarray:
    return -math.sqrt(2.0) * scipy.special.erfcinv(2.0 * p)


@dataclass(frozen=True)
class CopulaMarginal(UncertainParameter):
    """An input of a Gaussian copula: its own marginal, and a standard normal as standard variable.

    ``to_physical`` and ``to_standard`` map the input's *normal score* ``u`` (correlated with the
    other inputs' scores), not the independent ``z``; :class:`CorrelatedParameterSpace` applies the
    Cholesky factor between the two.
    """

    def _make_standard(self) -> Any:
        return cp.Normal(0.0, 1.0)

    def _marginal(self) -> UncertainParameter:
        return UncertainParameter(self.name, self.distribution, self.numbers, self.units, self.description)

    def to_physical(self, xi: np.ndarray) -> np.ndarray:
        u = np.asarray(xi, dtype=float)
        marginal = self._marginal()
        if self.distribution in ("normal", "lognormal"):
            return marginal.to_physical(u)  # its standard variable is already the normal score
        return marginal.to_physical(np.asarray(marginal.standard.inv(_phi(u)), dtype=float))

    def to_standard(self, x: np.ndarray) -> np.ndarray:
        marginal = self._marginal()
        xi = marginal.to_standard(np.asarray(x, dtype=float))
        if self.distribution in ("normal", "lognormal"):
            return xi
        p = np.clip(np.asarray(marginal.standard.fwd(xi), dtype=float), 1e-300, 1 - 1e-16)
        return _phi_inverse(p)


class CorrelatedParameterSpace(ParameterSpace):
    """Parameters tied by a Gaussian copula; standard variables are independent normals ``z``.

    Examples
    --------
    >>> space = CorrelatedParameterSpace.from_mapping(
    ...     {"a": {"distribution": "normal", "mean": 0.0, "std": 1.0},
    ...      "b": {"distribution": "normal", "mean": 10.0, "std": 2.0}},
    ...     correlation=np.array([[1.0, 0.6], [0.6, 1.0]]))
    >>> x = space.to_physical(np.random.default_rng(0).standard_normal((2, 200_000)))
    >>> round(float(np.corrcoef(x)[0, 1]), 2), round(float(x[1].std()), 2)
    (0.6, 2.0)
    """

    def __init__(self, parameters: Sequence[UncertainParameter], correlation: np.ndarray) -> None:
        marginals = [
            p
            if isinstance(p, CopulaMarginal)
            else CopulaMarginal(p.name, p.distribution, p.numbers, p.units, p.description)
            for p in parameters
        ]
        super().__init__(marginals)
        correlation = np.asarray(correlation, dtype=float)
        problems = matrix_problems(correlation, self.names)
        if problems:
            raise ParameterError("; ".join(problems))
        self.correlation = correlation
        self.cholesky = np.linalg.cholesky(correlation)

    @classmethod
    def from_mapping(  # type: ignore[override]
        cls,
        mapping: Mapping[str, Mapping[str, Any]],
        where: str = "",
        table: str | None = None,
        *,
        correlation: np.ndarray,
    ) -> CorrelatedParameterSpace:
        independent = ParameterSpace.from_mapping(mapping, where, table)
        return cls(independent.parameters, correlation)

    def __repr__(self) -> str:
        return f"CorrelatedParameterSpace({', '.join(self.names)})"

    def describe(self) -> str:
        pairs = [
            f"rho({a}, {b}) = {self.correlation[i, j]:g}"
            for i, a in enumerate(self.names)
            for j, b in enumerate(self.names)
            if j > i and self.correlation[i, j] != 0
        ]
        return super().describe() + "\nGaussian copula: " + (", ".join(pairs) or "independent")

    @property
    def chaospy_joint(self) -> Any:
        raise ParameterError("a Gaussian copula has no chaospy joint in uqmob: sample it with to_physical")

    def to_physical(self, xi: np.ndarray) -> np.ndarray:
        """Independent standard normals ``z`` ``(d, n)`` to dependent physical inputs."""
        z = np.asarray(xi, dtype=float)
        if z.ndim != 2 or z.shape[0] != self.dimension:
            raise ValueError(f"points must have shape ({self.dimension}, n), got {z.shape}")
        return super().to_physical(self.cholesky @ z)

    def to_standard(self, x: np.ndarray | xr.Dataset) -> np.ndarray:
        """Physical inputs to the independent standard normals ``z`` (the inverse Nataf map)."""
        import scipy.linalg

        u = super().to_standard(x)
        return np.asarray(scipy.linalg.solve_triangular(self.cholesky, u, lower=True))


def matrix_problems(matrix: np.ndarray, names: Sequence[str]) -> list[str]:
    """Why ``matrix`` is not a correlation matrix over ``names`` (empty when it is).

    Examples
    --------
    >>> for line in matrix_problems(np.array([[1.0, 0.9, 0.9], [0.9, 1.0, -0.9], [0.9, -0.9, 1.0]]), "abc"):
    ...     print(line)
    the correlation matrix is not positive definite (smallest eigenvalue -0.8): the correlations contradict
    """
    d = len(names)
    if matrix.shape != (d, d):
        return [f"the correlation matrix must be {d} x {d} (one row per parameter: {', '.join(names)})"]
    problems = []
    if not np.all(np.isfinite(matrix)):
        return ["the correlation matrix must hold finite numbers"]
    if not np.allclose(np.diag(matrix), 1.0):
        problems.append("the correlation matrix must have 1 on its diagonal")
    if not np.allclose(matrix, matrix.T, atol=1e-12):
        i, j = np.argwhere(~np.isclose(matrix, matrix.T, atol=1e-12))[0]
        problems.append(
            f"the correlation matrix is not symmetric: rho({names[i]}, {names[j]}) differs from its mirror"
        )
    off = matrix[~np.eye(d, dtype=bool)]
    if np.any(np.abs(off) >= 1):
        problems.append("every correlation must be strictly between -1 and 1")
    if not problems:
        smallest = float(np.linalg.eigvalsh(matrix).min())
        if smallest <= 1e-10:
            problems.append(
                f"the correlation matrix is not positive definite (smallest eigenvalue {smallest:.2g}): "
                "the correlations contradict"
            )
    return problems


def correlation_matrix(
    table: Mapping[str, Any], names: Sequence[str], where: str = "<study>"
) -> tuple[np.ndarray | None, list[str]]:
    """The matrix of a ``[correlation]`` table over ``names``, and every problem with it.

    Examples
    --------
    >>> m, problems = correlation_matrix({"pairs": [{"pair": ["a", "b"], "rho": -0.5}]}, ["a", "b"])
    >>> m.tolist(), problems
    ([[1.0, -0.5], [-0.5, 1.0]], [])
    >>> bad = {"pairs": [{"pair": ["a", "c"], "rho": 1.5}]}
    >>> for line in correlation_matrix(bad, ["a", "b"], "s.toml")[1]:
    ...     print(line)
    s.toml: [correlation].pairs[0].pair: 'c' is not a parameter; parameters: a, b
    s.toml: [correlation].pairs[0].rho = 1.5: must be strictly between -1 and 1
    """
    here = f"{where}: [correlation]"
    names = list(names)
    d = len(names)
    problems = [
        f"{here}.{key}: unknown key{did_you_mean(key, ('pairs', 'matrix'))}; allowed: pairs, matrix"
        for key in table
        if key not in ("pairs", "matrix")
    ]
    if "pairs" in table and "matrix" in table:
        problems.append(f"{here}: give pairs or matrix, not both")
    matrix = np.eye(d)
    if "matrix" in table:
        raw = table["matrix"]
        rows_ok = isinstance(raw, list) and all(
            isinstance(r, list) and all(is_real_number(v) for v in r) for r in raw
        )
        if not rows_ok:
            problems.append(f"{here}.matrix: must be a list of rows of numbers, in the order of [parameters]")
        else:
            candidate = np.array(raw, dtype=float) if len({len(r) for r in raw}) == 1 else np.zeros((0, 0))
            found = matrix_problems(candidate, names)
            problems.extend(f"{here}.matrix: {p}" for p in found)
            if not found:
                matrix = candidate
    elif "pairs" in table:
        pairs = table["pairs"]
        if not isinstance(pairs, list):
            problems.append(f"{here}.pairs: must be a list of {{pair = [name, name], rho = number}}")
            pairs = []
        seen: set[frozenset[str]] = set()
        for k, entry in enumerate(pairs):
            at = f"{here}.pairs[{k}]"
            if not isinstance(entry, Mapping) or set(entry) != {"pair", "rho"}:
                problems.append(f"{at}: must be {{pair = [name, name], rho = number}}, got {entry!r}")
                continue
            pair, rho = entry["pair"], entry["rho"]
            good = True
            if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(n, str) for n in pair)):
                problems.append(f"{at}.pair = {pair!r}: must name two parameters")
                good = False
            else:
                for n in pair:
                    if n not in names:
                        problems.append(
                            f"{at}.pair: {n!r} is not a parameter{did_you_mean(n, names)}; "
                            f"parameters: {', '.join(names)}"
                        )
                        good = False
                if good and pair[0] == pair[1]:
                    problems.append(f"{at}.pair: names {pair[0]!r} twice")
                    good = False
                if good and frozenset(pair) in seen:
                    problems.append(f"{at}.pair: {pair[0]} and {pair[1]} are correlated twice")
                    good = False
            if not is_real_number(rho) or not -1 < float(rho) < 1:
                problems.append(f"{at}.rho = {rho!r}: must be strictly between -1 and 1")
                good = False
            if good:
                i, j = names.index(pair[0]), names.index(pair[1])
                matrix[i, j] = matrix[j, i] = float(rho)
                seen.add(frozenset(pair))
        if not problems:
            problems.extend(f"{here}: {p}" for p in matrix_problems(matrix, names))
    return (None if problems else matrix), problems
