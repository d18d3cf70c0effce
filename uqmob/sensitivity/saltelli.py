"""Saltelli's design and the sampling estimators of first-order and total Sobol indices.

With two independent base samples ``A`` and ``B`` of ``N`` points and ``AB_i`` = ``A`` with its
column ``i`` taken from ``B``, the ``N (d + 2)`` model runs ``f(A), f(B), f(AB_1..AB_d)`` give
(Saltelli et al. 2010, Table 2, estimators (b) and (f)):

- first order (Saltelli 2010): ``V_i = mean_j g(B)_j (g(AB_i)_j - g(A)_j)``;
- total (Jansen 1999): ``V_Ti = mean_j (g(A)_j - g(AB_i)_j)^2 / 2``;

both divided by the variance of the ``2N`` runs of ``A`` and ``B``, where ``g = f - m`` and ``m``
is the mean of those ``2N`` runs (per output column). The estimators are unbiased for raw ``f``
too, but the first-order one's variance then grows with ``m^2``: an output of mean 1000 would
have indices (and intervals) a thousand times wider. The centring changes nothing else (the
total estimator and the variance do not depend on ``m``).

The base samples come from one scrambled Sobol' sequence in ``2d`` dimensions (its first ``d``
coordinates make ``A``, the last ``d`` make ``B``), or from independent uniforms
(:func:`saltelli_unit_points`). The 95 % intervals resample the ``N`` rows (each row: ``A_j``,
``B_j`` and every ``AB_i,j`` together) with replacement and apply the same centred estimators to
each resample (:func:`bootstrap_estimates`). :func:`saltelli_indices` is the one implementation
of the estimators; the ``sobol-sampling`` method applies it to the runs, ``kriging`` to its
surrogate's principal components.

The design's samples are ordered by block: ``A`` (samples ``0..N-1``), ``B``, ``AB_1``, ...,
``AB_d``; the coordinate ``saltelli_block`` names each sample's block.
"""

from __future__ import annotations

import warnings

import numpy as np
import xarray as xr
from scipy.stats import qmc

from uqmob.contract import SAMPLE
from uqmob.parameters import ParameterSpace

#: Base samples the design draws from (setting ``design`` of ``sobol-sampling``).
BASE_DESIGNS = ("sobol", "monte-carlo")
BLOCK = "saltelli_block"

#: Values (resamples x runs x columns) one bootstrap chunk holds at once.
_CHUNK_VALUES = 4_000_000


def saltelli_unit_points(d: int, n: int, rng: np.random.Generator, base: str = "sobol") -> np.ndarray:
    """The ``(n (d + 2), d)`` points of Saltelli's design in the unit cube, blocks ``A, B, AB_1..AB_d``.

    Examples
    --------
    >>> u = saltelli_unit_points(2, 4, np.random.default_rng(0))
    >>> u.shape
    (16, 2)
    >>> a, b, ab1, ab2 = u.reshape(4, 4, 2)
    >>> bool((ab1[:, 0] == b[:, 0]).all() and (ab1[:, 1] == a[:, 1]).all())
    True
    """
    if base == "sobol":
        engine = qmc.Sobol(d=2 * d, scramble=True, rng=rng)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance needs n = 2^m; the user chose n
            u = engine.random(n)
    elif base == "monte-carlo":
        u = rng.random((n, 2 * d))
    else:
        raise ValueError(f"base design {base!r}: must be one of {BASE_DESIGNS}")
    a, b = u[:, :d], u[:, d:]
    blocks = [a, b]
    for i in range(d):
        ab = a.copy()
        ab[:, i] = b[:, i]
        blocks.append(ab)
    return np.concatenate(blocks)


def saltelli_design(space: ParameterSpace, n: int, seed: int, base: str = "sobol") -> xr.Dataset:
    """The ``n (d + 2)`` points of Saltelli's design over ``space``, ordered ``A, B, AB_1..AB_d``.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0, "upper": 1},
    ...                                      "b": {"distribution": "uniform", "lower": 0, "upper": 1}})
    >>> d = saltelli_design(space, 4, seed=0)
    >>> d.sizes["sample"], sorted(set(d["saltelli_block"].values.tolist()))
    (16, ['A', 'AB_a', 'AB_b', 'B'])
    >>> bool((d["a"][8:12].values == d["a"][4:8].values).all())  # AB_a takes a from B
    True
    """
    u = saltelli_unit_points(space.dimension, n, np.random.default_rng(seed), base)
    xi = space.from_unit_cube(u.T)
    labels = ["A", "B", *(f"AB_{name}" for name in space.names)]
    design = space.to_dataset(xi)
    design = design.assign_coords({BLOCK: (SAMPLE, np.repeat(labels, n))})
    design.attrs.update({"design": f"saltelli ({base})", "seed": int(seed), "base_samples": int(n)})
    return design


def _mean_products(x: np.ndarray, y: np.ndarray, vectors: np.ndarray | None) -> np.ndarray:
    """``mean_j (x_j W)_c (y_j W)_c`` over the runs (axis ``-2``), per column ``c``.

    ``W`` is the identity without ``vectors``; with them, ``x`` and ``y`` hold components
    ``(..., N, K)`` and the columns are ``x W`` ``(..., N, C)``, never formed: the mean of their
    products is ``w_c^T (x^T y / N) w_c``.
    """
    if vectors is None:
        return (x * y).mean(axis=-2)
    moments = np.swapaxes(x, -1, -2) @ y / x.shape[-2]  # (..., K, K)
    return ((moments @ vectors) * vectors).sum(axis=-2)


