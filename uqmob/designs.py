"""Experimental designs: where to run the model, each reproducible from one seed.

``make_design(kind, space, n, seed, order=None)`` returns an :class:`xarray.Dataset` with dim
``sample`` (coordinate ``0..n-1``) and one variable per parameter in physical units. The
standard-space points are recovered exactly by ``space.to_standard(design)``.

Kinds
-----
``monte-carlo``
    ``n`` independent draws: uniforms from ``numpy.random.default_rng(seed)`` mapped through
    each standard variable's inverse CDF. Inputs given as draws from a file are the file's rows
    instead (a space with ``resampled_rows``: :class:`uqmob.sampled_inputs.SampledParameterSpace`).
``latin-hypercube``
    ``n`` points with exactly one point in each of the ``n`` equal-probability strata of every
    parameter (``scipy.stats.qmc.LatinHypercube``, random position inside the stratum).
``sobol``
    Scrambled Sobol' points (``scipy.stats.qmc.Sobol``); the balance properties hold for ``n`` a
    power of two, other ``n`` are allowed (the first ``n`` points of the sequence).
``srsm``
    Isukapalli's efficient collocation for an expansion of total degree ``order``: candidates are
    the tensor grid of the roots of the degree ``order + 1`` orthogonal polynomial of each standard
    variable (the Hermite polynomial for normal inputs) and its mean (the origin), taken nearest
    the origin first (distance ``sum_i ((xi_i - E xi_i) / sd xi_i)^2``; ties broken by a permutation
    drawn from ``seed``). Points are first chosen greedily so that the regression matrix reaches
    full rank, then the remaining slots are filled nearest-first. When the grid runs out (for two
    inputs at order 2 it has 9 points and the default size is 12), the roots of the next-higher
    polynomial (degree ``order + 2``, then ``order + 3``, ...), again with the mean, make the next
    candidates, nearest the origin first, so the design stays in the high-probability region. (For
    two normal inputs at order 2 the last 3 of 12 points are three of ``(0, ±0.742)``,
    ``(±0.742, 0)``.)
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable

import numpy as np
import xarray as xr
from scipy.stats import qmc

from uqmob.errors import UserInputError, unknown_name_message
from uqmob.parameters import ParameterSpace

#: Candidate grids larger than this are not enumerated by the SRSM design.
MAX_SRSM_CANDIDATES = 200_000


def _monte_carlo(space: ParameterSpace, n: int, seed: int, order: int | None) -> np.ndarray:
    u = np.random.default_rng(seed).random((space.dimension, n))
    return space.from_unit_cube(u)


def _latin_hypercube(space: ParameterSpace, n: int, seed: int, order: int | None) -> np.ndarray:
    u = qmc.LatinHypercube(d=space.dimension, rng=np.random.default_rng(seed)).random(n)
    return space.from_unit_cube(u.T)


def _sobol(space: ParameterSpace, n: int, seed: int, order: int | None) -> np.ndarray:
    engine = qmc.Sobol(d=space.dimension, scramble=True, rng=np.random.default_rng(seed))
    with warnings.catch_warnings():
        # scipy warns that balance needs n = 2^m; documented above, the user chose n.
        warnings.simplefilter("ignore", UserWarning)
        u = engine.random(n)
    return space.from_unit_cube(u.T)


def _srsm(space: ParameterSpace, n: int, seed: int, order: int | None) -> np.ndarray:
    from uqmob.pce.basis import Basis, gauss_nodes

    if order is None:
        raise UserInputError("the 'srsm' design needs the expansion order (order=...)")
    basis = Basis(space, order)
    if n < basis.n_terms:
        raise UserInputError(
            f"the 'srsm' design of order {order} in {space.dimension} parameters needs at least "
            f"{basis.n_terms} points (one per term), got n = {n}"
        )
    rng = np.random.default_rng(seed)
    centre = np.array([float(p.standard.mom(1)) for p in space.parameters])
    spread = np.array([float(np.sqrt(p.standard.mom(2) - p.standard.mom(1) ** 2)) for p in space.parameters])
    chosen: list[np.ndarray] = []
    seen: set[tuple[float, ...]] = set()
    degree = order + 1
    while len(chosen) < n:
        axes = [
            np.unique(np.append(gauss_nodes(p.standard, degree), c))
            for p, c in zip(space.parameters, centre, strict=True)
        ]
        size = int(np.prod([len(a) for a in axes]))
        if size > MAX_SRSM_CANDIDATES:
            raise UserInputError(
                f"the 'srsm' design would enumerate {size} candidate points for {space.dimension} "
                f"parameters; use design = 'latin-hypercube' or 'sobol' for this many parameters"
            )
        grid = np.array(list(itertools.product(*axes))).T
        fresh = np.array([tuple(col) not in seen for col in grid.T])
        grid = grid[:, fresh]
        distance = (((grid - centre[:, None]) / spread[:, None]) ** 2).sum(axis=0)
        tie_break = rng.permutation(grid.shape[1])
        ranked = grid[:, np.lexsort((tie_break, np.round(distance, 10)))]
        picked = _pick_full_rank(basis.evaluate(ranked), n - len(chosen), existing=_rows(basis, chosen))
        for j in picked:
            chosen.append(ranked[:, j])
            seen.add(tuple(ranked[:, j]))
        seen.update(tuple(col) for col in ranked.T)
        degree += 1
    return np.stack(chosen, axis=1)


def _rows(basis: object, chosen: list[np.ndarray]) -> np.ndarray | None:
    if not chosen:
        return None
    return basis.evaluate(np.stack(chosen, axis=1))  # type: ignore[attr-defined]


def _pick_full_rank(psi: np.ndarray, n: int, existing: np.ndarray | None) -> list[int]:
    """Indices of ``n`` rows of ``psi`` (ranked best first): rank-raising rows first, then in order.

    Keeps an orthonormal basis of the rows taken so far (Gram-Schmidt): a row adds rank when its
    component orthogonal to them is not negligible.
    """
    n_terms = psi.shape[1]
    q = np.zeros((0, n_terms))
    if existing is not None and len(existing):
        _, s, vt = np.linalg.svd(existing, full_matrices=False)
        q = vt[s > 1e-10 * s.max()]
    picked: list[int] = []
    for j, row in enumerate(psi):
        if len(picked) == n or q.shape[0] == n_terms:
            break
        residual = row - q.T @ (q @ row)
        norm = float(np.linalg.norm(residual))
        if norm > 1e-8 * max(float(np.linalg.norm(row)), 1.0):
            q = np.vstack([q, residual / norm])
            picked.append(j)
    rest = [j for j in range(len(psi)) if j not in set(picked)]
    picked.extend(rest[: n - len(picked)])
    return sorted(picked)


_KINDS: dict[str, Callable[[ParameterSpace, int, int, int | None], np.ndarray]] = {
    "monte-carlo": _monte_carlo,
    "latin-hypercube": _latin_hypercube,
    "sobol": _sobol,
    "srsm": _srsm,
}
#: Names accepted by :func:`make_design`.
DESIGN_KINDS = tuple(_KINDS)


def _is_int_at_least(value: object, low: int) -> bool:
    return bool(isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= low)


def standard_design(
    kind: str, space: ParameterSpace, n: int, seed: int, order: int | None = None
) -> np.ndarray:
    """The design's points in standard space, shape ``(dimension, n)`` (see :func:`make_design`)."""
    if kind not in _KINDS:
        raise UserInputError(unknown_name_message("design", kind, _KINDS))
    problems = []
    if not _is_int_at_least(n, 1):
        problems.append(f"design size n = {n!r}: must be an integer >= 1")
    if not _is_int_at_least(seed, 0):
        problems.append(f"seed = {seed!r}: must be an integer >= 0")
    if order is not None and not _is_int_at_least(order, 1):
        problems.append(f"order = {order!r}: must be an integer >= 1 (the expansion's total degree)")
    if problems:
        raise UserInputError(f"{kind} design: " + "; ".join(problems))
    return _KINDS[kind](space, int(n), int(seed), None if order is None else int(order))


