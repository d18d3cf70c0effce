"""ishigami-wheel studies keep the step they ran at before dt_s = "auto"; numpy numbers are numbers."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel

#: Table I of the paper: (soil, cohesion mean and std [Pa], friction angle mean and std [deg]).
PAPER_CASES = [("lunar-simulant", 8000.0, 1000.0, 37.2, 4.65), ("toyoura-sand", 80.0, 10.0, 38.0, 2.38)]


@pytest.mark.slow
@pytest.mark.parametrize(("soil", "c", "c_std", "phi", "phi_std"), PAPER_CASES)
def test_the_paper_studies_keep_their_20_ms_step(soil, c, c_std, phi, phi_std) -> None:
    """The probes a study gives warm_up: nominal and +-3 std of each input, one at a time."""
    probes = xr.Dataset(
        {
            "cohesion": ("sample", [c, c - 3 * c_std, c + 3 * c_std, c, c]),
            "friction_angle": ("sample", [phi, phi, phi, phi - 3 * phi_std, phi + 3 * phi_std]),
        }
    )
    rover = NumpyRover()
    assert rover.warm_up({"soil": soil, "slope_deg": 10.0, "duration_s": 60.0}, probes) == {"dt_s": 0.02}
    choice = rover.step_choice({"soil": soil, "slope_deg": 10.0, "duration_s": 60.0})
    assert choice.steps == (0.02, 0.01) and choice.changes_m[0] < 1e-3 and choice.probes == 5


def test_numpy_numbers_are_numbers_for_every_option() -> None:
    f32 = np.float32
    rover = NumpyRover(
        damping_ratio=f32(0.5), creep_speed=f32(1e-3), gravity=f32(9.81), jacobian_interval=np.int64(2),
        step_tolerance_m=f32(1e-3), min_step_s=f32(1e-4),
        terrain_options={"bulldozing_ramp": f32(0.01), "sinkage_ratio": f32(0.9), "gravity": f32(9.81),
                         "nodes": np.int64(6)},
    )  # fmt: skip
    assert rover.gravity == pytest.approx(9.81) and rover.jacobian_interval == 2
    assert BulletRover(max_step_s=f32(0.002), gravity=f32(9.81)).max_step_s == pytest.approx(0.002)
    assert IshigamiWheelModel(sinkage_ratio=f32(0.9), nodes=np.int64(6)).sinkage_ratio == pytest.approx(0.9)
    assert BekkerWongWheelModel(gravity=f32(1.0)).gravity == 1.0
    out = rover.simulate(
        xr.Dataset({"cohesion": ("sample", np.array([8000.0], dtype=np.float32))}),
        {"duration_s": f32(1.0), "dt_s": f32(0.02), "output_interval_s": f32(0.5), "slope_deg": f32(5.0)},
    )
    assert out["status"].values.tolist() == ["ok"]
