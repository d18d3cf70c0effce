"""Karhunen-Loeve expansion of a stationary Gaussian field, on a grid or at scattered points.

A zero-mean, unit-variance field ``g`` with correlation ``rho`` (:mod:`uqmob.fields.kernels`) is
discretised at ``N`` nodes by the eigenpairs ``(lambda_k, v_k)`` of its ``N x N`` correlation
matrix ``C`` (discrete KL: ``C = sum_k lambda_k v_k v_k^T``, ``|v_k| = 1``), and written

    ``g(x) = sum_{k=1}^{m} xi_k psi_k(x)``,  ``psi_k = sqrt(lambda_k) v_k`` at the nodes,

with independent standard normal ``xi_k``. At the nodes the truncated field's covariance is the
sum of the first ``m`` terms of ``C``; its average variance is ``sum_{k<=m} lambda_k / N``, the
*variance captured* (the trace of ``C`` is ``N``).

Truncation: the smallest ``m`` whose variance captured reaches ``variance_captured`` (default
0.95), or a fixed ``n_modes``. The captured value reached is reported (it exceeds the request by
less than the last mode's share).

Eigen-solver, by case:

``separable`` (squared-exponential and exponential kernels on a tensor grid)
    ``C = C_x kron C_y`` exactly, so the eigenpairs are the products of those of the two 1-D
    matrices, each from LAPACK's divide-and-conquer symmetric solver ``dsyevd``
    (:func:`scipy.linalg.eigh`, one BLAS thread); the 2-D modes are
    ``v_x (x) v_y`` sorted by ``lambda_x lambda_y``. Cost: two ``n^3`` problems instead of one
    ``(n^2)^3``; a 256 x 256 grid takes a fraction of a second, never forming the 4e9-entry matrix.
    Between nodes the 1-D eigenvectors are interpolated linearly.
``coarse-grid`` (matern-3/2, not separable, on a tensor grid)
    The dense problem (:func:`scipy.linalg.eigh`) on a coarser tensor grid over the same
    rectangle, with at least ``POINTS_PER_LENGTH`` nodes per correlation length where the node
    budget ``max_dense_points`` allows; the modes are interpolated to the fine grid and to any
    point by Keys' cubic convolution (C1; bilinear interpolation smoothed the field, losing 10 % of
    its variance midway between nodes l/2.6 apart, against 1.5 % for cubic convolution).
    The coarse grid's shape is reported (``kl_grid_shape``).
``dense`` (any kernel at scattered points, at most ``max_dense_points`` of them)
    :func:`scipy.linalg.eigh` of the full matrix; between nodes the modes are extended by the
    Nystrom formula ``psi_k(x) = sum_j rho(x, x_j) v_k(j) / sqrt(lambda_k)``, exact at the nodes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.linalg

from uqmob.fields.cubic_convolution import keys_matrix, keys_pad, keys_stencil
from uqmob.fields.kernels import KERNELS, SEPARABLE, correlation, correlation_1d
from uqmob.pce.fit import single_blas_thread

Array = npt.NDArray[np.float64]
#: Nodes per correlation length the coarse KL grid aims for. With cubic-convolution interpolation
#: of the modes, the truncated Matern-3/2 covariance (99 % captured) between nodes l/4 apart errs by
#: at most 0.017 (0.012 at l/6; bilinear interpolation: 0.067 and 0.037), in
#: tests/fields/test_fields_kl.py; each halving of the spacing costs 64x in the eigen-solve.
POINTS_PER_LENGTH = 4.0
#: Largest dense eigenproblem solved by default: LAPACK's dsyevd on one thread took 1.2-1.3 s at
#: 1200 nodes on a loaded 2-core machine (it grows as n^3: ~11 s at 2500).
MAX_DENSE_POINTS = 1200
_CHUNK = 2048


@dataclass(frozen=True, eq=False)
class KLExpansion:
    """A truncated KL expansion of a unit-variance field; build it with :func:`kl_expansion`.

    Attributes
    ----------
    kernel, correlation_length_m
        The correlation model.
    shares : ndarray, shape (n_modes,)
        Each kept mode's share of the total variance, ``lambda_k / N``, decreasing.
    variance_captured : float
        ``shares.sum()``.
    method : {"separable", "coarse-grid", "dense"}
        The eigen-solver used (module docstring).
    kl_grid_shape : tuple of int, or None
        Node counts of the grid the eigenproblem was solved on (None for scattered points).
    """

    kernel: str
    correlation_length_m: float
    shares: Array
    method: str
    kl_grid_shape: tuple[int, ...] | None
    _modes_at: Callable[[Array, Array], Array] = field(repr=False)
    _grid_values: Callable[[Array], Array] | None = field(repr=False, default=None)

    @property
    def n_modes(self) -> int:
        """Number of modes kept, ``m``."""
        return int(self.shares.size)

    @property
    def variance_captured(self) -> float:
        """Share of the field's variance the kept modes carry (average over the nodes)."""
        return float(self.shares.sum())

    def modes_at(self, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """``psi_k(x, y)`` for every mode, shape ``S + (n_modes,)`` for points of shape ``S``."""
        xb, yb = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
        flat = self._modes_at(xb.ravel(), yb.ravel())
        return flat.reshape((*xb.shape, self.n_modes))

    def realise(self, xi: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Realisations ``g = sum_k xi_k psi_k`` at points shared by all samples.

        ``xi`` has shape ``(n_samples, n_modes)``; the result ``(n_samples,) + S``.
        """
        xi = self._check_xi(xi)
        modes = self.modes_at(x, y)
        return np.asarray(np.tensordot(xi, modes, axes=([1], [modes.ndim - 1])))

    def realise_per_sample(self, xi: npt.ArrayLike, x: npt.ArrayLike, y: npt.ArrayLike) -> Array:
        """Realisations at each sample's own points: ``x``, ``y`` of shape ``(n_samples,) + S``.

        What a rover batch needs: every sample's wheels stand somewhere else.
        """
        xi = self._check_xi(xi)
        modes = self.modes_at(x, y)
        flat = modes.reshape(modes.shape[0], -1, self.n_modes)
        return np.einsum("spk,sk->sp", flat, xi).reshape(modes.shape[:-1])

    def grid_values(self, xi: npt.ArrayLike) -> Array:
        """Realisations on the grid the expansion was built for, shape ``(n_samples, nx, ny)``."""
        if self._grid_values is None:
            raise ValueError("this expansion was built at scattered points, not on a grid")
        return self._grid_values(self._check_xi(xi))

    def _check_xi(self, xi: npt.ArrayLike) -> Array:
        a = np.asarray(xi, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] != self.n_modes:
            raise ValueError(f"xi must have shape (n_samples, {self.n_modes}), got {a.shape}")
        return a


def n_modes_for(shares_sorted: Array, variance_captured: float | None, n_modes: int | None) -> int:
    """How many of the decreasing ``shares_sorted`` (summing to 1) to keep.

    Examples
    --------
    >>> n_modes_for(np.array([0.5, 0.3, 0.15, 0.05]), 0.9, None)
    3
    >>> n_modes_for(np.array([0.5, 0.3, 0.15, 0.05]), None, 2)
    2
    """
    if n_modes is not None:
        return max(1, min(int(n_modes), shares_sorted.size))
    target = 0.95 if variance_captured is None else float(variance_captured)
    cumulative = np.cumsum(shares_sorted)
    # The tolerance keeps "all modes" reachable when round-off leaves the total at 1 - 1e-15.
    return min(int(np.searchsorted(cumulative, target - 1e-12)) + 1, shares_sorted.size)


def _descending_eigh(matrix: Array) -> tuple[Array, Array]:
    # One BLAS thread: on a shared 2-core machine OpenBLAS's spinning threads made a 1200-node
    # solve take 17 s instead of 1.2 s (see uqmob.pce.fit.single_blas_thread).
    with single_blas_thread():
        values, vectors = scipy.linalg.eigh(matrix, driver="evd")
    # A positive semi-definite kernel matrix has tiny negative eigenvalues from round-off only.
    return np.clip(values[::-1], 0.0, None), vectors[:, ::-1]


def _linear_weights(axis: Array, values: Array) -> tuple[npt.NDArray[np.intp], Array]:
    """Left node index and weight of the right node for linear interpolation (clamped to the axis)."""
    v = np.clip(values, axis[0], axis[-1])
    i = np.clip(np.searchsorted(axis, v, side="right") - 1, 0, axis.size - 2)
    w = (v - axis[i]) / (axis[i + 1] - axis[i])
    return i, w


def _separable(
    kernel: str, length: float, x: Array, y: Array, variance_captured: float | None, n_modes: int | None
) -> KLExpansion:
    lx, vx = _descending_eigh(correlation_1d(kernel, x[:, None] - x[None, :], length))
    ly, vy = _descending_eigh(correlation_1d(kernel, y[:, None] - y[None, :], length))
    products = np.outer(lx, ly).ravel()
    order = np.argsort(-products, kind="stable")
    shares_all = products[order] / (x.size * y.size)  # trace(C) = N for a unit variance
    m = n_modes_for(shares_all, variance_captured, n_modes)
    i, j = np.unravel_index(order[:m], (x.size, y.size))
    # Only the 1-D eigenvectors some kept mode uses are carried along.
    used_i, inv_i = np.unique(i, return_inverse=True)
    used_j, inv_j = np.unique(j, return_inverse=True)
    fx = vx[:, used_i] * np.sqrt(lx[used_i])
    fy = vy[:, used_j] * np.sqrt(ly[used_j])

    def modes_at(px: Array, py: Array) -> Array:
        ix, wx = _linear_weights(x, px)
        iy, wy = _linear_weights(y, py)
        gx = fx[ix] * (1.0 - wx)[:, None] + fx[ix + 1] * wx[:, None]
        gy = fy[iy] * (1.0 - wy)[:, None] + fy[iy + 1] * wy[:, None]
        return gx[:, inv_i] * gy[:, inv_j]

    def grid_values(xi: Array) -> Array:
        # g = F_x B F_y^T with B[a, b] the xi of the mode (used_i[a], used_j[b]): two matrix products.
        coeff = np.zeros((xi.shape[0], used_i.size, used_j.size))
        coeff[:, inv_i, inv_j] = xi
        return np.asarray(np.einsum("xa,sab,yb->sxy", fx, coeff, fy, optimize=True))

    return KLExpansion(kernel, length, shares_all[:m], "separable", (x.size, y.size), modes_at, grid_values)


def _dense_eigen(kernel: str, length: float, px: Array, py: Array) -> tuple[Array, Array]:
    c = correlation(kernel, px[:, None] - px[None, :], py[:, None] - py[None, :], length)
    return _descending_eigh(c)


def _coarse_axis(axis: Array, n: int) -> Array:
    return axis if n >= axis.size else np.linspace(axis[0], axis[-1], n)


def _coarse_grid(
    kernel: str,
    length: float,
    x: Array,
    y: Array,
    variance_captured: float | None,
    n_modes: int | None,
    max_dense_points: int,
) -> KLExpansion:
    want = [max(4, math.ceil((a[-1] - a[0]) * POINTS_PER_LENGTH / length) + 1) for a in (x, y)]
    nx, ny = min(want[0], x.size), min(want[1], y.size)
    if nx * ny > max_dense_points:  # shrink both axes by the same factor to fit the node budget
        f = math.sqrt(max_dense_points / (nx * ny))
        nx, ny = max(4, math.floor(nx * f)), max(4, math.floor(ny * f))
    cx, cy = _coarse_axis(x, nx), _coarse_axis(y, ny)
    gx, gy = np.meshgrid(cx, cy, indexing="ij")
    values, vectors = _dense_eigen(kernel, length, gx.ravel(), gy.ravel())
    shares_all = values / values.size
    m = n_modes_for(shares_all, variance_captured, n_modes)
    modes = (vectors[:, :m] * np.sqrt(values[:m])).reshape(nx, ny, m)
    padded = keys_pad(keys_pad(modes, 0), 1)

    def modes_at(px: Array, py: Array) -> Array:
        ix, wx = keys_stencil(cx, px)
        iy, wy = keys_stencil(cy, py)
        out = np.empty((px.size, m))
        for start in range(0, px.size, _CHUNK):  # the 4 x 4 x m gather of a chunk stays small
            sl = slice(start, start + _CHUNK)
            block = padded[ix[sl][:, :, None], iy[sl][:, None, :]]
            out[sl] = np.einsum("pa,pabk,pb->pk", wx[sl], block, wy[sl])
        return out

    def grid_values(xi: Array) -> Array:
        # Interpolation is linear in the data: interpolate each coarse realisation, not every mode,
        # as two small matrix products with the fine grid's stencil weights.
        coarse = keys_pad(keys_pad(np.einsum("abk,sk->sab", modes, xi), 1), 2)
        return np.asarray(
            np.einsum("xa,sab,yb->sxy", keys_matrix(cx, x), coarse, keys_matrix(cy, y), optimize=True)
        )

    return KLExpansion(kernel, length, shares_all[:m], "coarse-grid", (nx, ny), modes_at, grid_values)


def _dense_points(
    kernel: str, length: float, px: Array, py: Array, variance_captured: float | None, n_modes: int | None
) -> KLExpansion:
    values, vectors = _dense_eigen(kernel, length, px, py)
    shares_all = values / values.size
    m = n_modes_for(shares_all, variance_captured, n_modes)
    lam, vec = values[:m], vectors[:, :m]
    if np.any(lam <= 0.0):
        raise ValueError("the kept modes include a zero eigenvalue: ask for fewer modes")
    weights = vec / np.sqrt(lam)

    def modes_at(qx: Array, qy: Array) -> Array:
        k = correlation(kernel, qx[:, None] - px[None, :], qy[:, None] - py[None, :], length)
        return np.asarray(k @ weights)

    return KLExpansion(kernel, length, shares_all[:m], "dense", None, modes_at)


def kl_expansion(
    kernel: str,
    correlation_length_m: float,
    x: npt.ArrayLike | None = None,
    y: npt.ArrayLike | None = None,
    points: npt.ArrayLike | None = None,
    variance_captured: float | None = 0.95,
    n_modes: int | None = None,
    max_dense_points: int = MAX_DENSE_POINTS,
    method: str | None = None,
) -> KLExpansion:
    """KL expansion of a unit-variance field on the tensor grid ``x`` x ``y`` or at ``points``.

    Parameters
    ----------
    kernel : {"squared-exponential", "exponential", "matern-3/2"}
        Correlation kernel (:mod:`uqmob.fields.kernels`).
    correlation_length_m : float
        Its correlation length ``l`` [m].
    x, y : array_like, optional
        Increasing grid coordinates [m] (a tensor grid).
    points : array_like, shape (N, 2), optional
        Scattered nodes instead of a grid (at most ``max_dense_points``).
    variance_captured : float, optional
        Keep the fewest modes whose share of the variance reaches this (default 0.95).
    n_modes : int, optional
        Keep this many modes instead.
    max_dense_points : int
        Node budget of a dense eigenproblem.
    method : {"separable", "coarse-grid", "dense"}, optional
        Force an eigen-solver (default: separable where the kernel allows, else coarse-grid; dense
        for points). ``"dense"`` on a grid solves the full problem on its nodes (small grids only).

    Examples
    --------
    >>> x, y = np.linspace(0.0, 40.0, 161), np.linspace(0.0, 20.0, 81)
    >>> kl = kl_expansion("squared-exponential", 10.0, x, y, variance_captured=0.95)
    >>> kl.method, kl.n_modes, kl.variance_captured >= 0.95
    ('separable', 7, True)
    >>> kl.realise(np.zeros((2, kl.n_modes)), [1.0, 2.0], [3.0, 4.0]).shape
    (2, 2)
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel {kernel!r}: must be one of {', '.join(KERNELS)}")
    if not correlation_length_m > 0:
        raise ValueError(f"correlation_length_m = {correlation_length_m!r}: must be > 0")
    if points is not None:
        p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if p.shape[0] > max_dense_points:
            raise ValueError(f"{p.shape[0]} points exceed max_dense_points = {max_dense_points}")
        return _dense_points(kernel, correlation_length_m, p[:, 0], p[:, 1], variance_captured, n_modes)
    if x is None or y is None:
        raise ValueError("give x and y (a grid) or points")
    xa, ya = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if (
        xa.ndim != 1
        or ya.ndim != 1
        or xa.size < 2
        or ya.size < 2
        or np.any(np.diff(xa) <= 0)
        or np.any(np.diff(ya) <= 0)
    ):
        raise ValueError("x and y must be increasing 1-D arrays of at least 2 points")
    chosen = method or ("separable" if kernel in SEPARABLE else "coarse-grid")
    if chosen == "separable":
        if kernel not in SEPARABLE:
            raise ValueError(f"kernel {kernel!r} is not separable")
        return _separable(kernel, correlation_length_m, xa, ya, variance_captured, n_modes)
    if chosen == "coarse-grid":
        return _coarse_grid(
            kernel, correlation_length_m, xa, ya, variance_captured, n_modes, max_dense_points
        )
    if chosen == "dense":
        if xa.size * ya.size > max_dense_points:
            raise ValueError(f"{xa.size * ya.size} grid nodes exceed max_dense_points = {max_dense_points}")
        gx, gy = np.meshgrid(xa, ya, indexing="ij")
        kl = _dense_points(kernel, correlation_length_m, gx.ravel(), gy.ravel(), variance_captured, n_modes)
        values_on_nodes = kl.modes_at(gx, gy)  # (nx, ny, m): exact nodes, Nystrom between them

        def grid_values(xi: Array) -> Array:
            return np.asarray(np.einsum("abk,sk->sab", values_on_nodes, xi))

        return KLExpansion(
            kernel, correlation_length_m, kl.shares, "dense", (xa.size, ya.size), kl._modes_at, grid_values
        )
    raise ValueError(f"method {chosen!r}: must be separable, coarse-grid or dense")
