"""Inputs given as joint draws from a file (``[parameters_from_samples]``, :mod:`uqmob.sampled_inputs`).

Draws of a known correlated pair (a normal and a lognormal tied by a Gaussian copula) drive a linear
model whose moments are known in closed form: Monte Carlo resamples the file's rows, the PCE works
through the fitted kernel-density copula. A CSV and a netCDF of the same draws give the same runs;
each bad table or file is one clear line of ``uqmob validate`` (exit 2).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import uqmob
from uqmob.backend import BaseBackend, ParameterInfo
from uqmob.cli import main
from uqmob.contract import SAMPLE, STATUS
from uqmob.registry import unregister_backend

N_DRAWS = 4000
A_MEAN, A_STD = 2.0, 0.5  # a ~ normal
B_MEDIAN, B_SIGMA = 1.0, 0.4  # b = exp(log(median) + sigma z) ~ lognormal
RHO = 0.7  # correlation of the normal scores of a and b
C = (1.0, 3.0)  # y = a + 3 b

B_MEAN = B_MEDIAN * math.exp(B_SIGMA**2 / 2)
B_VAR = B_MEAN**2 * (math.exp(B_SIGMA**2) - 1)
# cov(a, b) = A_STD E[z1 exp(sigma z2)] B_MEDIAN = A_STD rho sigma E[b] (Stein's lemma)
COV_AB = A_STD * RHO * B_SIGMA * B_MEAN
EXACT_MEAN = C[0] * A_MEAN + C[1] * B_MEAN
EXACT_VAR = C[0] ** 2 * A_STD**2 + C[1] ** 2 * B_VAR + 2 * C[0] * C[1] * COV_AB
PEARSON_AB = COV_AB / (A_STD * math.sqrt(B_VAR))


def _draws(n: int = N_DRAWS, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    z1 = rng.standard_normal(n)
    z2 = RHO * z1 + math.sqrt(1 - RHO**2) * rng.standard_normal(n)
    return {"a": A_MEAN + A_STD * z1, "b": B_MEDIAN * np.exp(B_SIGMA * z2)}


class SampledLinear(BaseBackend):
    """y = a + 3 b + c, vectorised over samples."""

    name = "sampled-linear"
    description = "a linear model of three inputs (tests of inputs given as draws)"
    PARAMETERS = (
        ParameterInfo("a", "m", 0.0, "first input"),
        ParameterInfo("b", "m", 1.0, "second input", lower=0.0),
        ParameterInfo("c", "m", 0.0, "an input given a distribution"),
    )

    def simulate(self, inputs: xr.Dataset, scenario) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        p = self.parameter_values(inputs)
        y = C[0] * p["a"] + C[1] * p["b"] + p["c"]
        n = inputs.sizes[SAMPLE]
        return xr.Dataset(
            {"y": (SAMPLE, y, {"units": "m"}), STATUS: (SAMPLE, np.full(n, "ok", dtype=object))},
            coords={SAMPLE: inputs[SAMPLE].values if SAMPLE in inputs.coords else np.arange(n)},
        )


@pytest.fixture(autouse=True)
def _registered():
    uqmob.register_backend(SampledLinear, "sampled-linear")
    yield
    unregister_backend("sampled-linear")


def _write_csv(path: Path, draws: dict[str, np.ndarray], units: str = " [m]") -> Path:
    names = list(draws)
    lines = [",".join(f"{n}{units}" for n in names)]
    lines += [",".join(repr(float(draws[n][i])) for n in names) for i in range(len(draws[names[0]]))]
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_netcdf(path: Path, draws: dict[str, np.ndarray]) -> Path:
    xr.Dataset({n: ("sample", v, {"units": "m"}) for n, v in draws.items()}).to_netcdf(path)
    return path


STUDY = """
[study]
name = "sampled"
backend = "sampled-linear"
seed = 3
{parameters}
[parameters_from_samples]
{samples}

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = {mc}

