"""numpy-rover as a backend: declarations, scenario checks, the output contract, batching and failures."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import xarray as xr

from uqmob.contract import contract_problems, ok_mask
from uqmob.errors import ParameterError, ScenarioError
from uqmob.registry import load_backend
from uqmob.testing import BackendCase, parametrize_with_checks
from uqmob_numpy_rover.backend import NumpyRover

SHORT = {"duration_s": 1.0, "output_interval_s": 0.5}
#: The units issue #5 fixes for every output (not read from the code's own table, so a changed unit fails).
CONTRACT_UNITS = {
    **dict.fromkeys(("x", "y", "z"), "m"),
    **dict.fromkeys(("roll", "pitch", "yaw"), "deg"),
    "energy": "J",
    "slip_ratio": "1",
    "slip_angle": "deg",
    "sinkage": "m",
    **dict.fromkeys(("fx", "fy", "fz"), "N"),
    "torque": "N m",
}


@parametrize_with_checks(
    [
        BackendCase(
            NumpyRover(jacobian_interval=3), scenario={**SHORT, "soil": "toyoura-sand", "slope_deg": 5.0}
        )
    ]
)
def test_conformance_on_sand_with_reused_jacobians(case, check) -> None:
    check(case)


@parametrize_with_checks([BackendCase(NumpyRover(), scenario=SHORT)])
def test_conformance_at_the_defaults(case, check) -> None:
    """The backend as a study gets it: default options, lunar soil, the 10 deg side slope."""
    check(case)


def test_registered_under_its_entry_point() -> None:
    assert isinstance(load_backend("numpy-rover"), NumpyRover)


def test_parameters_cover_every_soil_and_vehicle_field(rover: NumpyRover) -> None:
    params = rover.parameters()
    assert {"cohesion", "friction_angle", "k_c", "k_phi", "density", "sinkage_exponent"} <= set(params)
    assert {"body_mass", "wheel_mass", "wheelbase", "track", "com_height", "body_inertia_zz"} <= set(params)
    assert params["cohesion"].units == "Pa" and params["friction_angle"].units == "deg"
    # Nominal values follow the scenario's soil and vehicle.
    assert params["cohesion"].nominal == 8000.0
    assert rover.parameters({"soil": "toyoura-sand"})["cohesion"].nominal == 80.0
    assert (
        rover.parameters({"soil": {"preset": "lunar-simulant", "cohesion": 800.0}})["cohesion"].nominal
        == 800.0
    )
    assert rover.parameters({"vehicle": {"body_mass": 10.0}})["body_mass"].nominal == 10.0


def test_unknown_names_are_rejected_with_a_suggestion(rover: NumpyRover) -> None:
    with pytest.raises(ParameterError, match="did you mean 'cohesion'"):
        rover.simulate(xr.Dataset({"cohesoin": ("sample", [1.0])}), SHORT)
    with pytest.raises(ScenarioError, match="did you mean 'slope_deg'"):
        rover.simulate(xr.Dataset({"cohesion": ("sample", [1.0])}), {**SHORT, "slope": 10.0})


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("duration_s", -2.0, "scenario duration_s = -2.0: must be a positive finite number"),
        ("dt_s", 0.0, "scenario dt_s = 0.0: must be a positive finite number"),
        ("slope_deg", 60.0, r"scenario slope_deg = 60.0: must be a number in \[0, 45\]"),
        ("dt_s", 0.3, "must be a whole multiple of dt_s = 0.3"),
        ("dt_s", "fast", "scenario dt_s = 'fast': must be a positive finite number or 'auto'"),
        ("steering_deg", [1.0, 2.0], "must be one number or four"),
        ("wheel_speed_rad_s", "fast", "must be one number or four"),
        ("soil", "lunar-simulnat", "did you mean 'lunar-simulant'"),
        ("soil", {"preset": "toyoura-sand", "cohesion": -1.0}, "soil cohesion = -1.0"),
        ("vehicle", {"track": 0.0}, "vehicle track = 0.0: must be a positive finite number"),
    ],
)
def test_invalid_scenario_values_name_key_value_and_rule(rover, key, value, message) -> None:
    with pytest.raises(ScenarioError, match=message):
        rover.simulate(xr.Dataset({"cohesion": ("sample", [8000.0])}), {**SHORT, key: value})


def test_output_contract(rover: NumpyRover) -> None:
    inputs = xr.Dataset({"cohesion": ("sample", [7000.0, 9000.0])}, coords={"sample": [5, 9]})
    out = rover.simulate(inputs, {**SHORT, "dt_s": 0.01})
    assert contract_problems(out, n_samples=2) == []
    assert out["sample"].values.tolist() == [5, 9]
    assert out["wheel"].values.tolist() == ["front_left", "front_right", "rear_left", "rear_right"]
    assert out["time"].values.tolist() == [0.0, 0.5, 1.0] and out["time"].attrs["units"] == "s"
    assert {name: out[name].attrs["units"] for name in CONTRACT_UNITS} == CONTRACT_UNITS
    assert out["x"].dims == ("sample", "time") and out["fz"].dims == ("sample", "time", "wheel")
    assert {
        "x",
        "y",
        "z",
        "roll",
        "pitch",
        "yaw",
        "energy",
        "slip_ratio",
        "slip_angle",
        "sinkage",
        "fx",
        "fy",
        "fz",
        "torque",
        "status",
    } == set(out.data_vars)
    assert out["status"].values.tolist() == ["ok", "ok"]


def test_outputs_every_interval_whatever_the_step(rover: NumpyRover) -> None:
    inputs = xr.Dataset({"cohesion": ("sample", [8000.0])})
    times = [rover.simulate(inputs, {**SHORT, "dt_s": dt})["time"].values for dt in (0.05, 0.025, 0.01)]
    for t in times:
        assert t == pytest.approx([0.0, 0.5, 1.0], abs=1e-12)


@pytest.mark.parametrize(("dt", "every"), [(0.02, 25), (0.025, 4)])
def test_an_output_is_the_state_at_its_time(rover: NumpyRover, dt: float, every: int) -> None:
    """Outputs every step, thinned to every k-th, equal the outputs every k steps (all variables)."""
    inputs = xr.Dataset(
        {"cohesion": ("sample", [8000.0, 6500.0]), "friction_angle": ("sample", [37.2, 33.0])}
    )
    scenario = {**SHORT, "dt_s": dt}
    each_step = rover.simulate(inputs, {**scenario, "output_interval_s": dt})
    coarse = rover.simulate(inputs, {**scenario, "output_interval_s": every * dt})
    thinned = each_step.isel(time=slice(None, None, every))
    assert thinned.sizes["time"] == coarse.sizes["time"] > 2
    assert thinned["time"].values == pytest.approx(coarse["time"].values, abs=1e-12)
    assert set(coarse.data_vars) == set(CONTRACT_UNITS) | {"status"}
    for name in CONTRACT_UNITS:
        np.testing.assert_array_equal(thinned[name].values, coarse[name].values, err_msg=name)
    assert thinned["status"].values.tolist() == coarse["status"].values.tolist() == ["ok", "ok"]
    assert np.ptp(coarse["x"].values, axis=1).min() > 5e-3  # the rovers moved between outputs


def test_invalid_sample_values_fail_only_their_sample(rover: NumpyRover) -> None:
    inputs = xr.Dataset(
        {"cohesion": ("sample", [8000.0, -5.0, 9000.0]), "friction_angle": ("sample", [37.0] * 3)}
    )
    out = rover.simulate(inputs, SHORT)
    assert out["status"].values[1] == "invalid input: cohesion = -5"
    assert ok_mask(out).values.tolist() == [True, False, True]
    alone = rover.simulate(inputs.isel(sample=[0, 2]), SHORT)
    assert np.allclose(out["y"].values[[0, 2]], alone["y"].values, rtol=1e-12, atol=0)


def test_diverging_and_tipping_samples_are_flagged_and_the_others_unaffected(rover: NumpyRover) -> None:
    inputs = xr.Dataset(
        {
            "friction_angle": ("sample", [37.2, 89.99, 37.2, 30.0]),  # tan(89.99 deg) = 5700: diverges
            "com_height": ("sample", [0.10, 0.10, 2.0, 0.10]),  # a 2 m high centre of mass: tips over
        }
    )
    scenario = {**SHORT, "duration_s": 2.0, "dt_s": 0.01}  # a step that resolves the wheels lifting off
    out = rover.simulate(inputs, scenario)
    status = out["status"].values.tolist()
    assert status[0] == "ok" and status[3] == "ok"
    assert status[1].startswith("diverged at t =") and status[2].startswith("tipped over at t =")
    assert ok_mask(out).values.tolist() == [True, False, False, True]
    good = rover.simulate(inputs.isel(sample=[0, 3]), scenario)
    for name in ("x", "y", "yaw", "slip_angle", "fz"):
        assert np.allclose(out[name].values[[0, 3]], good[name].values, rtol=1e-12, atol=0), name
    # The failed sample's record up to its failure is kept; after it, NaN.
    assert np.isfinite(out["x"].values[2, 0]) and np.isnan(out["x"].values[2, -1])


def test_pickled_backend_keeps_its_options() -> None:
    rover = NumpyRover(terrain_options={"nodes": 6}, damping_ratio=0.7)
    clone = pickle.loads(pickle.dumps(rover))
    assert clone.terrain_options == {"bulldozing_ramp": np.deg2rad(1.0), "nodes": 6}
    assert clone.damping_ratio == 0.7 and clone.model.nodes == 6
