"""Analytic test backends with known moments and Sobol indices (for tests, demos and tutorials)."""
