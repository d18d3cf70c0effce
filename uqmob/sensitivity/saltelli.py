"""Saltelli's design and the sampling estimators of first-order and total Sobol indices.

With two independent base samples ``A`` and ``B`` of ``N`` points and ``AB_i`` = ``A`` with its
column ``i`` taken from ``B``, the ``N (d + 2)`` model runs ``f(A), f(B), f(AB_1..AB_d)`` give
(Saltelli et al. 2010, Table 2, estimators (b) and (f)):

- first order (Saltelli 2010): ``V_i = mean_j f(B)_j (f(AB_i)_j - f(A)_j)``;
- total (Jansen 1999): ``V_Ti = mean_j (f(A)_j - f(AB_i)_j)^2 / 2``;

both divided by the variance of the ``2N`` runs of ``A`` and ``B``. The base samples come from one
scrambled Sobol' sequence in ``2d`` dimensions (its first ``d`` coordinates make ``A``, the last
``d`` make ``B``), or from independent uniforms. The 95 % intervals resample the ``N`` rows
(each row: ``A_j``, ``B_j`` and every ``AB_i,j`` together) with replacement.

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
    d = space.dimension
    rng = np.random.default_rng(seed)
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
    xi = space.from_unit_cube(np.concatenate(blocks).T)
    labels = ["A", "B", *(f"AB_{name}" for name in space.names)]
    design = space.to_dataset(xi)
    design = design.assign_coords({BLOCK: (SAMPLE, np.repeat(labels, n))})
    design.attrs.update({"design": f"saltelli ({base})", "seed": int(seed), "base_samples": int(n)})
    return design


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
    fa, fb, fab = _split(np.asarray(y, dtype=float), d)
    var = np.concatenate([fa, fb]).var(axis=0, ddof=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        first = (fb[None] * (fab - fa[None])).mean(axis=1) / var
        total = 0.5 * ((fa[None] - fab) ** 2).mean(axis=1) / var
    return first, total


def bootstrap_estimates(
    y: np.ndarray, d: int, n_boot: int, seed: int = 0, chunk: int = 50
) -> tuple[np.ndarray, np.ndarray]:
    """``(n_boot, d, C)`` first-order and total indices of resampled rows of Saltelli's design."""
    fa, fb, fab = _split(np.asarray(y, dtype=float), d)
    n = fa.shape[0]
    rng = np.random.default_rng(seed)
    # Per-row terms once; a resample is then a gather and a mean.
    first_terms = fb[None] * (fab - fa[None])  # (d, N, C)
    total_terms = 0.5 * (fa[None] - fab) ** 2
    first = np.empty((n_boot, d, fa.shape[1]))
    total = np.empty_like(first)
    for start in range(0, n_boot, chunk):
        rows = rng.integers(0, n, (min(chunk, n_boot - start), n))
        both = np.concatenate([fa[rows], fb[rows]], axis=1)  # (k, 2N, C)
        var = both.var(axis=1, ddof=1)[:, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            first[start : start + len(rows)] = first_terms[:, rows].mean(axis=2).transpose(1, 0, 2) / var
            total[start : start + len(rows)] = total_terms[:, rows].mean(axis=2).transpose(1, 0, 2) / var
    return first, total


__all__ = ["BASE_DESIGNS", "BLOCK", "bootstrap_estimates", "saltelli_design", "sobol_estimates"]
