"""``calibrate``: from a study (the prior) and observations to the posterior of the inputs.

1. **Prior design**: a Latin hypercube of ``runs`` points over the prior (default three times the
   surrogate's terms), run through the backend like any study's runs (same run cache and executors).
2. **Global surrogate** of every observed value (:mod:`~uqmob.calibration.forward`), its LOO error
   added to the likelihood's variance.
3. **First posterior**: a shorter chain (20 autocorrelation times at most) on that surrogate.
4. **Refinement**: a second Latin hypercube of ``refine_runs`` points drawn on the first posterior
   (its mean and twice its standard deviations, correlations kept: ``xi = m + 2 L z``), run, and a
   *local* surrogate fitted on the runs in that region (``|z| <= 4``), so it is accurate where the
   posterior is.
5. **Posterior**: the full chain on the local surrogate, to ``autocorrelation_times`` times.
6. **Check on the true model**: the backend rerun at ``check_runs`` posterior draws; the
   surrogate's error there, relative to the noise, is reported (and warned about above 0.5 noise
   standard deviations: the posterior then leans on a surrogate that is not good enough).

The posterior predictive bands (prior and posterior 95 % of the model at the observed times)
come from the surrogates sampled at 2000 prior and posterior draws.
"""

from __future__ import annotations

import math
import tempfile
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from uqmob.calibration.forward import ObservedSurrogate, fit_observed_surrogate, local_space
from uqmob.calibration.likelihood import LogPosterior, noise_bounds
from uqmob.calibration.observations import Observations
from uqmob.calibration.posterior import (
    plot_corner,
    plot_predictive,
    plot_trace,
    posterior_dataset,
    report_text,
    summarize_posterior,
    write_posterior,
)
from uqmob.calibration.sampling import EnsembleDraws, sample_posterior
from uqmob.calibration.settings import CalibrationSettings, calibration_settings
from uqmob.contract import OK, SAMPLE, STATUS
from uqmob.design_runs import FolderDesignRunner as _DesignRunner  # calibrate's designs
from uqmob.designs import make_design
from uqmob.errors import SimulationError, UserInputError
from uqmob.executors import Executor, SerialExecutor
from uqmob.parameters import ParameterSpace
from uqmob.pce.basis import number_of_terms
from uqmob.store import atomic_write_text

#: The refined design spans the first posterior's mean +- this many of its standard deviations.
REFINE_INFLATION = 2.0
#: Runs of the refined design farther than this from the first posterior (in its local
#: coordinates) are not used by the local surrogate.
LOCAL_RADIUS = 4.0
#: Draws used for the predictive bands.
BAND_DRAWS = 2000
#: A surrogate error at the posterior draws above this many noise standard deviations is warned about.
SURROGATE_WARNING = 0.5


@dataclass
class CalibrationResult:
    """What :func:`calibrate` found.

    Attributes
    ----------
    summary
        The content of ``posterior.json``.
    draws
        Posterior draws of the inputs in physical units (dim ``sample``).
    surrogate
        The local surrogate the final chain ran on.
    chain
        ``(steps, walkers, dim)`` the final chain, burn-in included (for trace plots).
    warnings
        Everything that makes the numbers less trustworthy than they look.
    out
        The folder written, or None.
    """

    summary: dict[str, Any]
    draws: xr.Dataset
    surrogate: ObservedSurrogate
    chain: np.ndarray
    warnings: list[str] = field(default_factory=list)
    out: Path | None = None

    def posterior_parameters(self) -> dict[str, dict[str, Any]]:
        """Each input's posterior as a ``[parameters]`` definition for a next study.

        A normal with the posterior's mean and standard deviation, truncated to the prior's support
        where the prior is bounded (a uniform, beta or truncated normal, or a lognormal's ``x > 0``):
        the posterior can put no mass where the prior has none, and a normal near a bound would.
        """
        definitions: dict[str, dict[str, Any]] = {}
        for name, p in self.summary["parameters"].items():
            lower, upper = p.get("prior_support", [-math.inf, math.inf])
            lower = -math.inf if lower is None else lower
            upper = math.inf if upper is None else upper
            if math.isfinite(lower) or math.isfinite(upper):
                definitions[name] = {
                    "distribution": "truncated-normal", "mean": p["mean"], "std": p["std"],
                    "lower": lower, "upper": upper,
                }  # fmt: skip
            else:
                definitions[name] = {"distribution": "normal", "mean": p["mean"], "std": p["std"]}
        return definitions


