"""An adaptive PCE in a study: runs added in rounds until a LOO target or a run budget.

A ``pce`` method with ``target_loo`` (and ``max_runs``) is run by :func:`uqmob.runner.run_study`
as any method for its first round (its ``samples`` points), then handed to :func:`grow_method_run`:
while the worst leave-one-out error over the reported outputs at the last time step (the degree
re-chosen at every fit when ``max_order`` is set) is above ``target_loo`` and fewer than
``max_runs`` runs were made, :func:`uqmob.pce.adaptive_design.grow_design` adds ``batch`` points
(the next Sobol' points, or D-optimal ones) and the new runs go through the runner's own pieces:
run keys, the run cache, batches on the executor (:class:`~uqmob.design_runs.DesignRuns`). The new points
depend only on the method's seed and the runs so far, so a killed study run again rebuilds the
same rounds and finds every finished batch in the cache; and since the batches of a round are
sized from its number of runs only, the result is the same on every executor.

The search's history (runs, worst LOO error and degree after every round) is
``MethodRun.loo_history`` (:func:`history_dataset`), stored with the method's statistics as the
``loo_history__*`` variables (:func:`with_loo_history`), in ``summary.json`` as the method's
``loo_history`` entry (:func:`loo_history_entry`) and drawn in the report
(:mod:`uqmob.report.adaptive`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE
from uqmob.pce.adaptive_design import AdaptiveHistory, grow_design, worst_loo

#: The dim of the history, in ``MethodRun.loo_history`` and in the stored statistics.
STEP = "loo_history_step"
#: Stored variable names (``loo_history__runs``, ...), next to the ``<output>__<statistic>`` ones.
PREFIX = "loo_history__"
FIELDS = ("runs", "loo_error", "degree")


def is_adaptive(method: Any) -> bool:
    """Whether ``method`` grows its design in rounds (a PCE with ``target_loo``)."""
    return getattr(method, "settings", {}).get("target_loo") is not None


def default_batch(first_round: int) -> int:
    """Runs added per round when ``batch`` is not given: half the first round (at least 1).

    Examples
    --------
    >>> default_batch(20), default_batch(1)
    (10, 1)
    """
    return max(1, first_round // 2)


def history_dataset(history: AdaptiveHistory, settings: Any) -> xr.Dataset:
    """The history along ``loo_history_step``; attrs ``target_loo``, ``max_runs``, ``target_reached``.

    Examples
    --------
    >>> h = AdaptiveHistory(runs=[20, 30], loo_error=[0.1, 1e-4], degree=[4, 6], reached=True)
    >>> ds = history_dataset(h, {"target_loo": 1e-3, "max_runs": 50, "extension": "sobol"})
    >>> ds["runs"].values.tolist(), ds.attrs["target_reached"]
    ([20, 30], 1)
    """
    ds = history.to_dataset().rename({"step": STEP})
    ds["loo_error"].attrs["long_name"] = "worst leave-one-out error at the last time step"
    ds.attrs.update(
        {
            "target_loo": float(settings["target_loo"]),
            "max_runs": int(settings["max_runs"]),
            "extension": str(settings["extension"]),
        }
    )
    return ds


def grow_method_run(
    study: Any,
    spec: Any,
    method: Any,
    first: Any,
    runs_of: Any,
    *,
    progress: Any | None,
    t0: float,
) -> Any:
    """Grow the first round's :class:`~uqmob.runner.MethodRun` ``first`` round by round.

    Returns the :class:`~uqmob.runner.MethodRun` of the final design (its ``reused_runs`` counted
    over every round, its wall time from ``t0``) with ``loo_history`` set. Each round's new runs go
    through ``runs_of`` (the study's :class:`~uqmob.design_runs.DesignRuns`: the run cache, the
    executor, batches sized from the round's new runs, the warm-up's choices).
    Raises :class:`~uqmob.errors.SimulationError` as the runner's fit does (too many failed runs).
    """
    from uqmob.runner import _analyze_method

    settings = method.settings
    seed = spec.design_seed(study.seed)
    step = settings["batch"] or default_batch(int(first.design.sizes[SAMPLE]))
    history = AdaptiveHistory()
    run, reused = first, int(first.reused_runs)
    while True:
        loo = worst_loo(run.result)
        history.runs.append(run.n_runs)
        history.loo_error.append(loo)
        history.degree.append(int(max(int(v) for v in run.result.degree().data_vars.values())))
        if np.isfinite(loo) and loo <= settings["target_loo"]:
            history.reached = True
            break
        grown = grow_design(
            method.space,
            run.design,
            run.result,
            seed=seed,
            batch=step,
            max_runs=settings["max_runs"],
            extension=settings["extension"],
        )
        if grown is None:  # the budget is spent
            break

        def started(plan: Any, before: int = run.n_runs, loo: float = loo) -> None:
            if progress is not None and hasattr(progress, "note"):
                progress.note(
                    f"{spec.name}: LOO {loo:.3g} at {before} runs > target {settings['target_loo']:g}; "
                    f"adding {len(plan.keys) - before} runs ({plan.simulate} to simulate)"
                )

        def finished(outcome: Any) -> None:
            if progress is not None:
                progress.advance(len(outcome.keys))

        made = runs_of.run(grown, start=run.n_runs, on_start=started, on_batch=finished)
        reused += made.reused
        t0 += made.warm_up_s  # only if every earlier run was reused: the first simulated run warms up
        run = _analyze_method(study, spec, method, grown, made.runs, reused, t0)
    run.loo_history = history_dataset(history, settings)
    return run


def with_loo_history(statistics: xr.Dataset, history: xr.Dataset | None) -> xr.Dataset:
    """``statistics`` with the history as ``loo_history__runs``, ``__loo_error`` and ``__degree``.

    Examples
    --------
    >>> h = history_dataset(AdaptiveHistory([20], [0.5], [3]), {"target_loo": 0.1, "max_runs": 20,
    ...                                                          "extension": "sobol"})
    >>> stored = with_loo_history(xr.Dataset(), h)
    >>> sorted(stored.data_vars), stored_history(stored).attrs["max_runs"]
    (['loo_history__degree', 'loo_history__loo_error', 'loo_history__runs'], 20)
    """
    if history is None:
        return statistics
    variables = {}
    for name in FIELDS:
        da = history[name]
        if name == "loo_error":
            da = da.assign_attrs({**da.attrs, **history.attrs})  # the settings travel with the numbers
        variables[PREFIX + name] = da
    return xr.merge([statistics, xr.Dataset(variables)], compat="override", join="outer")


def stored_history(statistics: xr.Dataset | None) -> xr.Dataset | None:
    """The history :func:`with_loo_history` stored in ``statistics`` (None when there is none)."""
    if statistics is None or PREFIX + "loo_error" not in statistics:
        return None
    ds = xr.Dataset({name: statistics[PREFIX + name] for name in FIELDS})
    attrs = dict(ds["loo_error"].attrs)
    ds.attrs.update({k: attrs.pop(k) for k in ("target_loo", "max_runs", "extension", "target_reached")})
    ds["loo_error"].attrs = attrs
    return ds


def loo_history(run: Any) -> xr.Dataset | None:
    """The history of a method run: as run now, else as stored (``uqmob report``); None if fixed."""
    history = getattr(run, "loo_history", None)
    return history if history is not None else stored_history(getattr(run, "statistics", None))


def loo_history_entry(run: Any) -> dict[str, Any]:
    """``{"loo_history": {...}}`` for ``summary.json`` (empty for a fixed design).

    The entry: ``target_loo``, ``max_runs``, ``extension``, ``target_reached`` (bool), and per
    round ``runs``, ``loo_error`` (null when not finite) and ``degree``.
    """
    from uqmob.store import finite_or_none

    history = loo_history(run)
    if history is None:
        return {}
    return {
        "loo_history": {
            "target_loo": float(history.attrs["target_loo"]),
            "max_runs": int(history.attrs["max_runs"]),
            "extension": str(history.attrs["extension"]),
            "target_reached": bool(int(history.attrs["target_reached"])),
            "runs": [int(v) for v in history["runs"].values],
            "loo_error": [finite_or_none(float(v)) for v in history["loo_error"].values],
            "degree": [int(v) for v in history["degree"].values],
        }
    }


__all__ = [
    "STEP",
    "default_batch",
    "grow_method_run",
    "history_dataset",
    "is_adaptive",
    "loo_history",
    "loo_history_entry",
    "stored_history",
    "with_loo_history",
]
