"""Convergence study: error of the final position's statistics against a large Monte Carlo reference.

The paper's Table III compares methods at fixed, different budgets (500, 100 and 12 runs). The honest
comparison is the error each method makes for a given number of model runs. For one paper case this
module builds one study with

- a reference Monte Carlo of ``reference_samples`` runs, summarised by an order-6 PCE regression on
  those same runs (far less noisy than their sample mean and std; its LOO error is reported);
- Monte Carlo and Latin hypercube at each budget, ``replicates`` times with independent seeds;
- PCE of orders 1 to 4 on the SRSM collocation design (2 x terms runs each);

runs all their designs pooled in large batches through the runner's batch function and run cache (so
a vectorised backend stays busy and a rerun is cheap), and measures
for every method the error of the final mean position, of the final std of x and y, and of the semi-axes
of the final 95% ellipse.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
import xarray as xr

from uqmob.contract import SAMPLE, STATUS, TIME, failure_reasons
from uqmob.executors import Executor
from uqmob.methods import make_method
from uqmob.pce.basis import number_of_terms
from uqmob.results import Result
from uqmob.runner import BOOKKEEPING, BatchTask, analysis_outputs, simulate_batch, study_run_context
from uqmob.store import RunCache, canonical_json, run_keys
from uqmob.study import Study, parse_study

#: Degree of the PCE regression that summarises the reference runs.
REFERENCE_ORDER = 6

QUANTITIES = ("mean_position_m", "std_x_rel", "std_y_rel", "semi_major_rel", "semi_minor_rel")


@dataclass(frozen=True)
class ConvergencePlan:
    """Which methods to run: budgets for MC/LHS, their replicates, PCE orders, reference size."""

    budgets: tuple[int, ...] = (12, 25, 50, 100, 200)
    replicates: int = 3
    orders: tuple[int, ...] = (1, 2, 3, 4)
    reference_samples: int = 2000


def convergence_methods(plan: ConvergencePlan, dimension: int) -> list[dict[str, Any]]:
    """The ``[[methods]]`` tables of the convergence study, each with its own seed.

    Examples
    --------
    >>> [m["name"] for m in convergence_methods(ConvergencePlan((10,), 1, (1,), 100), 2)]
    ['reference', 'mc-10-r0', 'lhs-10-r0', 'pce-order-1']
    """
    methods: list[dict[str, Any]] = [
        {"name": "reference", "kind": "monte-carlo", "samples": plan.reference_samples, "seed": 999_999}
    ]
    for n in plan.budgets:
        for r in range(plan.replicates):
            mc = {"name": f"mc-{n}-r{r}", "kind": "monte-carlo", "samples": n, "seed": 1000 * n + r}
            methods.append(mc)
            methods.append(
                {"name": f"lhs-{n}-r{r}", "kind": "latin-hypercube", "samples": n, "seed": 2000 * n + r}
            )
    for order in plan.orders:
        methods.append({"name": f"pce-order-{order}", "kind": "pce", "order": order, "design": "srsm"})
    for m in methods:
        if m["kind"] == "pce":
            m["samples"] = 2 * number_of_terms(dimension, m["order"])
    return methods


def convergence_study_text(
    study_path: Path, plan: ConvergencePlan, scenario: dict[str, Any] | None = None
) -> str:
    """The paper study's TOML with its methods replaced by the convergence methods."""
    data = tomllib.loads(study_path.read_text())
    data["study"]["name"] = data["study"]["name"] + "-convergence"
    data["methods"] = convergence_methods(plan, len(data["parameters"]))
    data["analysis"] = {"outputs": ["x", "y"], "ellipse_probabilities": [0.95]}
    if scenario:
        data["scenario"].update(scenario)
    return tomli_w.dumps(data)


