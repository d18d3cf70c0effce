"""A random field declared in a study: the loader's hook (:mod:`uqmob.study.fields_hook`) end to end.

A third-party-style backend with ``field_grid`` averages the field along a line. The output is
linear in the KL modes, so its mean is the field's mean and its variance ``std^2 sum_k a_k^2``
with ``a_k`` the line average of mode ``psi_k``; that sum also approaches the untruncated
covariance's double integral, computed here without the KL code.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import xarray as xr

import uqmob
from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey
from uqmob.cli import main
from uqmob.contract import SAMPLE, STATUS
from uqmob.fields import RandomField, mode_name, parse_field
from uqmob.registry import unregister_backend

X = np.linspace(0.0, 40.0, 81)
Y = np.linspace(-5.0, 5.0, 21)
LINE = np.linspace(5.0, 25.0, 401)  # along y = 0
MEAN, STD, LENGTH = 8000.0, 1000.0, 6.0
K_STD = 300.0
FIELD = f"{{mean = {MEAN}, std = {STD}, correlation_length_m = {LENGTH}, variance_captured = 0.99}}"


def _line_average(values: np.ndarray) -> np.ndarray:
    return np.trapezoid(values, LINE, axis=-1) / (LINE[-1] - LINE[0])


class LineField(BaseBackend):
    """The cohesion field averaged along a line, plus a scalar ``k``."""

    name = "test-line-field"
    description = "the line average of a random field (tests of the study loader's field hook)"
    PARAMETERS = (
        ParameterInfo("cohesion", "Pa", MEAN, "a soil parameter, here a field"),
        ParameterInfo("k", "Pa", 0.0, "a scalar added to the output"),
    )
    SCENARIO_KEYS = (ScenarioKey("fields", "random fields, filled in by uqmob", None),)

    def field_grid(self, scenario: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        return X, Y

    def _fields(self, scenario: Mapping[str, Any] | None) -> dict[str, RandomField]:
        tables = (scenario or {}).get("fields") or {}
        return {name: RandomField(parse_field(name, table), X, Y) for name, table in tables.items()}

    def parameters(self, scenario: Mapping[str, Any] | None = None) -> Mapping[str, ParameterInfo]:
        declared = {p.name: p for p in self.PARAMETERS}
        for name, table in ((scenario or {}).get("fields") or {}).items():
            for k in range(table["n_modes"]):
                declared[mode_name(name, k + 1)] = ParameterInfo(mode_name(name, k + 1), "1", 0.0, "KL mode")
        return declared

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        n = inputs.sizes[SAMPLE]
        fields = self._fields(scenario)
        if "cohesion" in fields and "cohesion" in inputs:
            raise AssertionError("a field's own name must not come as a scalar input")
        k = np.asarray(inputs["k"].values, dtype=float) if "k" in inputs else np.zeros(n)
        if "cohesion" in fields:
            field = fields["cohesion"]
            xi = np.stack([np.asarray(inputs[m].values, dtype=float) for m in field.names], axis=1)
            y = _line_average(field.values(xi, LINE, np.zeros_like(LINE)))
        else:
            y = np.asarray(inputs["cohesion"].values, dtype=float)
        return xr.Dataset(
            {"y": (SAMPLE, y + k, {"units": "Pa"}), STATUS: (SAMPLE, np.full(n, "ok", dtype=object))},
            coords={SAMPLE: inputs[SAMPLE].values if SAMPLE in inputs.coords else np.arange(n)},
        )


@pytest.fixture(autouse=True)
def _registered():
    uqmob.register_backend(LineField)
    yield
    unregister_backend("test-line-field")


STUDY = """
[study]
name = "line-field"
backend = "{backend}"
seed = 4

[parameters.cohesion]
field = {field}

