"""Adaptive designs for a PCE: add runs in batches until a leave-one-out target or a run budget.

:func:`adaptive_pce` starts from ``initial_runs`` points, fits the PCE (the degree re-chosen at
every step when the settings have ``max_order``), and while the worst LOO error over the outputs
at the last time step is above ``target_loo`` and fewer than ``max_runs`` runs were made, adds
``batch`` points and refits. New points come from

``"sobol"``
    the next points of the same scrambled Sobol' sequence (the design stays a prefix of one
    low-discrepancy sequence, as if its size had been chosen up front);
``"d-optimal"``
    a pool of ``20 x batch`` fresh Sobol' points, of which ``batch`` are taken greedily to
    maximise the determinant of the information matrix ``Psi^T Psi`` of the terms the current fit
    kept (each pick is the candidate of largest prediction variance ``psi(x)^T (Psi^T Psi)^-1
    psi(x)``, then a rank-one update): the runs go where the regression knows least.

``simulate`` runs the model on a design (a Dataset along ``sample``) and returns its outputs; it
is only ever called on new points, so a simulator that caches its runs (the study runner's run
cache) resumes an interrupted search without repeating any.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
from scipy.stats import qmc

from uqmob.contract import SAMPLE, TIME, is_real_number
from uqmob.designs import make_design
from uqmob.errors import UserInputError
from uqmob.parameters import ParameterSpace

EXTENSIONS = ("sobol", "d-optimal")
#: Candidate pool per new point of a D-optimal batch.
POOL_PER_POINT = 20


@dataclass
class AdaptiveHistory:
    """Runs and the worst LOO error (and degree) after each step of an adaptive design."""

    runs: list[int] = field(default_factory=list)
    loo_error: list[float] = field(default_factory=list)
    degree: list[int] = field(default_factory=list)
    reached: bool = False

    def to_dataset(self) -> xr.Dataset:
        """The history along a ``step`` dim (for tables and figures)."""
        return xr.Dataset(
            {
                "runs": ("step", np.asarray(self.runs), {"units": "1"}),
                "loo_error": ("step", np.asarray(self.loo_error), {"units": "1"}),
                "degree": ("step", np.asarray(self.degree), {"units": "1"}),
            },
            attrs={"target_reached": int(self.reached)},
        )


@dataclass
class AdaptiveOutcome:
    """The final design, its outputs, the PCE fitted to them and the history of the search."""

    design: xr.Dataset
    outputs: xr.Dataset
    result: Any
    history: AdaptiveHistory


def worst_loo(result: Any) -> float:
    """The largest finite LOO error over the outputs at the last time step (NaN: none finite)."""
    worst = np.nan
    for da in result.loo_error().data_vars.values():
        if TIME in da.dims:
            da = da.isel({TIME: -1})
        values = np.asarray(da.values, dtype=float).ravel()
        values = values[np.isfinite(values)]
        if values.size:
            worst = float(values.max()) if np.isnan(worst) else max(worst, float(values.max()))
    return worst


def _d_optimal(psi_now: np.ndarray, psi_pool: np.ndarray, k: int) -> np.ndarray:
    """Indices of ``k`` pool rows chosen greedily for the determinant of the information matrix."""
    info = psi_now.T @ psi_now
    ridge = 1e-10 * max(float(np.trace(info)) / info.shape[0], 1.0)
    inverse = np.linalg.inv(info + ridge * np.eye(info.shape[0]))
    chosen: list[int] = []
    free = np.ones(psi_pool.shape[0], dtype=bool)
    for _ in range(k):
        variance = np.einsum("ij,jk,ik->i", psi_pool, inverse, psi_pool)
        variance[~free] = -np.inf
        best = int(np.argmax(variance))
        chosen.append(best)
        free[best] = False
        v = inverse @ psi_pool[best]
        inverse -= np.outer(v, v) / (1.0 + psi_pool[best] @ v)
    return np.asarray(chosen)


def grow_design(
    space: ParameterSpace,
    design: xr.Dataset,
    result: Any,
    *,
    seed: int,
    batch: int,
    max_runs: int,
    extension: str = "sobol",
) -> xr.Dataset | None:
    """``design`` with up to ``batch`` more points (samples numbered on), or None at ``max_runs``.

    The points depend only on ``seed``, the design's size and (for ``"d-optimal"``) the terms
    ``result`` (a PCE result) kept, so a search repeated with the same runs makes the same points
    and a run cache keyed on the points reuses them. ``"sobol"``: points ``n .. n + batch - 1`` of
    the scrambled Sobol' sequence :func:`uqmob.designs.make_design` draws from ``seed``.

    Examples
    --------
    >>> u = {"distribution": "uniform", "lower": 0.0, "upper": 1.0}
    >>> space = ParameterSpace.from_mapping({"a": u})
    >>> first = make_design("sobol", space, 4, seed=1)
    >>> grown = grow_design(space, first, None, seed=1, batch=4, max_runs=6)
    >>> grown.sizes["sample"], bool((grown["a"] == make_design("sobol", space, 6, seed=1)["a"]).all())
    (6, True)
    >>> grow_design(space, grown, None, seed=1, batch=4, max_runs=6) is None
    True
    """
    n = int(design.sizes[SAMPLE])
    k = min(int(batch), int(max_runs) - n)
    if k <= 0:
        return None
    if extension == "sobol":
        xi = space.to_standard(make_design("sobol", space, n + k, seed).isel({SAMPLE: slice(n, None)}))
    elif extension == "d-optimal":
        engine = qmc.Sobol(space.dimension, scramble=True, rng=np.random.default_rng([seed, n]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # pool sizes need not be powers of two
            candidates = space.from_unit_cube(engine.random(POOL_PER_POINT * k).T)
        basis = result.basis  # the terms the current fit kept
        picked = _d_optimal(basis.evaluate(space.to_standard(design)), basis.evaluate(candidates), k)
        xi = candidates[:, picked]
    else:
        raise UserInputError(f"extension {extension!r}: must be one of {', '.join(EXTENSIONS)}")
    added = space.to_dataset(xi).assign_coords({SAMPLE: np.arange(n, n + k)})
    return xr.concat([design, added], dim=SAMPLE)


def adaptive_pce(
    space: ParameterSpace,
    simulate: Callable[[xr.Dataset], xr.Dataset],
    *,
    target_loo: float,
    max_runs: int,
    initial_runs: int | None = None,
    batch: int | None = None,
    extension: str = "sobol",
    seed: int = 0,
    **pce_settings: Any,
) -> AdaptiveOutcome:
    """Grow a design in batches until the PCE's worst LOO error is at most ``target_loo``.

    Parameters
    ----------
    space
        The uncertain parameters.
    simulate
        Outputs (dim ``sample``, coordinate as the design's) of a design Dataset.
    target_loo
        Stop when the worst LOO error at the last time step is at most this.
    max_runs
        Stop before exceeding this many runs.
    initial_runs, batch
        First design size and points per step (defaults: ``max(10, 2 (d + 1))`` and ``initial_runs / 2``).
    extension
        ``"sobol"`` or ``"d-optimal"`` (see the module).
    seed
        Seed of the Sobol' sequences.
    **pce_settings
        Settings of the ``pce`` method fitted at every step (e.g. ``fit="lars", max_order=12``);
        ``design`` and ``samples`` do not apply.

    Examples
    --------
    >>> u = {"distribution": "uniform", "lower": -1.0, "upper": 1.0}
    >>> space = ParameterSpace.from_mapping({"a": u, "b": u})
    >>> def simulate(design):
    ...     y = np.exp(design["a"]) * np.cos(design["b"])
    ...     return xr.Dataset({"y": y.assign_attrs(units="1")})
    >>> out = adaptive_pce(space, simulate, target_loo=1e-6, max_runs=200, order=1, max_order=10)
    >>> out.history.reached, out.history.runs[-1] < 200
    (True, True)
    """
    from uqmob.methods import make_method

    problems = []
    if extension not in EXTENSIONS:
        problems.append(f"extension {extension!r}: must be one of {', '.join(EXTENSIONS)}")
    if not (is_real_number(target_loo) and float(target_loo) > 0):
        problems.append(f"target_loo = {target_loo!r}: must be a number > 0")
    d = space.dimension
    initial = int(initial_runs) if initial_runs is not None else max(10, 2 * (d + 1))
    step = int(batch) if batch is not None else max(1, initial // 2)
    if initial < 2 or step < 1:
        problems.append(f"initial_runs = {initial}, batch = {step}: must be >= 2 and >= 1")
    if max_runs < initial:
        problems.append(f"max_runs = {max_runs}: must be >= initial_runs = {initial}")
    if problems:
        raise UserInputError("adaptive pce: " + "; ".join(problems))
    settings = {k: v for k, v in pce_settings.items() if k not in ("design", "samples")}
    method = make_method("pce", space, **settings, design="sobol")  # the design is grown here
    design = make_design("sobol", space, initial, seed)
    outputs = simulate(design).assign_coords({SAMPLE: design[SAMPLE].values})
    history = AdaptiveHistory()
    while True:
        result: Any = method.analyze(design, outputs)
        loo = worst_loo(result)
        history.runs.append(int(design.sizes[SAMPLE]))
        history.loo_error.append(loo)
        history.degree.append(int(max(int(v) for v in result.degree().data_vars.values())))
        if np.isfinite(loo) and loo <= target_loo:
            history.reached = True
            break
        grown = grow_design(
            space, design, result, seed=seed, batch=step, max_runs=max_runs, extension=extension
        )
        if grown is None:
            break
        added = grown.isel({SAMPLE: slice(design.sizes[SAMPLE], None)})
        new_outputs = simulate(added).assign_coords({SAMPLE: added[SAMPLE].values})
        design, outputs = grown, xr.concat([outputs, new_outputs], dim=SAMPLE)
    return AdaptiveOutcome(design, outputs, result, history)


__all__ = ["EXTENSIONS", "AdaptiveHistory", "AdaptiveOutcome", "adaptive_pce", "grow_design", "worst_loo"]
