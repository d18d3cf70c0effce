"""Sobol indices of groups of parameters (e.g. all KL modes of one random field) from a PCE.

For an orthonormal expansion ``y = sum_j c_j Phi_j`` with multi-indices ``alpha_j`` and a group
``G`` of dimensions:

- the group's **total** index is the share of the variance in every term that depends on at
  least one dimension of ``G`` (``alpha_j[G] != 0``): the variance that would vanish if the whole
  group were fixed. For a single dimension it is the usual total index;
- the group's **closed** (first-order) index is the share in the terms that depend on some
  dimension of ``G`` and on none outside it.

A random field with ``m`` KL modes has ``m`` individually small total indices; the group total
answers "how much of the spread does this uncertain soil patch drive". The group total is not the
sum of its members' totals (interactions inside the group would count twice), which is why it is
taken from the coefficients, not from the individual indices.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


def group_masks(multi_indices: np.ndarray, dims: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """``(n_terms,)`` masks of the terms that touch ``dims``, and of those that touch nothing else.

    The second is the closed index's set (the active set lies inside ``dims`` and is not empty);
    :func:`uqmob.pce.interactions.subset_index` uses both.

    Examples
    --------
    >>> alpha = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1]])
    >>> [m.tolist() for m in group_masks(alpha, [0])]
    [[False, True, False, True], [False, True, False, False]]
    """
    active = np.asarray(multi_indices) > 0
    inside = np.zeros(active.shape[1], dtype=bool)
    inside[list(dims)] = True
    touches = active[:, inside].any(axis=1)
    only_inside = touches & ~active[:, ~inside].any(axis=1)
    return np.asarray(touches), np.asarray(only_inside)


def variance_shares(
    coefficients: np.ndarray, masks: np.ndarray, is_deterministic: np.ndarray | None = None
) -> np.ndarray:
    """Share of the variance ``sum_{j > 0} c_j^2`` in the terms of each mask.

    ``coefficients`` ``(n_terms,)`` or ``(n_terms, n_columns)``, the first term the constant;
    ``masks`` ``(n_terms,)`` or ``(k, n_terms)``; the result has the masks' leading shape then
    the columns'. Columns in ``is_deterministic`` (no spread) get NaN.

    Examples
    --------
    >>> variance_shares(np.array([5.0, 1.0, 2.0]), np.array([[False, True, False], [False, True, True]]))
    array([0.2, 1. ])
    """
    squared = np.asarray(coefficients, dtype=np.float64) ** 2
    var = squared[1:].sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = (np.asarray(masks, dtype=np.float64) @ squared) / var
    if is_deterministic is not None:
        share = np.where(np.asarray(is_deterministic, dtype=bool), np.nan, share)
    return np.asarray(share)


def group_total_indices(
    coefficients: np.ndarray,
    multi_indices: np.ndarray,
    groups: Mapping[str, Sequence[int]],
    is_deterministic: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Total Sobol index of each group: share of the variance in the terms touching the group.

    Parameters
    ----------
    coefficients : ndarray, shape (n_terms,) or (n_terms, n_columns)
        Coefficients of an orthonormal basis whose first term is the constant.
    multi_indices : ndarray, shape (n_terms, dimension)
        The terms' exponents (``Basis.multi_indices``; a sparse fit's kept terms).
    groups : mapping from group name to dimensions
        E.g. :func:`uqmob.fields.random_field.field_groups` of the parameter names.
    is_deterministic : ndarray of bool, shape (n_columns,), optional
        Columns without spread get NaN.

    Examples
    --------
    >>> alpha = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1]])  # 1, xi_a, xi_b, xi_a xi_c
    >>> c = np.array([5.0, 1.0, 2.0, 3.0])  # variance 1 + 4 + 9 = 14
    >>> totals = group_total_indices(c, alpha, {"ac": [0, 2], "b": [1]})
    >>> {k: round(float(v) * 14, 12) for k, v in totals.items()}
    {'ac': 10.0, 'b': 4.0}
    """
    return {
        name: variance_shares(coefficients, group_masks(multi_indices, dims)[0], is_deterministic)
        for name, dims in groups.items()
    }


def group_closed_indices(
    coefficients: np.ndarray,
    multi_indices: np.ndarray,
    groups: Mapping[str, Sequence[int]],
    is_deterministic: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Closed (first-order) Sobol index of each group: terms touching the group and nothing else.

    Examples
    --------
    >>> alpha = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1]])
    >>> c = np.array([5.0, 1.0, 2.0, 3.0])
    >>> closed = group_closed_indices(c, alpha, {"a": [0], "ac": [0, 2]})
    >>> {k: round(float(v) * 14, 12) for k, v in closed.items()}
    {'a': 1.0, 'ac': 10.0}
    """
    return {
        name: variance_shares(coefficients, group_masks(multi_indices, dims)[1], is_deterministic)
        for name, dims in groups.items()
    }