[parameters.k]
distribution = "normal"
mean = 0.0
std = {k_std}
{extra}
[[methods]]
name = "pce"
kind = "pce"
order = 1
design = "sobol"
sobol_bootstrap = 0

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 400
"""


def _study(folder: Path, *, backend: str = "test-line-field", field: str = FIELD, extra: str = "") -> Path:
    path = folder / "study.toml"
    path.write_text(STUDY.format(backend=backend, field=field, k_std=K_STD, extra=extra))
    return path


def _expected_variance() -> tuple[float, float]:
    """``std^2 sum_k a_k^2`` from the expansion, and the untruncated double integral (no KL code)."""
    field = RandomField(parse_field("cohesion", {"mean": MEAN, "std": STD, "correlation_length_m": LENGTH,
                                                 "variance_captured": 0.99}), X, Y)  # fmt: skip
    psi = field.expansion.modes_at(LINE, np.zeros_like(LINE))  # (points, modes)
    a = _line_average(psi.T)
    kl = STD**2 * float(np.sum(a**2))
    lag = LINE[:, None] - LINE[None, :]
    rho = np.exp(-(lag**2) / (2 * LENGTH**2))  # the squared-exponential kernel of uqmob.fields.kernels
    exact = STD**2 * float(_line_average(_line_average(rho)))
    return kl, exact


def test_the_loader_replaces_a_field_by_its_modes_and_hands_the_backend_its_table(tmp_path: Path) -> None:
    study = uqmob.load_study(_study(tmp_path))
    m = study.fields["cohesion"]["n_modes"]
    names = [mode_name("cohesion", k + 1) for k in range(m)]
    assert list(study.parameters) == [*names, "k"]  # in place of cohesion, in file order
    assert study.parameter_space().names == (*names, "k")
    table = study.scenario["fields"]["cohesion"]
    assert table == {"mean": MEAN, "std": STD, "correlation_length_m": LENGTH, "n_modes": m}
    # the backend's own rebuild is the loader's expansion exactly
    rebuilt = RandomField(parse_field("cohesion", table), X, Y)
    assert rebuilt.names == tuple(names)
    assert rebuilt.expansion.variance_captured == pytest.approx(study.fields["cohesion"]["variance_captured"])
    assert study.fields["cohesion"]["variance_captured"] >= 0.99
    assert study.fields["cohesion"]["eigen_solver"] == "separable"


def test_mean_and_variance_of_a_line_average_match_the_kl_and_the_kernel(tmp_path: Path) -> None:
    results = uqmob.run(uqmob.load_study(_study(tmp_path)), out=tmp_path / "out", report=False)
    kl, exact = _expected_variance()
    assert kl == pytest.approx(exact, rel=0.01)  # truncation at 99 %: the line average loses less
    pce = results.result("pce")  # the output is linear in the modes: an order-1 PCE is exact
    assert float(pce.mean()["y"]) == pytest.approx(MEAN, rel=1e-12)
    assert float(pce.var()["y"]) == pytest.approx(kl + K_STD**2, rel=1e-9)
    mc = results.result("mc")
    var = kl + K_STD**2
    assert abs(float(mc.mean()["y"]) - MEAN) < 4 * math.sqrt(var / 400)
    assert abs(float(mc.var()["y"]) - var) < 4 * var * math.sqrt(2 / 400)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    entry = summary["fields"]["cohesion"]
    assert set(entry) == {"n_modes", "variance_captured", "kernel", "correlation_length_m", "eigen_solver"}
    assert entry["kernel"] == "squared-exponential" and entry["correlation_length_m"] == LENGTH
    assert entry["variance_captured"] >= 0.99
    grouped = summary["methods"]["pce"]["sobol_grouped"]["y"]
    assert grouped == {"cohesion": pytest.approx(kl / var, rel=1e-9)}  # the group total, from the terms
    assert "sobol_grouped" not in summary["methods"]["mc"]


@pytest.mark.slow
def test_the_report_describes_the_field_and_its_grouped_index(tmp_path: Path) -> None:
    few = f"{{mean = {MEAN}, std = {STD}, correlation_length_m = {LENGTH}, n_modes = 3}}"
    text = _study(tmp_path, field=few).read_text().replace("samples = 400", "samples = 20")
    (tmp_path / "study.toml").write_text(text)
    uqmob.run(uqmob.load_study(tmp_path / "study.toml"), out=tmp_path / "out")
    report = (tmp_path / "out" / "report.md").read_text()
    assert "## Random fields and inputs given as draws" in report
    assert "KL with 3 modes capturing" in report and "separable eigen-solver" in report
    assert "cohesion (field)" in report
    assert (tmp_path / "out" / "tables" / "sobol_grouped.csv").is_file()


def test_a_study_without_fields_keeps_the_summary_schema(tmp_path: Path) -> None:
    path = tmp_path / "plain.toml"
    text = STUDY.format(backend="test-line-field", field="0", k_std=K_STD, extra="")
    path.write_text(text.replace("[parameters.cohesion]\nfield = 0", "[parameters.cohesion]\n"
                                 "distribution = 'normal'\nmean = 8000.0\nstd = 1000.0"))  # fmt: skip
    uqmob.run(uqmob.load_study(path), out=tmp_path / "out", report=False)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "fields" not in summary and "sobol_grouped" not in summary["methods"]["pce"]


def _validate(path: Path, capsys) -> str:
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_a_field_on_a_backend_without_a_map_is_one_clear_message(tmp_path: Path, capsys) -> None:
    text = STUDY.format(backend="ishigami", field=FIELD, k_std=K_STD, extra="")
    text = text.replace("parameters.cohesion", "parameters.x1").replace("parameters.k", "parameters.x2")
    path = tmp_path / "study.toml"
    path.write_text(text)
    err = _validate(path, capsys)
    assert (
        "[parameters.x1].field: parameter x1: backend 'ishigami' has no map for a random field (field = {"
        in err
    )
    assert len(err.strip().splitlines()) == 1, err


def test_a_bad_field_table_lists_every_problem(tmp_path: Path, capsys) -> None:
    bad = "{mean = 1.0, std = -2.0, correlation_length_m = 5.0, kernel = 'gauss', variance_captured = 0.9, "
    bad += "n_modes = 3}"
    err = _validate(_study(tmp_path, field=bad), capsys)
    for part in (
        "[parameters.cohesion].field.std = -2.0: must be a number > 0",
        "[parameters.cohesion].field.kernel = 'gauss'",
        "[parameters.cohesion].field: give variance_captured or n_modes, not both",
    ):
        assert part in err, err


def test_field_problems_come_with_every_other_problem(tmp_path: Path, capsys) -> None:
    text = STUDY.format(backend="ishigami", field="{mean = 1.0, std = 1.0}", k_std=-1.0, extra="")
    text = text.replace("parameters.cohesion", "parameters.x1").replace("parameters.k", "parameters.x2")
    text = text.replace("samples = 400", "samples = 'many'")
    path = tmp_path / "study.toml"
    path.write_text(text + '\n[correlation]\npairs = [{pair = ["x1", "x2"], rho = 0.5}]\n')
    err = _validate(path, capsys)
    for part in (
        "backend 'ishigami' has no map for a random field",
        "[parameters.x1].field.correlation_length_m: missing",
        "[parameters.x2].std = -1.0: must be > 0",
        "samples = 'many': must be an integer >= 2",
        "'x1' is a random field (its KL modes are independent standard normals)",
    ):
        assert part in err, err


def test_the_fields_scenario_key_is_reserved(tmp_path: Path, capsys) -> None:
    err = _validate(_study(tmp_path, extra="\n[scenario]\nfields = {cohesion = {mean = 1.0}}\n"), capsys)
    assert "[scenario].fields = {'cohesion': {'mean': 1.0}}: reserved: uqmob fills it" in err


def test_the_default_srsm_design_over_many_modes_is_refused_by_validate(tmp_path: Path, capsys) -> None:
    path = _study(tmp_path)
    path.write_text(path.read_text().replace('design = "sobol"\n', ""))
    err = _validate(path, capsys)
    assert "design = 'srsm' (the default): its candidate grid for 18 parameters at order 1 has more" in err
