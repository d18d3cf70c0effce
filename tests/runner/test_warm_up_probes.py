"""The runner gives a backend's warm-up the study's extreme inputs, and keeps what it chose."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
import xarray as xr
from scipy.stats import norm

import uqmob
from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey


class Probed(BaseBackend):
    """y = a; its warm-up records the probes it was given and 'chooses' a step from them."""

    name = "probed-linear"
    description = "records its warm-up's probe inputs"
    PARAMETERS = (ParameterInfo("a", "1", 0.0, "input"),)
    SCENARIO_KEYS = (ScenarioKey("dt_s", "a step", "auto"),)
    seen: ClassVar[list[np.ndarray]] = []

    def warm_up(self, scenario: Mapping[str, Any], inputs: xr.Dataset | None = None) -> dict[str, Any]:
        assert inputs is not None
        Probed.seen.append(np.asarray(inputs["a"].values))
        return {"dt_s": 0.125}

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        assert scenario["dt_s"] == 0.125  # every batch runs with the warm-up's choice
        a = np.asarray(inputs["a"].values, dtype=float)
        return xr.Dataset({"y": ("sample", a, {"units": "1"})}, coords={"sample": inputs["sample"].values})


@pytest.fixture
def probed() -> Any:
    uqmob.register_backend(Probed)
    Probed.seen.clear()
    yield Probed
    from uqmob.registry import unregister_backend

    unregister_backend(Probed.name)


def test_warm_up_gets_the_extremes_and_its_choice_is_kept(probed: Any, tmp_path: Path) -> None:
    study = uqmob.load_study(
        {
            "study": {"name": "probes", "backend": "probed-linear", "seed": 1},
            "parameters": {"a": {"distribution": "normal", "mean": 5.0, "std": 2.0}},
            "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 8}],
        }
    )
    uqmob.run(study, out=tmp_path / "out", report=True)
    (probes,) = Probed.seen
    expected = [5.0, 5.0 + 2.0 * norm.ppf(1e-3), 5.0 + 2.0 * norm.ppf(1 - 1e-3)]
    np.testing.assert_allclose(probes, expected, rtol=1e-9)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["chosen_scenario"] == {"dt_s": 0.125}
    assert "chosen by the backend before the runs" in (tmp_path / "out" / "report.md").read_text()
    # the choice survives a rebuild from the store
    reopened = uqmob.open_results(tmp_path / "out")
    assert reopened.summary()["chosen_scenario"] == {"dt_s": 0.125}
