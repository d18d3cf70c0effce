"""Bayesian calibration: what a drive so far says about the uncertain inputs.

The study's ``[parameters]`` are the prior; observations of some outputs over time (a CSV or
netCDF of telemetry) give a Gaussian likelihood; a PCE surrogate of the observed time series,
refined once on the posterior region, stands in for the model; an affine-invariant ensemble
sampler (emcee) draws the posterior. Each module answers one question:

- :mod:`~uqmob.calibration.observations` -- what was observed (reading and checking files);
- :mod:`~uqmob.calibration.settings` -- the ``[calibration]`` table (noise, budget, chain);
- :mod:`~uqmob.calibration.forward` -- the surrogate of the observed outputs and its error;
- :mod:`~uqmob.calibration.likelihood` -- the log posterior in the inputs' standard space;
- :mod:`~uqmob.calibration.sampling` -- the ensemble sampler and its convergence diagnostics;
- :mod:`~uqmob.calibration.posterior` -- the posterior summary, its files and its figures;
- :mod:`~uqmob.calibration.workflow` -- :func:`calibrate`, where they meet.
"""

from uqmob.calibration.observations import Observations, read_observations
from uqmob.calibration.settings import CalibrationSettings, calibration_problems, calibration_settings
from uqmob.calibration.workflow import CalibrationResult, calibrate

__all__ = [
    "CalibrationResult",
    "CalibrationSettings",
    "Observations",
    "calibrate",
    "calibration_problems",
    "calibration_settings",
    "read_observations",
]