def study_calibration_table(study: Any) -> Mapping[str, Any]:
    """The ``[calibration]`` table of a study's text (empty when it has none)."""
    table = tomllib.loads(study.text).get("calibration", {})
    return table if isinstance(table, Mapping) else {}


def calibrate(
    study: Any,
    observations: Observations,
    *,
    settings: CalibrationSettings | Mapping[str, Any] | None = None,
    out: str | Path | None = None,
    executor: Executor | None = None,
    check_runs: int = 32,
) -> CalibrationResult:
    """Calibrate ``study``'s uncertain inputs on ``observations``; see the module docstring.

    Parameters
    ----------
    study
        A validated :class:`uqmob.study.Study`: its ``[parameters]`` are the prior, its backend and
        scenario the model.
    observations
        From :func:`uqmob.calibration.read_observations`.
    settings
        The ``[calibration]`` table (checked), or its checked form; default: the study's own.
    out
        Folder for ``posterior.json``, ``posterior.nc``, the figures and the run cache; None
        keeps the runs in a temporary folder and writes nothing else.
    executor
        Where the model runs; serial by default.
    check_runs
        Posterior draws at which the true model is rerun to check the surrogate (0: none).
    """
    if not isinstance(settings, CalibrationSettings):
        table = settings if settings is not None else study_calibration_table(study)
        settings = calibration_settings(table, where=str(study.source))
    space: ParameterSpace = study.parameter_space()
    seed = settings.seed if settings.seed is not None else int(study.seed)
    executor = executor or SerialExecutor()
    folder = Path(out) if out is not None else None
    with tempfile.TemporaryDirectory(prefix="uqmob-calibration-") as scratch:
        runs_dir = (folder / "runs") if folder is not None else Path(scratch) / "runs"
        runner = _DesignRunner(study, executor, runs_dir)
        return _calibrate(study, space, observations, settings, seed, runner, folder, check_runs)


