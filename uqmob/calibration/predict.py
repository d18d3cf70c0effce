"""Predict the next drive with the posterior: the same study run with the prior and with the posterior.

The posterior enters the next study as inputs given as draws (``[parameters_from_samples]`` on
``DIR/posterior.nc``, :mod:`uqmob.sampled_inputs`): Monte Carlo runs the posterior draws
themselves, so their dependence and skewness are kept exactly; the other methods see them through
kernel-density marginals in a fitted Gaussian copula. A calibration kept in memory (no ``DIR``)
has no draws file: its posterior enters as each calibrated input a normal with the posterior's
mean and standard deviation, tied by a Gaussian copula with the posterior's correlation matrix
(:mod:`uqmob.dependence`), exact for a Gaussian posterior and a moment-matched approximation
otherwise. Inputs of the next study that were not calibrated keep their own definitions;
calibrated inputs the next study does not have are left out.

Both runs go to ``DIR/predict-prior`` and ``DIR/predict-posterior`` (each a complete study
folder with its summary and report) and ``DIR/predict/compare.md`` sets them side by side.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from uqmob.calibration.workflow import CalibrationResult


def posterior_study_dict(next_study: Any, result: CalibrationResult) -> dict[str, Any]:
    """The next study's tables with the calibrated inputs replaced by the posterior (see the module)."""
    data = tomllib.loads(next_study.text)
    posterior = result.posterior_parameters()
    parameters = dict(data.get("parameters", {}))
    calibrated = [name for name in parameters if name in posterior]
    draws = result.out / "posterior.nc" if result.out is not None else None
    if draws is not None and draws.is_file() and calibrated:
        if "parameters_from_samples" in data:
            from uqmob.errors import UserInputError

            raise UserInputError(
                f"{next_study.source}: [parameters_from_samples]: the study already draws inputs from a "
                "file; a prediction with the posterior draws from posterior.nc: remove the table"
            )
        for name in calibrated:
            del parameters[name]
        data["parameters"] = parameters
        data["parameters_from_samples"] = {"file": str(draws.resolve()), "parameters": calibrated}
        _without_calibrated_pairs(data, calibrated, str(next_study.source))
        _rename(data)
        return data
    for name in calibrated:
        units = parameters[name].get("units") if isinstance(parameters[name], dict) else None
        parameters[name] = {**posterior[name], **({"units": units} if units else {})}
    data["parameters"] = parameters
    rho = result.summary["correlation"]
    pairs = [
        {"pair": [a, b], "rho": float(rho[a][b])}
        for i, a in enumerate(calibrated)
        for b in calibrated[i + 1 :]
        if abs(float(rho[a][b])) > 1e-12
    ]
    if pairs:
        if "correlation" in data:
            from uqmob.errors import UserInputError

            raise UserInputError(
                f"{next_study.source}: [correlation]: the study already correlates its inputs; a prediction "
                "with the posterior replaces them: remove [correlation] from the next study"
            )
        data["correlation"] = {"pairs": pairs}
    _rename(data)
    return data


def _without_calibrated_pairs(data: dict[str, Any], calibrated: list[str], source: str) -> None:
    """The next study's ``[correlation]`` without the pairs of calibrated inputs (the posterior draws
    carry their dependence); a pair tying a calibrated input to another cannot be kept: refused."""
    table = data.get("correlation")
    if not isinstance(table, dict) or not isinstance(table.get("pairs"), list):
        if table is not None and any(name in str(table) for name in calibrated):
            from uqmob.errors import UserInputError

            raise UserInputError(
                f"{source}: [correlation]: correlates calibrated inputs; a prediction with the posterior "
                "draws them from posterior.nc with their own dependence: give [correlation] as pairs of "
                "the other inputs, or remove it"
            )
        return
    kept = []
    for pair in table["pairs"]:
        names = pair.get("pair", []) if isinstance(pair, dict) else []
        touched = [n for n in names if n in calibrated]
        if touched and len(touched) < len(names):
            from uqmob.errors import UserInputError

            raise UserInputError(
                f"{source}: [correlation].pairs: {names!r} ties calibrated {touched[0]!r} to an input the "
                "calibration did not touch; the posterior draws cannot carry that dependence: remove the pair"
            )
        if not touched:
            kept.append(pair)
    if kept:
        data["correlation"] = {**table, "pairs": kept}
    else:
        del data["correlation"]


def _rename(data: dict[str, Any]) -> None:
    study = dict(data.get("study", {}))
    study["name"] = f"{study.get('name', 'next')}-posterior"
    data["study"] = study


def predict(
    next_study: Any, result: CalibrationResult, out: str | Path, executor: Any = None
) -> dict[str, Path]:
    """Run ``next_study`` with its prior and with the posterior, and compare them; the folders written."""
    from uqmob.api import load_study, run
    from uqmob.report.compare import write_comparison

    out = Path(out)
    prior_dir, posterior_dir = out / "predict-prior", out / "predict-posterior"
    run(next_study, out=prior_dir, executor=executor or "serial")
    with_posterior = load_study(
        posterior_study_dict(next_study, result),
        source=f"{next_study.source} (with the posterior of {out})",
        base_dir=Path(str(next_study.source)).parent,
    )
    run(with_posterior, out=posterior_dir, executor=executor or "serial")
    comparison = write_comparison([prior_dir, posterior_dir], out / "predict")
    return {"prior": prior_dir, "posterior": posterior_dir, "comparison": Path(comparison)}
