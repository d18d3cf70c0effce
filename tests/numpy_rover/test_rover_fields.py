"""numpy-rover with random soil fields: KL modes as parameters, the field read at every wheel.

Until the study loader writes ``scenario["fields"]``, the tests pass it and the mode inputs to
``simulate`` directly, as the loader will. The expected values: a field correlated far beyond
the map is one scalar parameter (the scalar study on the same map, sample by sample), and a field
correlated over a fraction of the path is averaged along it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from uqmob.errors import UserInputError
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.scenario import parse_scenario

N = 40


@pytest.fixture(scope="module")
def side_slope(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 10 deg side slope (rising toward +y) of 2.5 m x 2.5 m on 5 cm cells."""
    x, y = np.arange(-0.5, 2.0001, 0.05), np.arange(-2.0, 0.5001, 0.05)
    z = np.tan(np.deg2rad(10.0)) * y[:, None] + 0.0 * x[None, :]
    path = tmp_path_factory.mktemp("fields") / "slope.nc"
    xr.Dataset(
        {"elevation": (("y", "x"), z, {"units": "m"})},
        coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})},
    ).to_netcdf(path)
    return path


def scenario(path: Path, length: float | None = None) -> dict:
    sc = {
        "duration_s": 20.0, "dt_s": 0.02, "output_interval_s": 5.0, "wheel_speed_rad_s": 0.6,
        "terrain": {"type": "heightmap", "file": str(path)},
    }  # fmt: skip
    if length is not None:
        sc["fields"] = {
            "cohesion": {
                "mean": 8000.0,
                "std": 2000.0,
                "correlation_length_m": length,
                "variance_captured": 0.95,
            }
        }
    return sc


def final_xy(out: xr.Dataset) -> np.ndarray:
    return np.stack([out["x"].isel(time=-1).values, out["y"].isel(time=-1).values], axis=1)


def test_the_modes_replace_the_field_parameter(side_slope: Path) -> None:
    rover = NumpyRover()
    params = rover.parameters(scenario(side_slope, 100.0))
    assert "cohesion" not in params and "friction_angle" in params
    mode = params["cohesion_mode_1"]
    assert (mode.units, mode.nominal, mode.lower, mode.upper) == ("1", 0.0, None, None)
    x, y = rover.field_grid(scenario(side_slope))
    assert x[0] == -0.5 and y[-1] == pytest.approx(0.5) and np.all(np.diff(x) > 0)
    with pytest.raises(UserInputError, match="a random soil field needs a map"):
        rover.field_grid({"slope_deg": 10.0})
    bad = {
        **scenario(side_slope),
        "fields": {"body_mass": {"mean": 1.0, "std": 0.1, "correlation_length_m": 1.0}},
    }
    with pytest.raises(UserInputError, match="only soil fields can be random fields"):
        rover.parameters(bad)


@pytest.mark.slow
def test_long_and_short_correlation_lengths(side_slope: Path) -> None:
    rover = NumpyRover()
    xi = np.random.default_rng(3).standard_normal(N)
    long = scenario(side_slope, 100.0)
    field = rover.random_fields(parse_scenario(rover.resolve_scenario(long)))["cohesion"]
    assert field.names == ("cohesion_mode_1",)
    # The one mode is flat over the map (to 3e-4), of either sign: the scalar equivalent of xi.
    psi = field.expansion.modes_at(np.array([-0.5, 2.0, 0.7]), np.array([-2.0, 0.5, -1.0]))[:, 0]
    assert np.ptp(psi) < 1e-3 and abs(abs(psi.mean()) - 1.0) < 2e-3
    scalar = rover.simulate(
        xr.Dataset({"cohesion": ("sample", 8000.0 + 2000.0 * psi.mean() * xi)}), scenario(side_slope)
    )
    by_field = rover.simulate(xr.Dataset({"cohesion_mode_1": ("sample", xi)}), long)
    assert set(scalar["status"].values) == set(by_field["status"].values) == {"ok"}
    a, b = final_xy(scalar), final_xy(by_field)
    spread = a.std(axis=0)
    # Mean and std of the final position within Monte Carlo error (one standard error) ...
    assert (np.abs(a.mean(axis=0) - b.mean(axis=0)) < spread / np.sqrt(N)).all()
    assert (np.abs(a.std(axis=0) - b.std(axis=0)) < spread / np.sqrt(2 * (N - 1))).all()
    # ... and in fact sample by sample, to a few percent of the spread.
    assert np.abs(a - b).max() < 0.05 * spread.max()

    # Correlated over 0.1 m (a fifth of the 0.45 m driven): the drift down the slope, set by the
    # cohesion the wheels meet along the way, averages out. (The spread along the heading grows:
    # the four wheels meet different soils and the rover yaws.)
    short = scenario(side_slope, 0.1)
    names = [name for name in rover.parameters(short) if name.startswith("cohesion_mode_")]
    assert len(names) > 100
    modes = np.random.default_rng(4).standard_normal((N, len(names)))
    averaged = rover.simulate(xr.Dataset({k: ("sample", modes[:, i]) for i, k in enumerate(names)}), short)
    assert set(averaged["status"].values) == {"ok"}
    c = final_xy(averaged)
    assert c[:, 1].std() < 0.7 * b[:, 1].std()


@pytest.mark.parametrize("distribution", ["normal", "lognormal"])
def test_a_field_realised_on_the_grid_reads_as_the_expansion(distribution: str) -> None:
    """WheelSoils' per-batch grid realisation, read bilinearly, is RandomField.values_per_sample."""
    from uqmob.fields import RandomField, parse_field
    from uqmob_numpy_rover.ground import WheelSoils
    from uqmob_terramechanics.soil import get_soil

    x, y = np.linspace(-5.0, 35.0, 161), np.linspace(-10.0, 10.0, 81)
    table = {
        "mean": 8000.0,
        "std": 1000.0,
        "correlation_length_m": 3.0,
        "n_modes": 20,
        "distribution": distribution,
    }
    field = RandomField(parse_field("cohesion", table), x, y)
    rng = np.random.default_rng(5)
    xi = rng.standard_normal((30, 20))
    px, py = rng.uniform(-6.0, 36.0, (30, 4)), rng.uniform(-11.0, 11.0, (30, 4))  # some beyond the map
    soil = get_soil("lunar-simulant")
    exact = WheelSoils(soil, 30, fields={"cohesion": (field, xi)}).at(px, py).cohesion
    fast = WheelSoils(soil, 30, fields={"cohesion": (field, xi)}, grid=(x, y)).at(px, py).cohesion
    np.testing.assert_allclose(fast, exact, rtol=1e-12)
    np.testing.assert_allclose(exact, field.values_per_sample(xi, px, py), rtol=0, atol=0)
