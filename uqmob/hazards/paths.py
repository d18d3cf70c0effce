"""A PCE result's whole path as one surrogate: every output a hazard reads, at every time step.

:class:`PathSurrogate` takes the expansion's coefficients of the outputs it needs (public
``result.coefficients``, ``result.basis`` and ``result.space``) and evaluates them at standard
points in chunks, so 10^6 paths never sit in memory at once. :func:`standard_from_normal` maps
independent standard normal ``u`` (the space rare-event methods work in) to the expansion's own
standard variables.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numba
import numpy as np
from scipy import special

from uqmob.contract import TERM, TIME
from uqmob.errors import UserInputError, unknown_name_message

#: Memory budget of one chunk of evaluated paths, in bytes.
CHUNK_BYTES = 32 * 2**20


class PathSurrogate:
    """The surrogate paths of ``names`` from a fitted PCE ``result``.

    Examples
    --------
    >>> import xarray as xr
    >>> from uqmob.methods import make_method
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({"b": {"distribution": "normal", "mean": 1.0, "std": 0.1}})
    >>> method = make_method("pce", space, order=1)
    >>> design = method.design(0)
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> y = xr.DataArray(design["b"].values[:, None] * t, dims=("sample", "time"), coords={"time": t})
    >>> paths = PathSurrogate(method.analyze(design, xr.Dataset({"y": y.assign_attrs(units="m")})), ["y"])
    >>> np.round(paths.evaluate(np.array([[0.0, 1.0]]))["y"], 12).tolist()  # b = 1.0 and 1.1
    [[0.0, 1.0, 2.0], [0.0, 1.1, 2.2]]
    """

    def __init__(self, result: Any, names: Sequence[str]) -> None:
        coefficients = result.coefficients
        for name in names:
            if name not in coefficients:
                raise UserInputError("hazards: " + unknown_name_message("output", name, result.output_names))
        self.space = result.space
        self.basis = result.basis
        self.names = tuple(names)
        blocks, self.shapes, self.slices = [], [], []
        start = 0
        time = None
        for name in self.names:
            da = coefficients[name]
            order = [TERM] + ([TIME] if TIME in da.dims else [])
            da = da.transpose(*order, ...)
            block = np.asarray(da.values, dtype=float).reshape(da.sizes[TERM], -1)
            blocks.append(block)
            self.shapes.append(da.shape[1:])
            self.slices.append(slice(start, start + block.shape[1]))
            start += block.shape[1]
            if TIME in da.dims and time is None:
                time = (
                    np.asarray(da[TIME].values, dtype=float)
                    if TIME in da.coords
                    else np.arange(da.sizes[TIME])
                )
        self.coefficients = np.ascontiguousarray(np.concatenate(blocks, axis=1))
        self._blocks = [np.ascontiguousarray(b) for b in blocks]
        self.time = time if time is not None else np.zeros(1)

    @property
    def n_columns(self) -> int:
        return int(self.coefficients.shape[1])

    def evaluate(self, xi: np.ndarray) -> dict[str, np.ndarray]:
        """``{output: array (point, time, ...)}`` at standard points ``xi`` of shape ``(dimension, n)``."""
        psi = np.ascontiguousarray(self.basis.evaluate(np.asarray(xi, dtype=float)))
        n = psi.shape[0]
        # one product per output, so each comes out contiguous for the hazards' kernels
        return {
            name: _product(psi, self._blocks[i]).reshape((n, *shape))
            for i, (name, shape) in enumerate(zip(self.names, self.shapes, strict=True))
        }

    def chunks(
        self, xi: np.ndarray, chunk_bytes: int | None = None
    ) -> Iterator[tuple[slice, dict[str, np.ndarray]]]:
        """``(points slice, paths)`` over chunks of ``xi`` of at most ``chunk_bytes`` of values."""
        n = xi.shape[1]
        budget = CHUNK_BYTES if chunk_bytes is None else chunk_bytes
        rows = max(1, int(budget // (8 * max(self.n_columns, self.basis.n_terms))))
        for start in range(0, n, rows):
            sl = slice(start, min(start + rows, n))
            yield sl, self.evaluate(xi[:, sl])


@numba.njit(parallel=True, cache=True)
def _product(psi: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """``psi @ coefficients`` for a handful of terms, in parallel over points: a BLAS product with
    an inner dimension of 6 runs on one thread at a fraction of its speed (and BLAS threads only
    spin-wait on such products, see :mod:`uqmob.pce.surrogate`)."""
    n, n_terms = psi.shape
    n_columns = coefficients.shape[1]
    out = np.empty((n, n_columns))
    for i in numba.prange(n):
        p = psi[i, 0]
        for j in range(n_columns):
            out[i, j] = p * coefficients[0, j]
        for k in range(1, n_terms):
            p = psi[i, k]
            for j in range(n_columns):
                out[i, j] += p * coefficients[k, j]
    return out


def standard_from_normal(space: Any, u: np.ndarray) -> np.ndarray:
    """The expansion's standard points for independent standard normal ``u`` (``(dimension, n)``).

    Normal and lognormal inputs already have a standard normal ``xi``; the others go through the
    normal CDF and their standard variable's inverse CDF (kept off 0 and 1 by 1e-16).

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({
    ...     "a": {"distribution": "normal", "mean": 5.0, "std": 2.0},
    ...     "b": {"distribution": "uniform", "lower": 0.0, "upper": 1.0}})
    >>> np.round(standard_from_normal(space, np.array([[1.5], [0.0]])), 12).ravel().tolist()
    [1.5, 0.0]
    """
    u = np.asarray(u, dtype=float)
    rows = []
    for p, row in zip(space.parameters, u, strict=True):
        if p.distribution in ("normal", "lognormal"):
            rows.append(row)
        else:
            unit = np.clip(special.ndtr(row), 1e-16, 1 - 1e-16)
            rows.append(np.asarray(p.standard.inv(unit), dtype=float))
    return np.stack(rows)


def physical_point(space: Any, u: np.ndarray) -> dict[str, float]:
    """One standard normal point ``u`` (``(dimension,)``) in physical units, by parameter name."""
    x = space.to_physical(standard_from_normal(space, np.asarray(u, dtype=float)[:, None]))[:, 0]
    return {name: float(v) for name, v in zip(space.names, x, strict=True)}