def _calibrate(
    study: Any,
    space: ParameterSpace,
    observations: Observations,
    settings: CalibrationSettings,
    seed: int,
    runner: _DesignRunner,
    folder: Path | None,
    check_runs: int,
) -> CalibrationResult:
    d = space.dimension
    warnings: list[str] = []
    n_prior = settings.runs or 3 * number_of_terms(d, settings.order)
    prior_design = make_design("latin-hypercube", space, n_prior, seed)
    prior_runs = runner.run(prior_design)
    observations.check_against(prior_runs)
    observed = observations.values
    output_names = list(observations.outputs)
    output_index = np.array([output_names.index(str(n)) for n in observations.output_of_each])
    noise_std = _noise_array(settings, output_names, str(study.source))

    xi1, y1 = _successful(space, prior_design, prior_runs, observations, warnings, "prior design")
    global_surrogate = fit_observed_surrogate(space, xi1, y1, settings.order)
    bounds = noise_bounds(observed, output_index) if noise_std is None else None
    first = sample_posterior(
        _posterior(space, global_surrogate, observed, output_index, noise_std, bounds),
        _start(d, bounds),
        walkers=settings.walkers,
        max_steps=max(settings.max_steps // 2, 1000),
        target=min(settings.autocorrelation_times, 20.0),
        seed=seed + 1,
    )

    # the refined design: a Latin hypercube in the first posterior's local coordinates
    xi_first = first.samples[:, :d]
    centre = xi_first.mean(axis=0)
    cholesky = np.linalg.cholesky(np.atleast_2d(np.cov(xi_first.T)) + 1e-12 * np.eye(d)) * REFINE_INFLATION
    n_refine = settings.refine_runs or n_prior
    z = space_to_array(make_design("latin-hypercube", local_space(d), n_refine, seed + 2), d)
    xi2 = _inside_support(space, centre[:, None] + cholesky @ z)
    refine_design = space.to_dataset(xi2)
    refine_runs = runner.run(refine_design)
    xi2_ok, y2 = _successful(space, refine_design, refine_runs, observations, warnings, "refined design")
    xi_all = np.concatenate([xi1, xi2_ok], axis=1)
    y_all = np.concatenate([y1, y2], axis=0)
    import scipy.linalg

    local = scipy.linalg.solve_triangular(cholesky, xi_all - centre[:, None], lower=True)
    near = np.sqrt((local**2).sum(axis=0)) <= LOCAL_RADIUS
    surrogate = fit_observed_surrogate(space, xi_all[:, near], y_all[near], settings.order, centre, cholesky)

    final = sample_posterior(
        _posterior(space, surrogate, observed, output_index, noise_std, bounds),
        _start(d, bounds, centre, first.samples),
        walkers=settings.walkers,
        max_steps=settings.max_steps,
        target=settings.autocorrelation_times,
        seed=seed + 3,
    )
    if first.warning:
        warnings.append(f"first posterior (before refinement): {first.warning}")
    if final.warning:
        warnings.append(final.warning)

    draws = posterior_dataset(space, final.samples[:, :d])
    summary = summarize_posterior(space, draws)
    if noise_std is None:
        sigma = np.exp(final.samples[:, d:])
        summary["noise_std"] = {
            name: {
                "mean": float(sigma[:, k].mean()),
                "interval_95": np.quantile(sigma[:, k], [0.025, 0.975]).tolist(),
            }
            for k, name in enumerate(output_names)
        }
    rng = np.random.default_rng(seed + 4)
    check = _true_model_check(
        space, runner, surrogate, final, observations, noise_std, output_index, check_runs, rng, warnings
    )
    summary["diagnostics"] = {
        **final.diagnostics,
        "coordinates": [*space.names, *(f"log_noise_std_{n}" for n in output_names if noise_std is None)],
        "observations": int(observed.size),
        "surrogate": {
            "order": surrogate.order,
            "prior_runs": int(n_prior),
            "refine_runs": int(n_refine),
            "local_runs": int(near.sum()),
            "loo_error_max": float(np.max(surrogate.loo_error)),
            "loo_rmse_max": float(np.sqrt(np.max(surrogate.loo_mse))),
            "global_loo_error_max": float(np.max(global_surrogate.loo_error)),
            **check,
        },
        "first_chain": first.diagnostics,
        "warnings": warnings,
    }
    result = CalibrationResult(summary, draws, surrogate, final.chain, warnings, folder)
    if folder is not None:
        _write(folder, study.name, space, result, observations, global_surrogate, rng, settings.noise_std)
    return result


def space_to_array(design: xr.Dataset, d: int) -> np.ndarray:
    """The ``(d, n)`` values of a design over :func:`local_space` (its physical values are ``z``)."""
    return np.stack([np.asarray(design[f"z_{i + 1}"].values, dtype=float) for i in range(d)])


def _inside_support(space: ParameterSpace, xi: np.ndarray) -> np.ndarray:
    """Standard points moved just inside each bounded standard variable's support."""
    out = xi.copy()
    for i, parameter in enumerate(space.parameters):
        if parameter.distribution in ("normal", "lognormal"):
            continue  # unbounded standard normal
        lo, hi = float(np.ravel(parameter.standard.lower)[0]), float(np.ravel(parameter.standard.upper)[0])
        out[i] = np.clip(out[i], lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
    return out


def _successful(
    space: ParameterSpace,
    design: xr.Dataset,
    runs: xr.Dataset,
    observations: Observations,
    warnings: list[str],
    what: str,
) -> tuple[np.ndarray, np.ndarray]:
    """Standard points ``(d, n_ok)`` and observed model values ``(n_ok, m)`` of the successful runs."""
    ok = np.asarray(runs[STATUS].values == OK)
    if not ok.all():
        reasons = sorted(set(np.asarray(runs[STATUS].values[~ok], dtype=str)))
        warnings.append(
            f"{what}: {int((~ok).sum())} of {ok.size} runs failed and were left out ({reasons[0]})"
        )
    if ok.sum() < 3:
        raise SimulationError(f"calibration: only {int(ok.sum())} runs of the {what} succeeded")
    xi = space.to_standard(design.isel({SAMPLE: np.flatnonzero(ok)}))
    values = observations.model_values(runs.isel({SAMPLE: np.flatnonzero(ok)}))
    return xi, values


def _noise_array(settings: CalibrationSettings, outputs: list[str], where: str) -> np.ndarray | None:
    if settings.noise_std is None:
        return None
    missing = [n for n in outputs if n not in settings.noise_std]
    extra = [n for n in settings.noise_std if n not in outputs]
    problems = [f"{where}: [calibration].noise_std: no value for the observed output {n!r}" for n in missing]
    problems += [
        f"{where}: [calibration].noise_std.{n}: {n!r} is not observed (observed: {', '.join(outputs)})"
        for n in extra
    ]
    if problems:
        raise UserInputError("\n".join(problems))
    return np.array([settings.noise_std[n] for n in outputs])


def _posterior(
    space: ParameterSpace,
    surrogate: ObservedSurrogate,
    observed: np.ndarray,
    output_index: np.ndarray,
    noise_std: np.ndarray | None,
    bounds: np.ndarray | None,
) -> LogPosterior:
    return LogPosterior(space, surrogate, observed, output_index, noise_std, surrogate.loo_mse, bounds)


def _start(
    d: int, bounds: np.ndarray | None, centre: np.ndarray | None = None, previous: np.ndarray | None = None
) -> np.ndarray:
    if previous is not None:
        return previous.mean(axis=0)
    start = np.zeros(d) if centre is None else centre
    if bounds is None:
        return start
    return np.concatenate([start, bounds.mean(axis=1)])


def _true_model_check(
    space: ParameterSpace,
    runner: _DesignRunner,
    surrogate: ObservedSurrogate,
    final: EnsembleDraws,
    observations: Observations,
    noise_std: np.ndarray | None,
    output_index: np.ndarray,
    check_runs: int,
    rng: np.random.Generator,
    warnings: list[str],
) -> dict[str, Any]:
    """Rerun the model at posterior draws; the surrogate's error there, in noise standard deviations."""
    if check_runs <= 0:
        return {}
    d = space.dimension
    pick = rng.choice(final.samples.shape[0], size=min(check_runs, final.samples.shape[0]), replace=False)
    xi = final.samples[pick, :d]
    runs = runner.run(space.to_dataset(xi.T))
    ok = np.asarray(runs[STATUS].values == OK)
    if not ok.any():
        warnings.append("surrogate check: every rerun of the true model at posterior draws failed")
        return {"check_runs": int(pick.size), "check_failed": int(pick.size)}
    true = observations.model_values(runs.isel({SAMPLE: np.flatnonzero(ok)}))
    predicted = surrogate(xi[ok])
    if noise_std is not None:
        sigma = noise_std[output_index]
    else:
        sigma = np.exp(final.samples[pick[ok], d:]).mean(axis=0)[output_index]
    error = np.abs(true - predicted) / sigma
    worst = float(error.max())
    if worst > SURROGATE_WARNING:
        warnings.append(
            f"surrogate check: at {int(ok.sum())} posterior draws the surrogate is off the true model by up "
            f"to {worst:.2f} noise standard deviations (RMS {float(np.sqrt((error**2).mean())):.2f}): raise "
            "[calibration].order or refine_runs"
        )
    return {
        "check_runs": int(pick.size),
        "check_failed": int((~ok).sum()),
        "check_max_error_noise_std": worst,
        "check_rms_error_noise_std": float(np.sqrt((error**2).mean())),
    }


def _write(
    folder: Path,
    study_name: str,
    space: ParameterSpace,
    result: CalibrationResult,
    observations: Observations,
    prior_surrogate: ObservedSurrogate,
    rng: np.random.Generator,
    settings_noise: Mapping[str, float] | None,
) -> None:
    write_posterior(folder, result.summary, result.draws)
    figures = folder / "figures"
    plot_corner(space, result.draws, figures / "corner")
    if result.chain.size:
        plot_trace(list(result.summary["diagnostics"]["coordinates"]), result.chain, figures / "trace")
    # predictive bands: the surrogates at prior draws and at posterior draws
    prior_xi = space.to_standard(make_design("monte-carlo", space, BAND_DRAWS, int(rng.integers(2**31))))
    prior_values = prior_surrogate(prior_xi.T)
    pick = rng.choice(
        result.draws.sizes[SAMPLE], size=min(BAND_DRAWS, result.draws.sizes[SAMPLE]), replace=False
    )
    posterior_values = result.surrogate(space.to_standard(result.draws.isel({SAMPLE: pick})).T)
    names = observations.output_of_each
    times, observed, prior_band, posterior_band, units = {}, {}, {}, {}, {}
    time_of_each = observations.time_of_each
    for name in observations.outputs:
        where = names == name
        times[name] = time_of_each[where]
        observed[name] = observations.values[where]
        prior_band[name] = np.quantile(prior_values[:, where], [0.025, 0.975], axis=0)
        posterior_band[name] = np.quantile(posterior_values[:, where], [0.025, 0.975], axis=0)
        units[name] = str(observations.data[name].attrs.get("units", ""))
    noise = result.summary.get("noise_std")
    noise_std = (
        {k: float(v["mean"]) for k, v in noise.items()} if isinstance(noise, Mapping) else settings_noise
    )
    plot_predictive(times, observed, prior_band, posterior_band, units, figures / "predictive", noise_std)
    shown = ["figures/corner.png", "figures/predictive.png"] + (
        ["figures/trace.png"] if result.chain.size else []
    )
    text = report_text(result.summary, str(study_name), observations.source, shown)
    atomic_write_text(folder / "report.md", text)
