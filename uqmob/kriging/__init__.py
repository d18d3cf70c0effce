"""Kriging (Gaussian-process regression) surrogates: method kind ``kriging``.

- :mod:`uqmob.kriging.gp`: one scikit-learn ``GaussianProcessRegressor`` per output component,
  inputs scaled, a constant or linear trend, and the closed-form leave-one-out residuals;
- :mod:`uqmob.kriging.basis`: the reduced output basis of a time series (principal components);
- :mod:`uqmob.kriging.method`: the method and its result (statistics, ellipses and Sobol indices by
  sampling the surrogate; predictive variance; LOO error).
"""