[[methods]]
name = "pce"
kind = "pce"
order = 4
design = "sobol"
samples = 128
sobol_bootstrap = 0
"""


def _rows(folder: Path, samples: str) -> int | None:
    """The number of draws in the file the table names (None: no such file)."""
    match = re.search(r'file = "([^"]+)"', samples)
    path = folder / match.group(1) if match else None
    if path is None or not path.is_file():
        return None
    if path.suffix == ".csv":
        return len(path.read_text().splitlines()) - 1
    with xr.open_dataset(path) as ds:
        return int(ds.sizes["sample"])


def _study(folder: Path, samples: str, parameters: str = "") -> Path:
    """The study on the draws ``samples`` names; its Monte Carlo asks 2000 runs, or every row of a
    smaller file (it may not ask more: it runs the rows without replacement)."""
    path = folder / "study.toml"
    rows = _rows(folder, samples)
    mc = 2000 if rows is None or rows < 50 else min(2000, rows)
    path.write_text(STUDY.format(samples=samples, parameters=parameters, mc=mc))
    return path


def _run(path: Path, out: Path):
    return uqmob.run(uqmob.load_study(path), out=out, report=False)


@pytest.fixture(scope="module")
def draws_dir(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("draws")
    _write_csv(folder / "draws.csv", _draws())
    _write_netcdf(folder / "draws.nc", _draws())
    return folder


@pytest.mark.slow
def test_monte_carlo_resamples_whole_rows_and_matches_the_closed_form(
    draws_dir: Path, tmp_path: Path
) -> None:
    path = _study(draws_dir, 'file = "draws.csv"\nparameters = ["a", "b"]')
    results = _run(path, tmp_path / "out")
    runs = results.runs("mc")
    # every run is one of the file's rows, a and b together (the joint dependence kept, nothing fitted)
    rows = {(float(a), float(b)) for a, b in zip(*_draws().values(), strict=True)}
    assert all((float(a), float(b)) in rows for a, b in zip(runs["a"].values, runs["b"].values, strict=True))
    assert len({float(a) for a in runs["a"].values}) == 2000  # without replacement: 2000 distinct rows
    mc = results.result("mc")
    n = 2000  # the draws' own error and the resampling's add up to at most twice that of 2000 draws
    assert abs(float(mc.mean()["y"]) - EXACT_MEAN) < 4 * math.sqrt(2 * EXACT_VAR / n)
    assert abs(float(mc.var()["y"]) - EXACT_VAR) < 4 * EXACT_VAR * math.sqrt(2 * 2 / n) * 1.5
    r = np.corrcoef(runs["a"], runs["b"])[0, 1]
    assert r == pytest.approx(PEARSON_AB, abs=4 * (1 - PEARSON_AB**2) / math.sqrt(n))
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    entry = summary["parameters_from_samples"]
    assert entry["draws"] == N_DRAWS and entry["parameters"] == ["a", "b"] and entry["file"] == "draws.csv"
    assert entry["monte_carlo"] == "resamples rows" and entry["marginals"].startswith("gaussian-kde")
    assert entry["correlation"]["a"]["b"] == pytest.approx(RHO, abs=4 / math.sqrt(N_DRAWS))


def test_pce_through_the_kernel_density_copula_matches_the_draws_and_the_closed_form(
    draws_dir: Path, tmp_path: Path
) -> None:
    path = _study(draws_dir, 'file = "draws.nc"\nparameters = ["a", "b"]')
    results = _run(path, tmp_path / "out")
    pce = results.result("pce")
    mean, var = float(pce.mean()["y"]), float(pce.var()["y"])
    d = _draws()
    y = C[0] * d["a"] + C[1] * d["b"]
    # the kernel densities keep each marginal's mean and variance (Jones' correction): the model of
    # the draws has the draws' own mean and, up to the copula's fit of the covariance, their variance
    assert mean == pytest.approx(float(y.mean()), rel=2e-3)
    assert var == pytest.approx(float(y.var(ddof=1)), rel=0.02)
    # and against the closed form, within the draws' own sampling error
    assert abs(mean - EXACT_MEAN) < 4 * math.sqrt(EXACT_VAR / N_DRAWS)
    assert abs(var - EXACT_VAR) < 0.02 * EXACT_VAR + 4 * EXACT_VAR * math.sqrt(2 * 2 / N_DRAWS)


@pytest.mark.slow
def test_csv_and_netcdf_of_the_same_draws_give_the_same_results(draws_dir: Path, tmp_path: Path) -> None:
    csv = _run(_study(draws_dir, 'file = "draws.csv"\nparameters = ["a", "b"]'), tmp_path / "csv")
    nc = _run(_study(draws_dir, 'file = "draws.nc"\nparameters = ["a", "b"]'), tmp_path / "nc")
    for method in ("mc", "pce"):
        np.testing.assert_array_equal(csv.runs(method)["y"].values, nc.runs(method)["y"].values)
        assert float(csv.result(method).var()["y"]) == float(nc.result(method).var()["y"])


def test_drawn_inputs_mix_with_independent_parameters(draws_dir: Path, tmp_path: Path) -> None:
    parameters = '[parameters.c]\ndistribution = "normal"\nmean = 10.0\nstd = 2.0\n'
    path = _study(draws_dir, 'file = "draws.csv"\nparameters = ["a", "b"]', parameters)
    study = uqmob.load_study(path)
    assert study.parameter_space().names == ("c", "a", "b")
    results = _run(path, tmp_path / "out")
    pce = results.result("pce")
    d = _draws()
    y = C[0] * d["a"] + C[1] * d["b"]
    assert float(pce.mean()["y"]) == pytest.approx(float(y.mean()) + 10.0, rel=2e-3)
    assert float(pce.var()["y"]) == pytest.approx(float(y.var(ddof=1)) + 4.0, rel=0.02)
    runs = results.runs("mc")
    assert abs(np.corrcoef(runs["c"], runs["a"])[0, 1]) < 4 / math.sqrt(2000)  # independent groups


def _validate(path: Path, capsys) -> list[str]:
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err.splitlines()


NO_FILE = "[parameters_from_samples].file = 'nowhere.csv': no such file"
IN_CM = "a is drawn in 'cm' (file 'd.csv'); backend 'sampled-linear' takes a in 'm'"
NAN_ROWS = "b is not a finite number in 2 of 60 draws (draw 3, 7,"
NEGATIVE = "b is outside sampled-linear's valid range [0, inf] in 1 draws (draw 4, counted from 1)"
# (how much leaks past the bound is the density's business; that it is named is the message's)
CROWDED = "% of its probability outside sampled-linear's valid range"
MISSPELT = "[parameters_from_samples].paramters: unknown key (did you mean 'parameters'?)"


@pytest.mark.parametrize(
    ("make", "table", "message"),
    [
        (None, 'file = "nowhere.csv"\nparameters = ["a"]', NO_FILE),
        ("good", 'file = "d.csv"\nparameters = ["a", "bb"]', "'bb' is not a column of"),
        ("nan", 'file = "d.csv"\nparameters = ["a", "b"]', NAN_ROWS),
        ("few", 'file = "d.csv"\nparameters = ["a", "b"]', "49 draws; at least 50 are needed"),
        ("cm", 'file = "d.csv"\nparameters = ["a", "b"]', IN_CM),
        ("plain", 'file = "d.csv"\nparameters = ["a"]\nunits = {a = "km"}', "a is drawn in 'km'"),
        ("good", 'file = "d.csv"\nparameters = ["a", "z"]', "backend 'sampled-linear' has no parameter 'z'"),
        ("good", 'file = "d.csv"\nparamters = ["a"]', MISSPELT),
        ("negative", 'file = "d.csv"\nparameters = ["a", "b"]', NEGATIVE),
        ("crowded", 'file = "d.csv"\nparameters = ["a", "b"]', CROWDED),
    ],
)
def test_each_bad_input_gets_one_clear_message(tmp_path: Path, capsys, make, table, message) -> None:
    d = _draws(60)
    if make == "nan":
        d["b"][[2, 6]] = np.nan
    if make == "few":
        d = _draws(49)
    if make == "negative":
        d["b"][3] = -0.5
    if make == "crowded":  # uniform on [0, 1]: the density's tail reaches below 0
        d["b"] = np.random.default_rng(1).uniform(0.0, 1.0, 60)
    if make in ("good", "nan", "few", "negative", "crowded"):
        _write_csv(tmp_path / "d.csv", d)
    if make == "cm":
        _write_csv(tmp_path / "d.csv", d, units=" [cm]")
    if make == "plain":
        _write_csv(tmp_path / "d.csv", d, units="")
    lines = _validate(_study(tmp_path, table), capsys)
    assert [line for line in lines if message in line], lines
    assert [line for line in lines if str(tmp_path / "study.toml") in line]


def test_every_problem_at_once(tmp_path: Path, capsys) -> None:
    d = _draws(30)
    d["a"][4] = np.nan
    _write_csv(tmp_path / "d.csv", d)
    parameters = '[parameters.a]\ndistribution = "normal"\nmean = 1.0\nstd = -1.0\n'
    lines = _validate(_study(tmp_path, 'file = "d.csv"\nparameters = ["a", "q"]', parameters), capsys)
    text = "\n".join(lines)
    for part in (
        "'q' is not a column",
        "a is not a finite number in 1 of 30 draws (draw 5,",
        "30 draws; at least 50",
        "'a' is also in [parameters]",
        "[parameters.a].std = -1.0: must be > 0",
    ):
        assert part in text, text


def test_latin_hypercube_samples_the_fitted_copula(draws_dir: Path) -> None:
    """LHS stratifies the independent standard variables of the kernel-density copula, not the rows."""
    study = uqmob.load_study(_study(draws_dir, 'file = "draws.csv"\nparameters = ["a", "b"]'))
    from uqmob.methods import make_method

    method = make_method("latin-hypercube", study.parameter_space(), samples=2000)
    design = method.design(seed=5)
    rows = set(_draws()["a"].tolist())
    assert not any(float(a) in rows for a in design["a"].values)  # new points of the fitted model
    y = C[0] * design["a"].values + C[1] * design["b"].values
    assert abs(float(y.mean()) - EXACT_MEAN) < 4 * math.sqrt(EXACT_VAR / 2000)
    assert abs(float(y.var(ddof=1)) - EXACT_VAR) < 4 * EXACT_VAR * math.sqrt(2 * 2 / 2000)
    r = np.corrcoef(design["a"], design["b"])[0, 1]
    assert r == pytest.approx(PEARSON_AB, abs=4 * (1 - PEARSON_AB**2) / math.sqrt(1000))


def test_a_density_past_a_bound_only_warns_when_every_method_runs_the_rows(tmp_path: Path, capsys) -> None:
    d = _draws(60)
    d["b"] = np.random.default_rng(1).uniform(0.0, 1.0, 60)
    _write_csv(tmp_path / "d.csv", d)
    path = _study(tmp_path, 'file = "d.csv"\nparameters = ["a", "b"]')
    text = path.read_text()
    path.write_text(text[: text.index('[[methods]]\nname = "pce"')])
    assert main(["validate", str(path)]) == 0
    captured = capsys.readouterr()
    assert re.search(r"puts \d+(\.\d+)? % of its probability outside", captured.out + captured.err)


def test_a_column_that_is_a_function_of_another_is_refused(tmp_path: Path, capsys) -> None:
    d = _draws(60)
    d["b"] = 2 * d["a"] + 5  # the normal scores of a and b coincide: a singular copula
    _write_csv(tmp_path / "d.csv", d)
    lines = _validate(_study(tmp_path, 'file = "d.csv"\nparameters = ["a", "b"]'), capsys)
    # a correlation of 1 up to round-off: refused as |rho| >= 1 or as a matrix not positive definite
    singular = "(is one column a function of the others?)"
    assert [line for line in lines if singular in line and "the draws' normal scores" in line], lines


def test_the_posterior_file_of_uqmob_calibrate_is_read_as_it_is_written(tmp_path: Path) -> None:
    """``DIR/posterior.nc`` as :mod:`uqmob.calibration.posterior` writes it is a valid file of draws."""
    from uqmob.calibration.posterior import posterior_dataset
    from uqmob.parameters import ParameterSpace

    space = ParameterSpace.from_mapping(
        {n: {"distribution": "normal", "mean": 0.0, "std": 1.0, "units": "m"} for n in ("a", "b")}
    )
    xi = np.random.default_rng(2).standard_normal((300, 2)) + np.array([0.0, 10.0])  # b stays > 0
    posterior_dataset(space, xi).to_netcdf(tmp_path / "posterior.nc", engine="h5netcdf")
    study = uqmob.load_study(_study(tmp_path, 'file = "posterior.nc"\nparameters = ["a", "b"]'))
    np.testing.assert_array_equal(study.samples.draws, xi.T)
    assert study.samples.units == {"a": "m", "b": "m"}


@pytest.mark.parametrize("fit", ["lars", "omp"])
def test_a_sparse_pce_works_through_the_copula_too(draws_dir: Path, fit: str) -> None:
    from uqmob.methods import make_method

    study = uqmob.load_study(_study(draws_dir, 'file = "draws.csv"\nparameters = ["a", "b"]'))
    method = make_method("pce", study.parameter_space(), order=1, max_order=4, fit=fit, design="sobol",
                         samples=64, sobol_bootstrap=0)  # fmt: skip
    design = method.design(seed=1)
    y = (C[0] * design["a"] + C[1] * design["b"]).assign_attrs(units="m")
    result = method.analyze(design, xr.Dataset({"y": y}))
    d = _draws()
    drawn = C[0] * d["a"] + C[1] * d["b"]
    assert float(result.mean()["y"]) == pytest.approx(float(drawn.mean()), rel=2e-3)
    assert float(result.var()["y"]) == pytest.approx(float(drawn.var(ddof=1)), rel=0.03)


def test_a_monte_carlo_may_not_ask_more_runs_than_there_are_rows(tmp_path: Path, capsys) -> None:
    _write_csv(tmp_path / "d.csv", _draws(60))
    path = _study(tmp_path, 'file = "d.csv"\nparameters = ["a", "b"]')
    path.write_text(path.read_text().replace("samples = 60\n", "samples = 100\n", 1))
    lines = _validate(path, capsys)
    assert [
        line for line in lines if "methods[0] (name 'mc').samples = 100" in line and "at most 60" in line
    ], lines


def test_the_kernel_density_follows_a_skewed_distribution_shape_not_only_its_moments() -> None:
    """Quantiles of a lognormal's kernel density against the lognormal's own (scipy), not the draws'
    mean and variance alone, which the variance correction matches by construction."""
    from scipy import stats

    from uqmob.sampled_inputs import KernelDensityMap

    truth = stats.lognorm(s=0.6, scale=1.0)
    kde = KernelDensityMap(truth.rvs(size=4000, random_state=np.random.default_rng(5)))
    scores = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    expected = truth.ppf(stats.norm.cdf(scores))
    # the body within 5 % (the median 3.4 % high: a Gaussian kernel smears the skew); the low tail,
    # where the kernels leak toward zero, within 12 % (measured 10.5 % at -2 sigma; the sampling error
    # of that quantile of 4000 draws is about 3 %): what docs/uq.md states
    got = kde.to_value(scores)
    np.testing.assert_allclose(got[1:], expected[1:], rtol=0.05)
    np.testing.assert_allclose(got[0], expected[0], rtol=0.12)
    assert float(kde.cdf(np.array([0.0]))[0]) < 0.01  # little mass below zero