def final_position_statistics(result: Result) -> dict[str, float]:
    """Final mean position, std of x and y, and 95% ellipse semi-axes of one method's result."""
    mean = result.mean().isel({TIME: -1})
    std = result.std().isel({TIME: -1})
    ellipse = result.ellipses("x", "y", (0.95,)).isel({TIME: -1, "probability": 0})
    return {
        "x": float(mean["x"]),
        "y": float(mean["y"]),
        "std_x": float(std["x"]),
        "std_y": float(std["y"]),
        "semi_major": float(ellipse["semi_major"]),
        "semi_minor": float(ellipse["semi_minor"]),
    }


def errors_against(stats: dict[str, float], ref: dict[str, float]) -> dict[str, float]:
    """Absolute error of the mean position [m]; relative errors of the spreads and semi-axes [1].

    Examples
    --------
    >>> ref = {"x": 1.0, "y": 0.0, "std_x": 1.0, "std_y": 2.0, "semi_major": 4.0, "semi_minor": 1.0}
    >>> errors_against({**ref, "x": 1.003, "std_y": 2.2}, ref)["mean_position_m"]
    0.003
    """
    return {
        "mean_position_m": round(math.hypot(stats["x"] - ref["x"], stats["y"] - ref["y"]), 12),
        "std_x_rel": abs(stats["std_x"] / ref["std_x"] - 1.0),
        "std_y_rel": abs(stats["std_y"] / ref["std_y"] - 1.0),
        "semi_major_rel": abs(stats["semi_major"] / ref["semi_major"] - 1.0),
        "semi_minor_rel": abs(stats["semi_minor"] / ref["semi_minor"] - 1.0),
    }


def method_family(name: str) -> tuple[str, int]:
    """('monte-carlo' | 'latin-hypercube' | 'pce order p', budget or order) from a method name."""
    if name.startswith("mc-"):
        return "monte-carlo", int(name.split("-")[1])
    if name.startswith("lhs-"):
        return "latin-hypercube", int(name.split("-")[1])
    return f"pce order {name.rsplit('-', 1)[1]}", 0


def simulate_pooled(
    study: Study, designs: dict[str, xr.Dataset], out_dir: Path, executor: Executor, batch_size: int
) -> dict[str, xr.Dataset]:
    """Run every method's design in large shared batches; return each method's runs.

    The convergence study has dozens of small methods; run one by one, each would be its own short
    batch and a vectorised backend would idle. Here the designs are pooled, the runs not yet in the
    run cache are simulated in batches of ``batch_size`` on ``executor``, and each method's runs are
    gathered back from the cache (so a rerun of ``make paper`` reuses them).
    """
    cache = RunCache(out_dir / "runs")
    context = study_run_context(study)  # as the runner keys them: options and scenario resolved
    keys = {name: run_keys(context, design) for name, design in designs.items()}
    done = cache.available(k for ks in keys.values() for k in ks)
    todo: dict[str, xr.Dataset] = {}
    for name, design in designs.items():
        for i, key in enumerate(keys[name]):
            if key not in done and key not in todo:
                todo[key] = design.isel({SAMPLE: [i]})
    if todo:
        pooled = xr.concat(list(todo.values()), dim=SAMPLE).assign_coords({SAMPLE: np.arange(len(todo))})
        todo_keys = list(todo)
        options = canonical_json(dict(study.backend_options))
        tasks = [
            BatchTask(
                study.backend,
                options,
                dict(study.scenario),
                pooled.isel({SAMPLE: slice(i, i + batch_size)}),
                tuple(todo_keys[i : i + batch_size]),
            )
            for i in range(0, len(todo_keys), batch_size)
        ]
        for _, outcome in executor.map(simulate_batch, tasks):
            cache.put(list(outcome.keys), outcome.outputs, outcome.compute_time_s)
    runs = {}
    for name in designs:
        gathered = cache.gather(keys[name])
        gathered[STATUS] = (
            SAMPLE,
            np.array(failure_reasons(gathered.drop_vars(list(BOOKKEEPING))), dtype=object),
        )
        runs[name] = analysis_outputs(study, gathered)
    return runs


