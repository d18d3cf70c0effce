"""The posterior as numbers, files and figures.

``DIR/posterior.json``::

    {"parameters": {name: {"mean", "std", "interval_95": [low, high], "units", "prior_mean", "prior_std"}},
     "correlation": {name: {name: rho}},
     "noise_std": {output: {"mean", "interval_95"}}        (inferred noise only)
     "diagnostics": {"steps", "walkers", "autocorrelation_time", "effective_sample_size", ...,
                     "surrogate": {...}, "warnings": [...]}}

``DIR/posterior.nc`` holds the draws (dim ``sample``, one variable per parameter in physical
units): a sample-defined input for a next study. Figures: ``corner.png``/``.pdf`` (pairwise
scatter and marginal histograms, prior marginals drawn for comparison), ``trace.png`` and
``predictive.png`` (observations with the prior and posterior 95 % model bands).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from uqmob.parameters import ParameterSpace
from uqmob.store import atomic_write_text, finite_or_none


def posterior_dataset(space: ParameterSpace, xi: np.ndarray) -> xr.Dataset:
    """Standard-space draws ``(n, d)`` as physical inputs, one variable per parameter."""
    ds = space.to_dataset(np.asarray(xi, dtype=float).T)
    ds.attrs["description"] = "posterior draws of a uqmob calibration"
    return ds


def summarize_posterior(space: ParameterSpace, draws: xr.Dataset) -> dict[str, Any]:
    """Mean, std, 95 % interval and prior moments per parameter, and the correlation matrix.

    Examples
    --------
    >>> space = ParameterSpace.from_mapping({"a": {"distribution": "normal", "mean": 0, "std": 1}})
    >>> draws = xr.Dataset({"a": ("sample", np.linspace(-1, 1, 101))})
    >>> s = summarize_posterior(space, draws)
    >>> round(s["parameters"]["a"]["mean"], 12), s["parameters"]["a"]["interval_95"]
    (0.0, [-0.95, 0.95])
    """
    names = list(space.names)
    matrix = np.stack([np.asarray(draws[n].values, dtype=float) for n in names])
    parameters = {}
    for name, row in zip(names, matrix, strict=True):
        prior = space[name].physical()
        low, high = np.quantile(row, [0.025, 0.975])
        parameters[name] = {
            "mean": float(row.mean()),
            "std": float(row.std(ddof=1)),
            "interval_95": [float(low), float(high)],
            "units": space[name].units,
            "prior_mean": float(prior.mom(1)),
            "prior_std": float(np.sqrt(prior.mom(2) - prior.mom(1) ** 2)),
            "prior_support": [float(b) for b in space[name].support],
        }
    rho = np.corrcoef(matrix) if len(names) > 1 else np.ones((1, 1))
    correlation = {a: {b: float(rho[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)}
    return {"parameters": parameters, "correlation": correlation}


def write_posterior(out: Path, summary: Mapping[str, Any], draws: xr.Dataset) -> None:
    """``posterior.json`` and ``posterior.nc`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "posterior.json", json.dumps(_json_safe(summary), indent=2) + "\n")
    draws.to_netcdf(out / "posterior.nc", engine="h5netcdf")


def _json_safe(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, float | np.floating):
        return finite_or_none(float(value))
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def plot_corner(space: ParameterSpace, draws: xr.Dataset, path: Path) -> list[Path]:
    """Pairwise scatter and marginal histograms of the draws, prior densities dashed; PNG and PDF."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(space.names)
    d = len(names)
    fig, axes = plt.subplots(d, d, figsize=(2.4 * d + 0.6, 2.4 * d + 0.4), squeeze=False)
    values = {n: np.asarray(draws[n].values, dtype=float) for n in names}
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            ax = axes[i, j]
            if j > i:
                ax.set_visible(False)
                continue
            if i == j:
                ax.hist(values[a], bins=40, density=True, color="#0072B2", alpha=0.75, label="posterior")
                low, high = np.quantile(values[a], [0.001, 0.999])
                grid = np.linspace(float(low), float(high), 200)
                ax.plot(grid, space[a].physical().pdf(grid), "--", color="#D55E00", label="prior")
                ax.set_yticks([])
                if i == 0:
                    ax.legend(fontsize=7, frameon=False)
            else:
                ax.plot(values[b], values[a], ",", color="#0072B2", alpha=0.4)
            if i == d - 1:
                units = f" [{space[b].units}]" if space[b].units else ""
                ax.set_xlabel(b.replace("_", " ") + units, fontsize=8)
            if j == 0 and i > 0:
                units = f" [{space[a].units}]" if space[a].units else ""
                ax.set_ylabel(a.replace("_", " ") + units, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    return _save(fig, path)


def plot_trace(names: list[str], chain: np.ndarray, path: Path) -> list[Path]:
    """Every walker's path per coordinate (``chain`` of shape ``(steps, walkers, dim)``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dim = chain.shape[2]
    fig, axes = plt.subplots(dim, 1, figsize=(6.5, 1.6 * dim + 0.5), sharex=True, squeeze=False)
    for k in range(dim):
        ax = axes[k, 0]
        ax.plot(chain[:, :, k], color="#0072B2", alpha=0.15, lw=0.5)
        ax.set_ylabel(names[k].replace("_", " "), fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("step", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_predictive(
    times: Mapping[str, np.ndarray],
    observed: Mapping[str, np.ndarray],
    prior_band: Mapping[str, np.ndarray],
    posterior_band: Mapping[str, np.ndarray],
    units: Mapping[str, str],
    path: Path,
    noise_std: Mapping[str, float] | None = None,
) -> list[Path]:
    """Observations (with their noise as error bars) and the prior and posterior 95 % bands of the
    model itself (the noise is not in the bands), one panel per output."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(observed)
    fig, axes = plt.subplots(len(names), 1, figsize=(6.5, 2.2 * len(names) + 0.4), squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        t = times[name]
        ax.fill_between(t, *prior_band[name], color="#E69F00", alpha=0.3, label="model, prior 95 %")
        ax.fill_between(t, *posterior_band[name], color="#0072B2", alpha=0.5, label="model, posterior 95 %")
        noise = noise_std.get(name) if noise_std else None
        ax.errorbar(
            t, observed[name], yerr=None if noise is None else 1.96 * noise, fmt="o", ms=3, color="black",
            elinewidth=0.8, capsize=1.5, label="observed" + ("" if noise is None else " +- 1.96 noise std"),
        )  # fmt: skip
        unit = f" [{units.get(name, '')}]" if units.get(name) else ""
        ax.set_ylabel(name.replace("_", " ") + unit, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, frameon=False)
    axes[-1, 0].set_xlabel("time [s]", fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig: Any, path: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for suffix in (".png", ".pdf"):
        target = path.with_suffix(suffix)
        fig.savefig(target, dpi=200)
        written.append(target)
    plt.close(fig)
    return written


def report_text(summary: Mapping[str, Any], study_name: str, data_source: str, figures: list[str]) -> str:
    """``report.md`` of a calibration: warnings first, the posterior against the prior, the
    correlation, how far to trust the chain and the surrogate, and the figures."""
    diagnostics = summary.get("diagnostics", {})
    lines = [f"# Calibration of `{study_name}`", ""]
    warnings = list(diagnostics.get("warnings", []))
    if warnings:
        lines += ["**Warnings** (numbers below are less certain than they look):", ""]
        lines += [f"- {w}" for w in warnings] + [""]
    lines += [
        f"Observations: `{data_source}` ({diagnostics.get('observations', '?')} values). "
        "Posterior draws: `posterior.nc`; every number below: `posterior.json`.",
        "",
        "## Posterior against prior",
        "",
        "| input | units | prior mean | prior std | posterior mean | posterior std | 95 % interval "
        "| std ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, p in summary["parameters"].items():
        low, high = p["interval_95"]
        ratio = p["std"] / p["prior_std"] if p["prior_std"] else float("nan")
        lines.append(
            f"| {name} | {p['units']} | {p['prior_mean']:.5g} | {p['prior_std']:.4g} | {p['mean']:.5g} | "
            f"{p['std']:.4g} | {low:.5g} to {high:.5g} | {ratio:.2f} |"
        )
    names = list(summary["parameters"])
    if len(names) > 1:
        lines += [
            "",
            "Posterior correlation (read it before the intervals one by one: inputs that trade off are "
            "known together better than apart):",
            "",
            "| | " + " | ".join(names) + " |",
            "|---|" + "---|" * len(names),
        ]
        for a in names:
            lines.append(
                f"| {a} | " + " | ".join(f"{summary['correlation'][a][b]:.3f}" for b in names) + " |"
            )
    if "noise_std" in summary:
        lines += ["", "Inferred noise standard deviations:", ""]
        for name, s in summary["noise_std"].items():
            lines.append(
                f"- {name}: {s['mean']:.4g} (95 %: {s['interval_95'][0]:.4g} to {s['interval_95'][1]:.4g})"
            )
    surrogate = diagnostics.get("surrogate", {})
    nan = float("nan")
    acceptance = diagnostics.get("acceptance_fraction", nan)
    converged = "yes" if diagnostics.get("converged") else "**no**"
    tau = ", ".join(f"{t:.0f}" for t in diagnostics.get("autocorrelation_time", []))
    ess = ", ".join(f"{e:.0f}" for e in diagnostics.get("effective_sample_size", []))
    lines += [
        "",
        "## How far to trust it",
        "",
        f"- Chain: {diagnostics.get('steps')} steps x {diagnostics.get('walkers')} walkers, autocorrelation "
        f"times {tau} steps (target: {diagnostics.get('target_autocorrelation_times', 50):g} of them), "
        f"effective sample sizes {ess}, acceptance {acceptance:.2f}, converged: {converged}.",
        f"- Surrogate: degree {surrogate.get('order')}, fitted on {surrogate.get('local_runs')} runs near "
        f"the posterior ({surrogate.get('prior_runs')} prior and {surrogate.get('refine_runs')} refined "
        f"runs made); largest relative LOO error {surrogate.get('loo_error_max', nan):.2g} "
        f"(RMS {surrogate.get('loo_rmse_max', nan):.2g} in the output's units, added to the noise).",
    ]
    if "check_max_error_noise_std" in surrogate:
        lines.append(
            f"- The true model rerun at {surrogate['check_runs']} posterior draws: the surrogate is off by "
            f"at most {surrogate['check_max_error_noise_std']:.2g} noise standard deviations "
            f"(RMS {surrogate['check_rms_error_noise_std']:.2g})."
        )
    lines += ["", "## Figures", ""] + [f"![{Path(f).stem}]({f})" for f in figures] + [""]
    return "\n".join(lines)
