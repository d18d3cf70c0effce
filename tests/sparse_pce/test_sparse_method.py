"""Sparse and degree-adaptive PCE end to end: make_method -> design -> analyze -> results -> netCDF."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from analytic_cases import ishigami

from uqmob.errors import SimulationError
from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.pce.sparse import hyperbolic_mask

UNIFORM4 = ParameterSpace.from_mapping(
    {f"x{i}": {"distribution": "uniform", "lower": -1.0, "upper": 1.0} for i in range(4)}
)
T = np.linspace(0.0, 1.0, 50)


def _outputs(design: xr.Dataset) -> xr.Dataset:
    """A travelled distance over time and its final sinkage, smooth in the four inputs."""
    x = np.stack([design[f"x{i}"].values for i in range(4)])
    speed = 1 + 0.3 * x[0] + 0.1 * x[1] * x[2]
    distance = np.outer(speed, T) - np.outer(0.2 * np.exp(0.5 * x[3]), T**2)
    return xr.Dataset(
        {
            "distance": (("sample", "time"), distance, {"units": "m"}),
            "sinkage": ("sample", 0.02 * np.sin(2 * x[3]) + 0.01 * x[0], {"units": "m"}),
        },
        coords={"sample": design["sample"].values, "time": T},
    )


def _sampled_moments(n: int = 400_000) -> tuple[xr.Dataset, xr.Dataset]:
    """Mean and std of the outputs from ``n`` Monte Carlo samples (std error ~ 0.2 % of the std)."""
    rng = np.random.default_rng(42)
    points = UNIFORM4.to_dataset(UNIFORM4.from_unit_cube(rng.random((4, n))))
    out = _outputs(points.assign_coords(sample=np.arange(n)))
    return out.mean("sample"), out.std("sample")


@pytest.mark.parametrize("fit", ["lars", "omp"])
def test_ishigami_through_analyze_gets_sobol_indices_and_reports_degree_and_kept_terms(fit: str) -> None:
    case = ishigami()
    method = make_method(
        "pce", case.space, fit=fit, order=1, max_order=14, design="latin-hypercube", samples=150
    )
    design = method.design(seed=3)
    x = np.stack([design[name].values for name in case.space.names])
    result = method.analyze(design, xr.Dataset({"y": ("sample", case.model(x), {"units": "1"})}))
    first, total = result.sobol_first()["y"], result.sobol_total()["y"]
    np.testing.assert_allclose(first.sel(parameter=list(case.space.names)).values, case.first, atol=5e-3)
    np.testing.assert_allclose(total.values, case.total, atol=5e-3)
    assert float(result.mean()["y"]) == pytest.approx(case.mean, abs=5e-3 * case.std)
    assert float(result.std()["y"]) == pytest.approx(case.std, rel=5e-3)
    degree = int(result.degree()["y"])
    assert 8 <= degree <= 14  # sin and x^4 sin need a high degree
    kept = result.kept_terms()
    assert kept["y"].dims == ("term",) and kept["y"].dtype == bool
    assert 10 < int(kept["y"].sum()) < 150 < kept.attrs["n_candidates"]
    assert "P2[x2]" in kept.term_label[kept["y"]].values  # sin(x2)^2 has a quadratic part
    assert float(result.loo_error()["y"]) < 1e-3


def test_a_time_series_gets_one_basis_a_scalar_its_own_and_both_match_fresh_samples() -> None:
    method = make_method("pce", UNIFORM4, fit="lars", order=5, design="sobol", samples=128)
    design = method.design(seed=0)
    result = method.analyze(design, _outputs(design))
    kept = result.kept_terms()
    assert kept["distance"].dims == ("term",)  # one basis for all 50 steps
    assert 1 < int(kept["distance"].sum()) < kept.attrs["n_candidates"] == 126
    assert not np.array_equal(kept["distance"].values, kept["sinkage"].values)
    assert result.loo_error()["distance"].dims == ("time",)
    assert np.isnan(result.loo_error()["distance"].isel(time=0))  # t = 0: no spread
    assert float(result.loo_error()["distance"].max()) < 1e-3
    mean, std = _sampled_moments()
    for name in ("distance", "sinkage"):
        scale = float(std[name].max())
        np.testing.assert_allclose(result.mean()[name].values, mean[name].values, atol=1e-2 * scale)
        np.testing.assert_allclose(result.std()[name].values, std[name].values, atol=1e-2 * scale)
    assert result.degree()["distance"] == 5 and result.degree()["sinkage"] == 5


def test_kept_terms_and_degree_are_stored_netcdf_safely(tmp_path) -> None:
    method = make_method(
        "pce", UNIFORM4, fit="omp", order=2, max_order=6, q_norm=0.75, design="latin-hypercube", samples=80
    )
    design = method.design(seed=1)
    result = method.analyze(design, _outputs(design))
    ds = result.to_dataset(quantiles=(), ellipse_xy=None)
    assert ds["distance__kept_terms"].dtype == np.int8 and ds["distance__kept_terms"].dims == ("term",)
    assert ds["sinkage__degree"].dtype.kind == "i"
    assert ds["term_label"].dtype.kind == "U"
    ds.to_netcdf(tmp_path / "pce.nc", engine="h5netcdf")
    back = xr.open_dataset(tmp_path / "pce.nc", engine="h5netcdf").load()
    np.testing.assert_array_equal(back["distance__kept_terms"].values, result.kept_terms()["distance"].values)
    assert int(back["sinkage__degree"]) == int(result.degree()["sinkage"])
    assert back["term_label"].values.tolist() == result.kept_terms()["term_label"].values.tolist()
    # Every kept term lies in the hyperbolic set of the degree chosen for its output.
    alpha = result.basis.multi_indices
    for name in ("distance", "sinkage"):
        inside = hyperbolic_mask(alpha, int(result.degree()[name]), 0.75)
        assert inside[result.kept_terms()[name].values].all()


def test_least_squares_with_a_degree_search_finds_the_degree_of_a_polynomial() -> None:
    space = ParameterSpace.from_mapping(
        {n: {"distribution": "normal", "mean": 1.0, "std": 0.5} for n in "ab"}
    )
    method = make_method("pce", space, order=1, max_order=6, design="latin-hypercube", samples=60)
    design = method.design(seed=2)
    a, b = design["a"], design["b"]
    result = method.analyze(design, xr.Dataset({"y": (a**3 - a * b).assign_attrs(units="1")}))
    assert int(result.degree()["y"]) == 3
    assert bool(result.kept_terms()["y"].all())  # least squares keeps every term of its degree
    # Exact moments of a^3 - a b with a, b ~ N(1, 0.25): E = mu^3 + 3 mu s^2 - mu^2.
    assert float(result.mean()["y"]) == pytest.approx(1 + 3 * 0.25 - 1, abs=1e-10)


def test_a_sparse_fit_on_the_papers_srsm_design_at_a_fixed_order() -> None:
    space = ParameterSpace.from_mapping(
        {
            "cohesion": {"distribution": "normal", "mean": 8000.0, "std": 1000.0, "units": "Pa"},
            "friction_angle": {"distribution": "normal", "mean": 30.0, "std": 3.0, "units": "deg"},
        }
    )
    method = make_method("pce", space, fit="lars")  # order 2, srsm, 12 runs
    design = method.design(seed=0)
    c = (design["cohesion"] - 8000.0) / 1000.0
    result = method.analyze(design, xr.Dataset({"y": (2 + 0.5 * c + c**2).assign_attrs(units="m")}))
    labels = result.kept_terms()["y"]
    assert labels.term_label[labels].values.tolist() == ["1", "P1[cohesion]", "P2[cohesion]"]
    assert float(result.var()["y"]) == pytest.approx(0.25 + 2.0, rel=1e-10)  # Var(c^2) = 2
    failed = design.sizes["sample"] - 2
    status = np.where(np.arange(design.sizes["sample"]) < failed, "crashed", "ok")
    outputs = xr.Dataset({"y": c.assign_attrs(units="m"), "status": ("sample", status)})
    tolerant = make_method("pce", space, fit="lars", allow_failed_runs=True)  # else any failure is refused
    with pytest.raises(SimulationError, match=r"only 2 of 12 runs succeeded.*a sparse fit needs at least 3"):
        tolerant.analyze(design, outputs)
