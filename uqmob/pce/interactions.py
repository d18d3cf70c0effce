"""Interaction (second-order) and closed Sobol indices from the coefficients of an orthonormal PCE.

A term ``Phi_alpha`` depends on the inputs ``{i : alpha_i > 0}``, its *active set*. With
``Var[y] = sum_{alpha != 0} c_alpha^2`` (Sudret 2008):

- the Sobol index of a subset ``u`` of inputs (the share of variance of the interaction of exactly
  the inputs in ``u``) sums ``c_alpha^2`` over the terms whose active set *is* ``u``: for
  ``u = {i, j}`` that is the second-order index ``S_ij``;
- the *closed* index of ``u`` sums over the terms whose active set lies *inside* ``u`` (the
  variance of ``E[y | x_u]``): ``S^clo_{ij} = S_i + S_j + S_ij``.

Everything is one matrix product over all columns (outputs x time steps), as
:mod:`uqmob.pce.statistics`; deterministic columns get NaN. The masks and shares are those of
:mod:`uqmob.pce.groups` (a closed subset index is a group's closed index).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uqmob.pce.groups import group_masks, variance_shares


def subset_index(
    multi_indices: np.ndarray,
    coefficients: np.ndarray,
    subset: Sequence[int],
    is_deterministic: np.ndarray | None = None,
    closed: bool = False,
) -> np.ndarray:
    """Sobol index of the interaction of exactly ``subset`` (or its closed index), per column.

    Parameters
    ----------
    multi_indices
        ``(n_terms, dimension)`` exponents of the terms (:attr:`uqmob.pce.basis.Basis.multi_indices`).
    coefficients
        ``(n_terms, n_columns)``; the first term must be the constant.
    subset
        Indices of the inputs.
    is_deterministic
        ``(n_columns,)`` columns that get NaN (default: none).
    closed
        Sum over every term whose active set lies inside ``subset`` instead of equalling it.

    Examples
    --------
    ``y = xi_a + 2 xi_a xi_b`` (orthonormal terms): ``S_ab = 4/5``, closed ``S_ab = 1``.

    >>> alpha = np.array([[0, 0], [1, 0], [1, 1]])
    >>> c = np.array([[0.0], [1.0], [2.0]])
    >>> float(subset_index(alpha, c, [0, 1])[0]), float(subset_index(alpha, c, [0, 1], closed=True)[0])
    (0.8, 1.0)
    """
    _, within = group_masks(multi_indices, subset)  # active set inside the subset: the closed index
    if not closed:  # ... and equal to it
        within = within & (np.asarray(multi_indices)[:, list(subset)] > 0).all(axis=1)
    return variance_shares(coefficients, within, is_deterministic)


def second_order_indices(
    multi_indices: np.ndarray, coefficients: np.ndarray, is_deterministic: np.ndarray | None = None
) -> np.ndarray:
    """``(dimension, dimension, n_columns)`` matrix: ``S_ij`` off the diagonal, ``S_i`` on it.

    ``S_ij`` is the share of variance in the terms that depend on inputs ``i`` and ``j`` and no
    other; the diagonal holds the first-order indices so that one matrix shows main effects and
    pairwise interactions together. Symmetric.

    Examples
    --------
    >>> alpha = np.array([[0, 0], [1, 0], [0, 1], [1, 1]])
    >>> c = np.array([[1.0], [1.0], [1.0], [np.sqrt(2.0)]])  # variance 4
    >>> second_order_indices(alpha, c)[:, :, 0].round(3).tolist()
    [[0.25, 0.5], [0.5, 0.25]]
    """
    active = np.asarray(multi_indices) > 0
    d = active.shape[1]
    order = active.sum(axis=1)
    # masks[i, j]: terms whose active set is {i, j} (i != j) or {i} (i == j)
    by_input = active.T  # (d, n_terms)
    pair = by_input[:, None, :] & by_input[None, :, :]  # both i and j active
    eye = np.eye(d, dtype=bool)[:, :, None]
    masks = np.where(eye, pair & (order == 1), pair & (order == 2))
    flat = variance_shares(coefficients, masks.reshape(d * d, -1), is_deterministic)
    return flat.reshape(d, d, -1)


__all__ = ["second_order_indices", "subset_index"]
