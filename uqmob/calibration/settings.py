"""The ``[calibration]`` table of a study: the noise model, the surrogate's budget and the chain.

.. code-block:: toml

    [calibration]
    noise_std = {x = 0.01, y = 0.01}   # per observed output, in its units; or "infer"
    order = 3                          # degree of the surrogate (total degree, Hermite/Legendre/...)
    runs = 30                          # model runs of the first (prior) design; default 3 x terms
    refine_runs = 30                   # runs of the second design, drawn on the first posterior
    walkers = 32                       # ensemble size of the sampler
    max_steps = 20000                  # longest chain per walker
    autocorrelation_times = 50         # chain length wanted, in integrated autocorrelation times

With ``noise_std = "infer"`` each observed output's noise standard deviation is a parameter of
its own, with a prior uniform in its logarithm (Jeffreys) between 10^-6 and 10 times the spread of
that output's observations.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from uqmob.contract import is_real_number
from uqmob.errors import UserInputError, did_you_mean

KEYS = ("noise_std", "order", "runs", "refine_runs", "walkers", "max_steps", "autocorrelation_times", "seed")


@dataclass(frozen=True)
class CalibrationSettings:
    """The checked ``[calibration]`` table; see the module docstring.

    Examples
    --------
    >>> calibration_settings({"noise_std": {"x": 0.01}}).noise_std
    {'x': 0.01}
    >>> calibration_settings({"noise_std": "infer", "order": 0}, where="s.toml")
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: s.toml: [calibration].order = 0: must be an integer >= 1
    """

    noise_std: Mapping[str, float] | None = field(default=None)
    order: int = 3
    runs: int | None = None
    refine_runs: int | None = None
    walkers: int = 32
    max_steps: int = 20000
    autocorrelation_times: float = 50.0
    seed: int | None = None

    @property
    def infer_noise(self) -> bool:
        return self.noise_std is None


def _integer(value: Any, low: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


def calibration_settings(table: Mapping[str, Any] | None, where: str = "<study>") -> CalibrationSettings:
    """Check a ``[calibration]`` table (every problem at once) and fill in the defaults."""
    table = dict(table or {})
    problems = calibration_problems(table, where)
    if problems:
        raise UserInputError("\n".join(problems))
    defaults = CalibrationSettings()
    noise = table["noise_std"]
    return CalibrationSettings(
        noise_std=None if isinstance(noise, str) else {str(k): float(v) for k, v in noise.items()},
        order=table.get("order", defaults.order),
        runs=table.get("runs"),
        refine_runs=table.get("refine_runs"),
        walkers=table.get("walkers", defaults.walkers),
        max_steps=table.get("max_steps", defaults.max_steps),
        autocorrelation_times=float(table.get("autocorrelation_times", defaults.autocorrelation_times)),
        seed=table.get("seed"),
    )


def calibration_problems(table: Mapping[str, Any], where: str = "<study>") -> list[str]:
    """Every problem of a ``[calibration]`` table, one line each (``uqmob validate`` reports them).

    Examples
    --------
    >>> for line in calibration_problems({"noise_std": {"x": -1}, "walker": 8}, "s.toml"):
    ...     print(line.split("; ")[0])
    s.toml: [calibration].walker: unknown key (did you mean 'walkers'?)
    s.toml: [calibration].noise_std.x = -1: must be a number > 0
    """
    here = f"{where}: [calibration]"
    problems = []
    for key in table:
        if key not in KEYS:
            problems.append(f"{here}.{key}: unknown key{did_you_mean(key, KEYS)}; allowed: {', '.join(KEYS)}")
    if "noise_std" not in table:
        problems.append(
            f"{here}.noise_std: missing; give the observations' noise standard deviation per output, "
            'e.g. noise_std = {x = 0.01, y = 0.01}, or noise_std = "infer"'
        )
    noise = table.get("noise_std")
    if isinstance(noise, str):
        if noise != "infer":
            problems.append(f'{here}.noise_std = {noise!r}: a table of numbers per output, or "infer"')
    elif isinstance(noise, Mapping):
        for name, value in noise.items():
            if not is_real_number(value) or not float(value) > 0:
                problems.append(f"{here}.noise_std.{name} = {value!r}: must be a number > 0")
        if not noise:
            problems.append(f"{here}.noise_std: empty; name every observed output")
    elif "noise_std" in table:
        problems.append(f'{here}.noise_std = {noise!r}: a table of numbers per output, or "infer"')
    lows = {"order": 1, "runs": 2, "refine_runs": 2, "walkers": 4, "max_steps": 100, "seed": 0}
    for key, low in lows.items():
        if key in table and not _integer(table[key], low):
            problems.append(f"{here}.{key} = {table[key]!r}: must be an integer >= {low}")
    if "walkers" in table and _integer(table["walkers"], 4) and table["walkers"] % 2:
        problems.append(f"{here}.walkers = {table['walkers']}: must be even (the sampler updates two halves)")
    if "autocorrelation_times" in table:
        value = table["autocorrelation_times"]
        if not is_real_number(value) or not float(value) >= 1:
            problems.append(f"{here}.autocorrelation_times = {value!r}: must be a number >= 1")
    return problems
