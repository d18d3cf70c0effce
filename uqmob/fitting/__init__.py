"""Surrogates fitted to runs that already exist (``uqmob fit STUDY.toml --runs FILE --out DIR``).

- :mod:`uqmob.fitting.runs`: read a CSV (scalar outputs) or netCDF file (outputs over ``time``)
  of inputs and outputs, checked against the study's parameters and units;
- :mod:`uqmob.fitting.fit`: fit every surrogate method of the study (``pce``, ``kriging``) to
  them and write the same results, summary and report as ``uqmob run``.
"""

from uqmob.fitting.fit import fit_study
from uqmob.fitting.runs import read_runs

__all__ = ["fit_study", "read_runs"]
