"""numpy-rover on terrain maps: heightmaps, soil maps, leaving the map, and the run cache of map files.

The expected values come from elsewhere: the planar slope of today's scenario (a heightmap of the
same plane must reproduce it), the uniform soil (a soil map of one class must equal it), the
terrain's own heights under the wheels (the pitch over a ridge), and the energy audit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from uqmob_numpy_rover.backend import NumpyRover
from uqmob_terrain import HeightmapTerrain

DATA = Path(__file__).parents[2] / "studies" / "data" / "terrain"
TILTED = {"type": "heightmap", "file": str(DATA / "tilted-plane-10deg.nc")}


def write_map(
    path: Path, x: np.ndarray, y: np.ndarray, name: str, values: np.ndarray, units: str | None
) -> Path:
    """A netCDF raster ``values[j, i]`` at ``(x[i], y[j])`` over coordinates in metres."""
    attrs = {} if units is None else {"units": units}
    xr.Dataset(
        {name: (("y", "x"), values, attrs)},
        coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})},
    ).to_netcdf(path)
    return path


def cohesion(*values: float) -> xr.Dataset:
    return xr.Dataset({"cohesion": ("sample", np.asarray(values, dtype=float))})


def final(out: xr.Dataset) -> np.ndarray:
    return np.stack([out[v].isel(time=-1).values for v in ("x", "y", "z")], axis=-1)


@pytest.mark.slow
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_the_tilted_plane_heightmap_reproduces_the_planar_slope(rover: NumpyRover, soil: str) -> None:
    """The 10 deg map rises toward +y (heading 0 of the planar slope): same 60 s traverse within 1 mm."""
    nominal = rover.parameters({"soil": soil})["cohesion"].nominal
    base = {"soil": soil, "duration_s": 60.0, "dt_s": 0.02, "output_interval_s": 5.0}
    plane = rover.simulate(cohesion(nominal), {**base, "slope_deg": 10.0})
    tilted = rover.simulate(cohesion(nominal), {**base, "terrain": TILTED})
    assert plane["status"].values.tolist() == tilted["status"].values.tolist() == ["ok"]
    assert np.abs(final(plane) - final(tilted)).max() < 1e-3
    # In fact to round-off: the cubic convolution reproduces a plane exactly.
    for name in ("x", "y", "z", "roll", "pitch", "yaw", "slip_ratio", "sinkage"):
        np.testing.assert_allclose(tilted[name].values, plane[name].values, rtol=1e-7, atol=1e-9)


def test_a_flat_heightmap_equals_flat_ground(rover: NumpyRover) -> None:
    base = {"duration_s": 5.0, "dt_s": 0.02, "steering_deg": [5.0, 5.0, -5.0, -5.0]}
    flat = rover.simulate(cohesion(7000.0, 9000.0), {**base, "slope_deg": 0.0})
    mapped = rover.simulate(
        cohesion(7000.0, 9000.0), {**base, "terrain": {"type": "heightmap", "file": str(DATA / "flat.nc")}}
    )
    for name in ("x", "y", "z", "yaw", "slip_ratio", "slip_angle", "fz"):
        np.testing.assert_allclose(mapped[name].values, flat[name].values, rtol=1e-9, atol=1e-12)


def test_a_start_pose_on_the_plane_moves_and_turns_the_traverse(rover: NumpyRover) -> None:
    """On flat ground a start at (2, 1) facing +y is the origin's traverse, shifted and turned by 90 deg."""
    base = {"duration_s": 4.0, "dt_s": 0.02, "slope_deg": 0.0, "steering_deg": [4.0, 4.0, 0.0, 0.0]}
    origin = rover.simulate(cohesion(8000.0), base)
    moved = rover.simulate(cohesion(8000.0), {**base, "start": {"x": 2.0, "y": 1.0, "heading_deg": 90.0}})
    np.testing.assert_allclose(moved["x"].values, 2.0 - origin["y"].values, atol=1e-9)
    np.testing.assert_allclose(moved["y"].values, 1.0 + origin["x"].values, atol=1e-9)
    np.testing.assert_allclose(moved["yaw"].values, origin["yaw"].values + 90.0, atol=1e-7)


def _one_class_map(tmp_path: Path) -> Path:
    x, y = np.linspace(-2.0, 3.0, 11), np.linspace(-2.0, 2.0, 9)
    return write_map(tmp_path / "one.nc", x, y, "soil_class", np.ones((9, 11), dtype=np.int8), None)


