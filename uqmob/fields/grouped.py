"""Sobol indices grouped per random field, from a PCE result; the fields' entries of summary.json.

A field with ``m`` KL modes enters the expansion as ``m`` parameters ``NAME_mode_k``
(:func:`uqmob.fields.random_field.field_groups` gathers them); the group's total index is the
share of the variance in every term touching one of its modes
(:func:`uqmob.pce.groups.group_total_indices`), not the sum of the modes' totals.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from uqmob.fields.random_field import field_groups
from uqmob.pce.groups import group_total_indices

#: The dim of the groups in :func:`grouped_total_indices`' Dataset.
GROUP = "group"
#: The keys of each field in summary.json's top-level ``fields``.
SUMMARY_KEYS = ("n_modes", "variance_captured", "kernel", "correlation_length_m", "eigen_solver")


def grouped_total_indices(result: Any, fields: Mapping[str, Any]) -> xr.Dataset | None:
    """Total Sobol index of every group (each field's modes; each other parameter alone).

    Dims ``(group, *output dims)``; None when ``result`` has no expansion (not a PCE) or there
    are no ``fields``.

    Examples
    --------
    >>> from uqmob.methods import make_method
    >>> from uqmob.parameters import ParameterSpace
    >>> space = ParameterSpace.from_mapping({n: {"distribution": "normal", "mean": 0.0, "std": 1.0}
    ...                                      for n in ("c_mode_1", "c_mode_2", "k")})
    >>> method = make_method("pce", space, order=1)
    >>> d = method.design(seed=0)
    >>> y = (d["c_mode_1"] + d["c_mode_2"] + 2 * d["k"]).assign_attrs(units="1")
    >>> totals = grouped_total_indices(method.analyze(d, xr.Dataset({"y": y})), {"c": {}})
    >>> totals["y"].round(12).values.tolist(), totals[GROUP].values.tolist()
    ([0.333333333333, 0.666666666667], ['c', 'k'])
    """
    if not fields:
        return None
    basis, coefficients = getattr(result, "basis", None), getattr(result, "_c", None)
    space, layout = getattr(result, "space", None), getattr(result, "layout", None)
    if basis is None or coefficients is None or space is None or layout is None:
        return None
    groups = field_groups(space.names)
    totals = group_total_indices(
        coefficients, basis.multi_indices, groups, getattr(result, "_deterministic", None)
    )
    flat = np.stack([np.asarray(totals[g], dtype=float) for g in groups])
    return layout.unstack(flat, lead=(GROUP, np.asarray(list(groups))), units="1")


def sobol_grouped_entry(result: Any, fields: Mapping[str, Any]) -> dict[str, Any]:
    """``{"sobol_grouped": {OUTPUT: {FIELD: total}}}`` at the last time step; ``{}`` without fields."""
    from uqmob.summary import final_value

    totals = grouped_total_indices(result, fields)
    if totals is None:
        return {}
    names = [g for g in totals[GROUP].values.tolist() if g in fields]
    return {
        "sobol_grouped": {
            str(name): final_value(totals[name].sel({GROUP: names}).transpose(GROUP, ...))
            for name in totals.data_vars
        }
    }


def fields_entry(study: Any) -> dict[str, Any]:
    """summary.json's top-level ``{"fields": {NAME: {n_modes, variance_captured, ...}}}``; ``{}`` without."""
    fields = getattr(study, "fields", None) or {}
    if not fields:
        return {}
    return {"fields": {name: {k: d[k] for k in SUMMARY_KEYS} for name, d in fields.items()}}


__all__ = ["GROUP", "fields_entry", "grouped_total_indices", "sobol_grouped_entry"]