def make_design(kind: str, space: ParameterSpace, n: int, seed: int, order: int | None = None) -> xr.Dataset:
    """Make a design of ``n`` points of ``kind`` over ``space``, reproducible from ``seed``.

    Parameters
    ----------
    kind
        ``"monte-carlo"``, ``"latin-hypercube"``, ``"sobol"`` or ``"srsm"``.
    space
        The uncertain parameters.
    n
        Number of points.
    seed
        Seed of the ``numpy.random.Generator`` the design draws from.
    order
        Expansion order (``"srsm"`` only).

    Returns
    -------
    xarray.Dataset
        Dim ``sample``; one variable per parameter in physical units; attrs ``design``, ``seed``
        (and ``order``).

    Examples
    --------
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({"c": {"distribution": "normal", "mean": 10.0, "std": 2.0}})
    >>> d = make_design("srsm", space, 4, seed=0, order=2)
    >>> d["c"].values.round(3).tolist()
    [10.0, 13.464, 6.536, 11.484]
    >>> a, b = (make_design("latin-hypercube", space, 5, seed=1) for _ in range(2))
    >>> a.identical(b)
    True
    """
    resample = getattr(space, "resampled_rows", None)
    if kind == "monte-carlo" and callable(resample):
        # inputs given as draws (uqmob.sampled_inputs): Monte Carlo takes the file's rows themselves
        standard_design(kind, space, n, seed, order)  # the same checks of n and seed
        design = resample(int(n), int(seed))
    else:
        xi = standard_design(kind, space, n, seed, order)
        design = space.to_dataset(xi)
    design.attrs.update({"design": kind, "seed": int(seed)})
    if order is not None:
        design.attrs["order"] = int(order)
    return design