def saltelli_indices(
    fa: np.ndarray, fb: np.ndarray, fab: np.ndarray, vectors: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """First-order (Saltelli 2010) and total (Jansen) indices ``(..., d, C)`` from Saltelli's runs.

    Parameters
    ----------
    fa, fb
        ``(..., N, C)`` runs of the base samples ``A`` and ``B`` (leading dims: e.g. resamples).
    fab
        ``(..., d, N, C)`` runs of ``AB_1..AB_d``.
    vectors
        Optional ``(C, C_out)`` output basis: the runs are then components whose outputs are
        ``f W`` (plus a constant, which the centring removes), and the indices are those of the
        ``C_out`` outputs.

    Examples
    --------
    ``y = 2 a + b + 1000`` with independent uniform ``a, b``: ``S_a = S_Ta = 0.8``, whatever the offset.

    >>> u = saltelli_unit_points(2, 4096, np.random.default_rng(1)).reshape(4, 4096, 2)
    >>> f = 2 * u[..., 0:1] + u[..., 1:2] + 1000.0
    >>> first, total = saltelli_indices(f[0], f[1], f[2:])
    >>> np.round(first[:, 0], 2).tolist(), np.round(total[:, 0], 2).tolist()
    ([0.8, 0.2], [0.8, 0.2])
    """
    fa, fb, fab = (np.asarray(v, dtype=float) for v in (fa, fb, fab))
    both = np.concatenate([fa, fb], axis=-2)
    centre = both.mean(axis=-2, keepdims=True)  # (..., 1, C)
    both = both - centre
    n2 = both.shape[-2]
    var = _mean_products(both, both, vectors) * n2 / (n2 - 1)  # (..., C_out), ddof = 1
    g_a = fa - centre
    g_b = fb - centre
    diff = (fab - centre[..., None, :, :]) - g_a[..., None, :, :]  # (..., d, N, C)
    with np.errstate(divide="ignore", invalid="ignore"):
        first = _mean_products(g_b[..., None, :, :], diff, vectors) / var[..., None, :]
        total = 0.5 * _mean_products(diff, diff, vectors) / var[..., None, :]
    return first, total


def _split(y: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``f(A), f(B)`` ``(N, C)`` and ``f(AB)`` ``(d, N, C)`` from block-ordered ``y`` ``(N (d+2), C)``."""
    n = y.shape[0] // (d + 2)
    blocks = y.reshape(d + 2, n, -1)
    return blocks[0], blocks[1], blocks[2:]


def sobol_estimates(y: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total indices ``(d, C)`` from block-ordered runs ``y`` ``(N (d + 2), C)``.

    Examples
    --------
    ``y = 2 a + b`` with independent uniform ``a, b``: ``S_a = S_Ta = 0.8``.

    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "uniform", "lower": 0, "upper": 1},
    ...                                      "b": {"distribution": "uniform", "lower": 0, "upper": 1}})
    >>> design = saltelli_design(space, 4096, seed=1)
    >>> y = (2 * design["a"] + design["b"]).values[:, None]
    >>> first, total = sobol_estimates(y, 2)
    >>> np.round(first[:, 0], 2).tolist(), np.round(total[:, 0], 2).tolist()
    ([0.8, 0.2], [0.8, 0.2])
    """
    return saltelli_indices(*_split(np.asarray(y, dtype=float), d))


def bootstrap_estimates(y: np.ndarray, d: int, n_boot: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``(n_boot, d, C)`` first-order and total indices of resampled rows of Saltelli's design.

    Resample ``k`` takes the rows ``rng.integers(0, N, N)`` (the ``k``-th such draw of
    ``numpy.random.default_rng(seed)``) and applies :func:`saltelli_indices` to them, centring
    by that resample's own mean.

    Examples
    --------
    >>> u = saltelli_unit_points(2, 512, np.random.default_rng(2))
    >>> y = (2 * u[:, 0] + u[:, 1])[:, None]
    >>> first, total = bootstrap_estimates(y, 2, 100)
    >>> first.shape, bool(abs(np.median(first[:, 0, 0]) - 0.8) < 0.05)
    ((100, 2, 1), True)
    """
    fa, fb, fab = _split(np.asarray(y, dtype=float), d)
    n, n_columns = fa.shape
    rng = np.random.default_rng(seed)
    first = np.empty((n_boot, d, n_columns))
    total = np.empty_like(first)
    chunk = max(1, _CHUNK_VALUES // (n * (d + 2) * n_columns))
    for start in range(0, n_boot, chunk):
        k = min(chunk, n_boot - start)
        rows = np.stack([rng.integers(0, n, n) for _ in range(k)])  # (k, N)
        f, t = saltelli_indices(fa[rows], fb[rows], np.moveaxis(fab[:, rows], 0, 1))
        first[start : start + k], total[start : start + k] = f, t
    return first, total


__all__ = [
    "BASE_DESIGNS",
    "BLOCK",
    "bootstrap_estimates",
    "saltelli_design",
    "saltelli_indices",
    "saltelli_unit_points",
    "sobol_estimates",
]
