"""Sobol sensitivity beyond first and total indices of a PCE.

- :mod:`uqmob.sensitivity.saltelli`: Saltelli's design and the (centred) Saltelli 2010 / Jansen
  estimators (method kind ``sobol-sampling``, :mod:`uqmob.sensitivity.method`; ``kriging`` applies
  the same estimators to its predictor);
- :mod:`uqmob.sensitivity.bootstrap`: percentile bootstrap intervals, and the refit-per-resample
  bootstrap of a PCE's indices;
- :mod:`uqmob.sensitivity.pce_result`: the PCE result with second-order, closed and interval
  indices (:class:`~uqmob.sensitivity.pce_result.PCESensitivityResult`);
- :mod:`uqmob.sensitivity.final`: the last time step's columns and the ``summary.json`` form.
"""