def run_convergence(
    study_path: Path,
    out_dir: Path,
    executor: Executor,
    plan: ConvergencePlan,
    scenario: dict[str, Any] | None = None,
    batch_size: int = 250,
) -> xr.Dataset:
    """Run the convergence study of one case; RMS errors by family and number of runs.

    Returns a Dataset with dims ``family`` and ``runs`` and one variable per quantity in
    :data:`QUANTITIES` (NaN where a family has no method at that budget), plus
    ``reference_standard_error_m``: the standard error of the reference's mean position,
    the floor below which errors of the mean are not resolved.
    """
    text = convergence_study_text(study_path, plan, scenario)
    study = parse_study(text, source=f"{study_path.name} (convergence)", base_dir=study_path.parent)
    methods = study.make_methods()
    designs = {spec.name: methods[spec.name].design(spec.design_seed(study.seed)) for spec in study.methods}
    runs = simulate_pooled(study, designs, out_dir, executor, batch_size)
    results = {name: methods[name].analyze(designs[name], runs[name]) for name in designs}
    ref_result = results.pop("reference")
    # The plain sample statistics of the reference carry its own Monte Carlo noise (a standard
    # error of a few mm on the mean position), which would hide the errors we want to compare.
    # The same reference runs summarised by a high-order PCE regression are far more precise for
    # these smooth outputs; its leave-one-out error says how faithful it is.
    surrogate_ref = make_method(
        "pce",
        study.parameter_space(),
        order=REFERENCE_ORDER,
        design="monte-carlo",
        samples=plan.reference_samples,
    ).analyze(designs["reference"], runs["reference"])
    ref = final_position_statistics(surrogate_ref)
    sample_ref = final_position_statistics(ref_result)
    loo = surrogate_ref.loo_error().isel({TIME: -1})
    rows: dict[tuple[str, int], list[dict[str, float]]] = {}
    for name, result in results.items():
        family, _ = method_family(name)
        rows.setdefault((family, result.n_runs), []).append(
            errors_against(final_position_statistics(result), ref)
        )
    families = sorted({f for f, _ in rows}, key=lambda f: (f.startswith("pce"), f))
    budgets = sorted({n for _, n in rows})
    data = {q: np.full((len(families), len(budgets)), np.nan) for q in QUANTITIES}
    for (family, n), errs in rows.items():
        i, j = families.index(family), budgets.index(n)
        for q in QUANTITIES:
            data[q][i, j] = math.sqrt(np.mean([e[q] ** 2 for e in errs]))
    n_ref = ref_result.n_runs - ref_result.n_failed
    ds = xr.Dataset(
        {q: (("family", "runs"), v) for q, v in data.items()},
        coords={"family": families, "runs": budgets},
    )
    ds.attrs["reference_standard_error_m"] = math.hypot(ref["std_x"], ref["std_y"]) / math.sqrt(n_ref)
    ds.attrs["reference_order"] = REFERENCE_ORDER
    ds.attrs["reference_loo_error"] = max(float(loo["x"]), float(loo["y"]))
    ds.attrs["reference_sample_vs_pce_m"] = math.hypot(sample_ref["x"] - ref["x"], sample_ref["y"] - ref["y"])
    ds.attrs["reference_runs"] = n_ref
    ds.attrs["replicates"] = plan.replicates
    ds.attrs["total_runs"] = int(sum(d.sizes[SAMPLE] for d in designs.values()))
    ds.attrs["failed_runs"] = int(sum(r.n_failed for r in results.values()) + ref_result.n_failed)
    return ds


def runs_needed(
    ds: xr.Dataset, quantity: str, target: float, families: Sequence[str]
) -> dict[str, int | None]:
    """Fewest runs at which each family's RMS error of ``quantity`` is at most ``target``."""
    out: dict[str, int | None] = {}
    for family in families:
        if family not in ds["family"]:
            continue
        err = ds[quantity].sel(family=family)
        pairs = zip(ds["runs"].values, err.values, strict=True)
        ok = [int(n) for n, e in pairs if np.isfinite(e) and e <= target]
        out[family] = min(ok) if ok else None
    return out