@pytest.mark.parametrize("engine", ["numba", "numpy"])
def test_a_soil_map_of_one_class_equals_the_uniform_soil(tmp_path: Path, engine: str) -> None:
    rover = NumpyRover(engine=engine)
    path = _one_class_map(tmp_path)
    base = {"duration_s": 3.0, "dt_s": 0.02, "slope_deg": 10.0}
    inputs = cohesion(7000.0, 9000.0)
    uniform = rover.simulate(inputs, base)
    # The class is the scenario's soil, so it takes the samples' cohesion.
    mapped = rover.simulate(
        inputs, {**base, "soil_map": {"file": str(path), "classes": {"1": "lunar-simulant"}}}
    )
    for name in ("x", "y", "z", "roll", "slip_ratio", "sinkage", "fx", "fz", "torque", "energy"):
        np.testing.assert_allclose(mapped[name].values, uniform[name].values, rtol=1e-9, atol=1e-12)
    # A class of another soil gives that soil (the samples' cohesion does not apply to it).
    sand_cohesion = rover.parameters({"soil": "toyoura-sand"})["cohesion"].nominal
    sand = rover.simulate(cohesion(sand_cohesion), {**base, "soil": "toyoura-sand"})
    other = rover.simulate(
        inputs, {**base, "soil_map": {"file": str(path), "classes": {"1": "toyoura-sand"}}}
    )
    np.testing.assert_allclose(other["y"].values[0], sand["y"].values[0], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(other["y"].values[1], sand["y"].values[0], rtol=1e-9, atol=1e-12)


def test_the_analytic_jacobians_follow_a_soil_per_wheel(tmp_path: Path, make_system) -> None:
    path = _one_class_map(tmp_path)
    system, _ = make_system({"soil_map": {"file": str(path), "classes": {"1": "lunar-simulant"}}}, n=2)
    assert system.jacobian_method == "analytic" and system.per_wheel_derivatives is not None
    rover_fd = NumpyRover(jacobian="finite-difference")
    base = {
        "duration_s": 2.0,
        "dt_s": 0.02,
        "soil_map": {"file": str(path), "classes": {"1": "toyoura-sand"}},
    }
    exact = NumpyRover().simulate(cohesion(8000.0), base)
    differences = rover_fd.simulate(cohesion(8000.0), base)
    np.testing.assert_allclose(exact["y"].values, differences["y"].values, atol=1e-6)


def test_strong_into_weak_soil_raises_the_slip_where_the_wheels_cross(
    tmp_path: Path, rover: NumpyRover
) -> None:
    """Soil class 2 (weaker) from x = 0.3 m: the slip rises when the front wheels cross, again when the
    rear ones do; in between the front wheels, in the weak soil, pull less than the rear ones."""
    x, y = np.arange(-1.0, 3.0001, 0.05), np.arange(-1.0, 1.0001, 0.05)
    classes = (np.where(x[None, :] >= 0.3, 2, 1) + 0 * y[:, None]).astype(np.int8)
    path = write_map(tmp_path / "boundary.nc", x, y, "soil_class", classes, None)
    weak = {"preset": "lunar-simulant", "cohesion": 2000.0, "friction_angle": 30.0}
    out = rover.simulate(
        cohesion(8000.0),
        {
            "slope_deg": 0.0, "duration_s": 20.0, "dt_s": 0.02, "output_interval_s": 0.5,
            "wheel_speed_rad_s": 1.0,
            "soil_map": {"file": str(path), "classes": {"1": "lunar-simulant", "2": weak}},
        },
    )  # fmt: skip
    assert out["status"].values.tolist() == ["ok"]
    o = out.isel(sample=0)
    front_x = o["x"].values + 0.165  # contact points; cells are 5 cm, the boundary at 0.275 m
    rear_x = o["x"].values - 0.165
    t = o["time"].values
    t_front = t[np.argmax(front_x > 0.275)]
    t_rear = t[np.argmax(rear_x > 0.275)]
    assert 1.0 < t_front < t_rear < 19.0
    slip = o["slip_ratio"].values.mean(axis=1)
    before = slip[(t > 0.5) & (t < t_front - 0.5)]
    between = slip[(t > t_front + 1.0) & (t < t_rear - 0.5)]
    after = slip[t > t_rear + 1.0]
    assert before.max() + 0.05 < between.min() and between.max() + 0.05 < after.min()
    fx = o["fx"].values  # wheels: front_left, front_right, rear_left, rear_right
    front, rear = fx[:, :2].mean(axis=1), fx[:, 2:].mean(axis=1)
    assert np.abs(front - rear)[(t > 0.5) & (t < t_front - 0.5)].max() < 0.05
    assert (front - rear)[(t > t_front + 1.0) & (t < t_rear - 0.5)].max() < -0.2


def test_a_ridge_pitches_the_rover_up_then_down_and_the_energy_audit_stays_silent(
    tmp_path: Path, rover: NumpyRover
) -> None:
    x, y = np.arange(-1.0, 2.0001, 0.05), np.arange(-1.0, 1.0001, 0.05)
    z = 0.01 * np.exp(-((x[None, :] - 0.5) ** 2) / (2 * 0.25**2)) + 0.0 * y[:, None]
    path = write_map(tmp_path / "ridge.nc", x, y, "elevation", z, "m")
    out = rover.simulate(
        cohesion(8000.0),
        {
            "duration_s": 30.0,
            "dt_s": 0.02,
            "wheel_speed_rad_s": 1.0,
            "terrain": {"type": "heightmap", "file": str(path)},
        },
    )
    assert out["status"].values.tolist() == ["ok"]  # not "unphysical: energy gained ..."
    o = out.isel(sample=0)
    pitch = o["pitch"].values  # positive lowers the nose
    assert pitch.min() < -1.0 and pitch.max() > 1.0 and np.argmin(pitch) < np.argmax(pitch)
    # The pitch follows the ground under the front and rear wheels' contact points.
    ridge = HeightmapTerrain.from_file(path)
    xc = o["x"].values
    expected = -np.rad2deg(np.arctan((ridge.height(xc + 0.165, 0.0) - ridge.height(xc - 0.165, 0.0)) / 0.33))
    assert np.abs(pitch - expected).max() < 0.15


def test_a_rover_that_leaves_the_map_stops_off_map(rover: NumpyRover) -> None:
    out = rover.simulate(
        cohesion(8000.0),
        {
            "duration_s": 20.0, "dt_s": 0.02, "terrain": {"type": "heightmap", "file": str(DATA / "flat.nc")},
            "start": {"x": 34.7, "y": 0.0, "heading_deg": 0.0},
        },
    )  # fmt: skip
    status = str(out["status"].values[0])
    assert status.startswith("off map: a wheel left the terrain map at t = ")
    t_off = float(status.split("t = ")[1].split(" s")[0])
    # The front wheels' contact (0.165 m ahead) reaches x = 35 m after about 0.135 m of headway.
    x = out["x"].sel(time=slice(None, t_off - 0.5)).values[0]
    assert 34.7 + 0.1 < x[-1] + 0.165 < 35.0
    assert np.isnan(out["x"].values[0, -1])


def test_a_changed_map_file_changes_the_scenario_the_run_cache_keys_on(
    tmp_path: Path, rover: NumpyRover
) -> None:
    x, y = np.linspace(-2.0, 3.0, 11), np.linspace(-2.0, 2.0, 9)
    path = write_map(tmp_path / "dem.nc", x, y, "elevation", np.zeros((9, 11)), "m")
    scenario = {"terrain": {"type": "heightmap", "file": str(path)}}
    first = rover.resolve_scenario(scenario)
    assert first == rover.resolve_scenario(scenario)  # same content, same key
    write_map(path, x, y, "elevation", np.full((9, 11), 0.5), "m")
    second = rover.resolve_scenario(scenario)
    assert first["terrain"]["sha256"] != second["terrain"]["sha256"]
    # and the parsed terrain is the new one (the parse cache follows the file too)
    assert float(rover.output_template(second).sizes["time"]) > 0
    from uqmob_numpy_rover.scenario import parse_scenario

    assert float(parse_scenario(second).terrain.height(0.0, 0.0)) == pytest.approx(0.5)


def test_an_edited_map_file_never_reuses_cached_runs(tmp_path: Path, rover: NumpyRover) -> None:
    """The runner's cache context of a study follows the map file's content, not its name."""
    from uqmob.runner import study_run_context
    from uqmob.study import parse_study

    x, y = np.linspace(-2.0, 3.0, 11), np.linspace(-2.0, 2.0, 9)
    path = write_map(tmp_path / "dem.nc", x, y, "elevation", np.zeros((9, 11)), "m")
    study = parse_study(
        f"""
[study]
name = "map"
backend = "numpy-rover"
seed = 1
[scenario]
terrain = {{type = "heightmap", file = "{path}"}}
duration_s = 1.0
[parameters.cohesion]
distribution = "uniform"
lower = 7000.0
upper = 9000.0
[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 2
""",
        check_backend=False,
    )
    before = study_run_context(study, rover)
    assert study_run_context(study, rover) == before
    write_map(path, x, y, "elevation", 0.01 * np.ones((9, 11)), "m")
    assert study_run_context(study, rover) != before


def test_map_layers_give_the_map_on_one_grid(rover: NumpyRover) -> None:
    assert rover.map_layers({"slope_deg": 10.0}) is None
    layers = rover.map_layers(
        {
            "terrain": {"type": "heightmap", "file": str(DATA / "crater.nc")},
            "soil_map": {
                "file": str(DATA / "crater-soil.nc"),
                "classes": {"1": "lunar-simulant", "2": "toyoura-sand"},
            },
        }
    )
    assert (
        layers is not None
        and layers["elevation"].dims == ("y", "x")
        and layers["elevation"].attrs["units"] == "m"
    )
    crater = HeightmapTerrain.from_file(DATA / "crater.nc")
    assert float(layers["elevation"].sel(x=15.0, y=0.0)) == pytest.approx(
        float(crater.height(15.0, 0.0)), abs=1e-9
    )
    # the weak patch of crater-soil.nc: centred at (15, -5) m on the south inner wall
    assert (
        int(layers["soil_class"].sel(x=15.0, y=-5.0)) == 2
        and int(layers["soil_class"].sel(x=15.0, y=5.0)) == 1
    )
