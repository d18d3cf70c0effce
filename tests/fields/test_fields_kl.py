"""KL expansions: truncation, covariance against the kernel, eigen-solvers against each other."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob.fields.kernels import correlation
from uqmob.fields.kl import kl_expansion

# A small non-square grid with unequal spacings, so no two 2-D eigenvalues tie by symmetry.
X = np.linspace(0.0, 11.0, 12)
Y = np.linspace(0.0, 5.6, 9)
GX, GY = np.meshgrid(X, Y, indexing="ij")


def kernel_matrix(kernel: str, length: float, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    return correlation(kernel, px[:, None] - px[None, :], py[:, None] - py[None, :], length)


def truncated_covariance(kl, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    modes = kl.modes_at(px, py)
    return modes @ modes.T


@pytest.mark.parametrize("kernel", ["squared-exponential", "exponential", "matern-3/2"])
@pytest.mark.parametrize("target", [0.8, 0.95, 0.99])
def test_variance_captured_matches_the_request(kernel: str, target: float) -> None:
    x, y = np.linspace(0.0, 20.0, 81), np.linspace(-5.0, 5.0, 41)
    kl = kl_expansion(kernel, 4.0, x, y, variance_captured=target)
    assert kl.variance_captured >= target
    assert kl.variance_captured - kl.shares[-1] < target  # the fewest modes that reach it
    assert np.all(np.diff(kl.shares) <= 1e-15)
    # The share is the mean pointwise variance of the truncated field at the KL nodes.
    if kl.method == "separable":
        pointwise = (kl.modes_at(*np.meshgrid(x, y, indexing="ij")) ** 2).sum(axis=-1)
        assert pointwise.mean() == pytest.approx(kl.variance_captured, rel=1e-10)


@pytest.mark.parametrize("kernel", ["squared-exponential", "exponential"])
def test_separable_equals_dense_on_a_small_grid(kernel: str) -> None:
    separable = kl_expansion(kernel, 3.0, X, Y, n_modes=15)
    dense = kl_expansion(kernel, 3.0, X, Y, n_modes=15, method="dense")
    assert separable.method == "separable" and dense.method == "dense"
    assert np.allclose(separable.shares, dense.shares, rtol=1e-9, atol=1e-14)
    # Eigenvectors are defined up to sign (and rotation within ties): compare the spans they
    # carry, i.e. the truncated covariances, at the nodes and between them.
    for px, py in ((GX.ravel(), GY.ravel()), (np.array([0.3, 5.55, 10.9]), np.array([0.1, 2.2, 5.5]))):
        a, b = truncated_covariance(separable, px, py), truncated_covariance(dense, px, py)
        assert np.abs(a - b).max() < (1e-9 if px.size == X.size * Y.size else 0.05)


@pytest.mark.parametrize("kernel", ["squared-exponential", "exponential", "matern-3/2"])
def test_all_modes_rebuild_the_kernel_matrix(kernel: str) -> None:
    method = None if kernel != "matern-3/2" else "dense"
    kl = kl_expansion(kernel, 2.5, X, Y, n_modes=X.size * Y.size, method=method)
    assert kl.n_modes == X.size * Y.size
    c = kernel_matrix(kernel, 2.5, GX.ravel(), GY.ravel())
    assert np.abs(truncated_covariance(kl, GX.ravel(), GY.ravel()) - c).max() < 1e-9


@pytest.mark.parametrize("kernel", ["squared-exponential", "exponential", "matern-3/2"])
def test_empirical_covariance_of_realisations_matches_the_kernel(kernel: str) -> None:
    x, y = np.linspace(0.0, 20.0, 41), np.linspace(0.0, 10.0, 21)
    length = 4.0
    kl = kl_expansion(kernel, length, x, y, variance_captured=0.995)
    n = 4000
    xi = np.random.default_rng(7).standard_normal((n, kl.n_modes))
    lags = np.array([0.0, 1.0, 2.0, 4.0, 8.0])
    px, py = 6.0 + lags, np.full(lags.size, 5.0)  # grid nodes along x from (6, 5)
    g = kl.realise(xi, px, py)
    empirical = (g[:, :1] * g).mean(axis=0)  # zero mean: E[g(0) g(d)]
    expected = correlation(kernel, lags, 0.0, length)
    # MC error of a mean of n products of unit normals: sqrt((1 + rho^2) / n) <= 0.022; plus the
    # truncation (0.5 % of the variance) and, for matern-3/2, interpolation from the coarse grid.
    assert np.abs(empirical - expected).max() < 4 * np.sqrt(2.0 / n) + 0.02


def test_long_correlation_length_gives_one_dominant_mode() -> None:
    x, y = np.linspace(0.0, 40.0, 161), np.linspace(-10.0, 10.0, 81)
    for kernel in ("squared-exponential", "exponential", "matern-3/2"):
        kl = kl_expansion(kernel, 1e4, x, y)
        assert kl.n_modes == 1 and kl.shares[0] > 0.99
        mode = kl.modes_at(*np.meshgrid(x, y, indexing="ij"))[..., 0]
        assert np.ptp(mode) / np.abs(mode).mean() < 1e-2  # nearly constant: the scalar parameter


def test_shorter_correlation_needs_more_modes() -> None:
    x, y = np.linspace(0.0, 40.0, 81), np.linspace(-10.0, 10.0, 41)
    counts = [kl_expansion("squared-exponential", length, x, y).n_modes for length in (20.0, 10.0, 5.0, 2.5)]
    assert counts == sorted(counts) and counts[0] < counts[-1]


@pytest.mark.parametrize("kernel", ["squared-exponential", "matern-3/2"])
def test_grid_values_equal_realisations_at_the_nodes(kernel: str) -> None:
    x, y = np.linspace(0.0, 20.0, 41), np.linspace(0.0, 10.0, 21)
    kl = kl_expansion(kernel, 5.0, x, y)
    xi = np.random.default_rng(1).standard_normal((3, kl.n_modes))
    on_grid = kl.grid_values(xi)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    assert on_grid.shape == (3, 41, 21)
    assert np.allclose(on_grid, kl.realise(xi, gx, gy), rtol=0, atol=1e-12)
    # Per-sample points: sample s stands at the nodes (s, 0..3), its own "wheels".
    wx, wy = gx[:3, :4], gy[:3, :4]
    per_sample = kl.realise_per_sample(xi, wx, wy)
    assert per_sample.shape == (3, 4)
    assert np.allclose(per_sample, np.stack([on_grid[s, s, :4] for s in range(3)]), rtol=0, atol=1e-12)


def test_coarse_grid_matern_is_close_to_the_dense_solution() -> None:
    x, y = np.linspace(0.0, 12.0, 49), np.linspace(0.0, 6.0, 25)  # fine grid of 1225 nodes
    coarse = kl_expansion("matern-3/2", 3.0, x, y, variance_captured=0.99, max_dense_points=400)
    assert coarse.method == "coarse-grid" and coarse.kl_grid_shape is not None
    assert coarse.kl_grid_shape[0] * coarse.kl_grid_shape[1] <= 400
    px, py = np.random.default_rng(4).uniform(0, 12, 60), np.random.default_rng(5).uniform(0, 6, 60)
    exact = kernel_matrix("matern-3/2", 3.0, px, py)
    # Within truncation (1 %) and cubic interpolation between nodes 0.75 m apart (l / 4).
    assert coarse.kl_grid_shape == (17, 9)
    assert np.abs(truncated_covariance(coarse, px, py) - exact).max() < 0.03


def test_scattered_points_use_nystrom_which_is_exact_at_the_nodes() -> None:
    rng = np.random.default_rng(2)
    points = rng.uniform(0.0, 10.0, (150, 2))
    kl = kl_expansion("exponential", 3.0, points=points, variance_captured=0.999)
    assert kl.method == "dense" and kl.kl_grid_shape is None
    c = kernel_matrix("exponential", 3.0, points[:, 0], points[:, 1])
    values, vectors = np.linalg.eigh(c)
    order = np.argsort(values)[::-1][: kl.n_modes]
    assert np.allclose(kl.shares, values[order] / 150, rtol=1e-9)
    exact_modes = vectors[:, order] * np.sqrt(values[order])
    got = kl.modes_at(points[:, 0], points[:, 1])
    assert np.allclose(np.abs(got), np.abs(exact_modes), atol=1e-9)
    with pytest.raises(ValueError, match="grid"):
        kl.grid_values(np.zeros((1, kl.n_modes)))
