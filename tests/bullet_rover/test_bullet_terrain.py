"""bullet-rover on terrain maps: the compiled ground against the terrain objects and numpy-rover's
geometry, the heightfield, the tilted-plane and flat heightmaps against the planes they sample, the
off-map status, soil maps and random fields, and a crater-wall drive against numpy-rover."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from scipy.spatial.transform import Rotation

from uqmob.errors import UserInputError
from uqmob.fields import RandomField, parse_field
from uqmob_bullet_rover._compiled import (
    bilinear,
    nearest_rows,
    terrain_wheel_kinematics,
    wheel_kinematics,
)
from uqmob_bullet_rover.backend import BulletRover
from uqmob_bullet_rover.client import fresh_world, import_pybullet
from uqmob_bullet_rover.ground import Ground
from uqmob_bullet_rover.heightfield import load_ground
from uqmob_bullet_rover.multibody import steered_axles
from uqmob_bullet_rover.traverse import run_traverse
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.frames import Slope
from uqmob_numpy_rover.ground import GroundModel
from uqmob_numpy_rover.simulation import OFF_MAP, Drive
from uqmob_numpy_rover.vehicle import Vehicle, mass_properties
from uqmob_terrain import HeightmapTerrain, PlaneTerrain, SoilClassMap
from uqmob_terrain.scenario import StartPose
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import get_soil

DATA = Path(__file__).parents[2] / "studies" / "data" / "terrain"
CRATER = HeightmapTerrain.from_file(DATA / "crater.nc")
RNG = np.random.default_rng(16)
ONE = xr.Dataset({"cohesion": ("sample", [7600.0])})


def heightmap(name: str) -> dict[str, str]:
    return {"type": "heightmap", "file": str(DATA / name)}


# -- the compiled ground equals the terrain objects and numpy-rover's geometry -----------------------


def test_keys_kernel_equals_the_heightmaps_interpolation_on_and_off_the_map() -> None:
    ground = Ground(CRATER, 0.055)
    x, y = RNG.uniform(-6.0, 36.0, 500), RNG.uniform(-11.0, 11.0, 500)  # some beyond the edges
    height, normal = ground.under(x, y)
    expected_height, expected_normal = CRATER.height_and_normal(x, y)
    np.testing.assert_allclose(height, expected_height, rtol=0, atol=1e-13)
    np.testing.assert_allclose(normal, expected_normal, rtol=0, atol=1e-13)
    assert ground._grid is not None  # the compiled path, not the fallback
    spline = HeightmapTerrain(CRATER.x, CRATER.y, CRATER.elevation, method="spline")
    h, _ = Ground(spline, 0.055).under(x[:5], y[:5])  # any other terrain: through its methods
    np.testing.assert_allclose(h, spline.height(x[:5], y[:5]), atol=1e-15)


def test_tangent_plane_kinematics_reduce_to_the_planar_kernel_on_a_plane() -> None:
    rotation = Rotation.from_euler("zyx", [15.0, 4.0, -9.0], degrees=True).as_matrix()
    axles = steered_axles(np.deg2rad([12.0, 12.0, 0.0, -3.0]))
    normal = Slope(20.0, 35.0).normal
    centres, velocities, spins = (RNG.normal(size=(4, 3)) * 0.1 for _ in range(3))
    planar = wheel_kinematics(rotation, centres, velocities, spins, axles, normal, 0.055)
    tangent = terrain_wheel_kinematics(
        rotation, centres, velocities, spins, axles, np.tile(normal, (4, 1)), np.zeros(4), 0.055
    )
    for a, b in zip(planar, tangent, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)


def test_ground_under_the_wheels_is_numpy_rovers() -> None:
    """Contact points, normals, plane offsets, map check and tilt normal, as GroundModel gives them."""
    offsets = mass_properties(Vehicle(), 1).wheel_offsets
    model = GroundModel(CRATER, offsets, 0.055)
    ground = Ground(CRATER, 0.055)
    for x, y, yaw in [(15.0, -4.0, 0.0), (9.3, 2.2, 40.0), (34.9, 0.0, 0.0)]:
        rotation = Rotation.from_euler("zyx", [yaw, 3.0, -7.0], degrees=True).as_matrix()[None]
        position = np.array([[x, y, float(CRATER.height(x, y)) + 0.1]])
        centres = model.centres(position, rotation)
        first = model.evaluate(position, rotation)
        second = model.evaluate(position, rotation, first.normals)
        mine_first = ground.at(centres[0], None)
        mine = ground.at(centres[0], mine_first.normals)
        for theirs, ours in ((first, mine_first), (second, mine)):
            np.testing.assert_allclose(ours.normals, theirs.normals[0], atol=1e-13)
            np.testing.assert_allclose(ours.offsets, theirs.offsets[0], atol=1e-13)
            np.testing.assert_allclose(ours.foot_x, theirs.contact_x[0], atol=1e-15)
            np.testing.assert_allclose(ours.tilt_normal, theirs.tilt_normal[0], atol=1e-13)
            assert ours.inside == bool(theirs.inside.all())
    assert not mine.inside  # the last pose has wheels beyond x = 35 m


@pytest.mark.parametrize(
    ("kernel", "distribution"),
    [("squared-exponential", "normal"), ("exponential", "lognormal")],
)
def test_bilinear_grid_realisation_is_the_separable_field(kernel: str, distribution: str) -> None:
    spec = parse_field(
        "cohesion",
        {"mean": 8000.0, "std": 1500.0, "correlation_length_m": 3.0, "kernel": kernel, "n_modes": 12,
         "distribution": distribution},
    )  # fmt: skip
    field = RandomField(spec, CRATER.x, CRATER.y)
    assert field.expansion.method == "separable"
    xi = RNG.standard_normal((1, 12))
    grid = field.grid_values(xi)[0]
    x, y = RNG.uniform(-5.0, 35.0, 200), RNG.uniform(-10.0, 10.0, 200)
    log = distribution == "lognormal"
    values = bilinear(np.log(grid) if log else grid, CRATER.x, CRATER.y, x, y)
    got = np.exp(values) if log else values
    np.testing.assert_allclose(got, field.values(xi, x, y)[0], rtol=1e-12)


# -- the Bullet heightfield --------------------------------------------------------------------------


def test_heightfield_sits_on_the_maps_heights_and_touches_nothing() -> None:
    p = import_pybullet()
    # Interior grid points: a ray straight down the map's very edge may miss it.
    i, j = RNG.integers(1, len(CRATER.x) - 1, 40), RNG.integers(1, len(CRATER.y) - 1, 40)
    rays = (
        [[CRATER.x[a], CRATER.y[b], 5.0] for a, b in zip(i, j, strict=True)],
        [[CRATER.x[a], CRATER.y[b], -5.0] for a, b in zip(i, j, strict=True)],
    )
    client = fresh_world((0.0, 0.0, -9.81), 1e-3)
    body = load_ground(p, client, CRATER, collide=True)
    hits = p.rayTestBatch(*rays, physicsClientId=client)
    assert {h[0] for h in hits} == {body}
    # Bullet stores heights in single precision: 1e-7 of a metre-sized map.
    np.testing.assert_allclose([h[3][2] for h in hits], CRATER.elevation[i, j], atol=1e-6)
    client = fresh_world((0.0, 0.0, -9.81), 1e-3)
    load_ground(p, client, CRATER)
    assert {h[0] for h in p.rayTestBatch(*rays, physicsClientId=client)} == {-1}  # no collisions


@pytest.mark.parametrize("terrain", [CRATER, PlaneTerrain(10.0)], ids=["heightfield", "plane"])
def test_the_ground_body_changes_no_result(terrain: object) -> None:
    common = dict(
        vehicle=Vehicle(), soil=get_soil("lunar-simulant"), model=load_terrain_model("ishigami-wheel"),
        slope=Slope(10.0), drive=Drive(np.full(4, 0.3), np.zeros(4)), duration=0.4, dt=0.02,
        output_interval=0.2, terrain=terrain, start=StartPose(15.0, -4.0, 0.0),
    )  # fmt: skip
    shown = run_traverse(**common, show_ground=True)  # type: ignore[arg-type]
    hidden = run_traverse(**common, show_ground=False)  # type: ignore[arg-type]
    assert shown.status == hidden.status == ["ok"]
    for name in ("position", "roll_pitch_yaw", "sinkage", "wheel_forces", "energy"):
        np.testing.assert_array_equal(getattr(shown, name), getattr(hidden, name), err_msg=name)


# -- heightmaps that are planes ---------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_tilted_plane_heightmap_reproduces_the_planar_slope(soil: str) -> None:
    """Issue 16's check at its full 60 s (two 60 s Bullet runs, about 6 s each on a quiet machine)."""
    scenario = {"soil": soil, "duration_s": 60.0, "dt_s": 0.02, "output_interval_s": 5.0}
    plane = BulletRover().simulate(ONE, scenario)
    tilted = BulletRover().simulate(ONE, {**scenario, "terrain": heightmap("tilted-plane-10deg.nc")})
    assert plane["status"].values[0] == tilted["status"].values[0] == "ok"
    assert np.hypot(float(plane["x"][0, -1]), float(plane["y"][0, -1])) > 0.5  # it drove
    # 1 mm is the tolerance; measured 1.4e-15 m (lunar simulant) and 1.1e-15 m (Toyoura
    # sand): round-off, so the whole path is held to a micrometre.
    final = np.array([float(tilted[v][0, -1] - plane[v][0, -1]) for v in ("x", "y", "z")])
    assert np.linalg.norm(final) < 1e-3
    for name in ("x", "y", "z"):
        assert float(abs(plane[name] - tilted[name]).max()) < 1e-6, name
    for name in ("roll", "pitch", "yaw", "slip_ratio", "sinkage", "energy"):
        np.testing.assert_allclose(tilted[name], plane[name], rtol=1e-6, atol=1e-9, err_msg=name)


def test_flat_heightmap_equals_flat_ground() -> None:
    scenario = {"slope_deg": 0.0, "duration_s": 3.0, "dt_s": 0.02, "steering_deg": [5.0, 5.0, -5.0, -5.0]}
    plane = BulletRover().simulate(ONE, scenario)
    flat = BulletRover().simulate(ONE, {**scenario, "terrain": heightmap("flat.nc")})
    assert flat["status"].values[0] == "ok" and float(flat["yaw"][0, -1]) > 0.3  # turning left
    for name in ("x", "y", "z", "roll", "pitch", "yaw", "sinkage", "fz"):
        np.testing.assert_allclose(flat[name], plane[name], rtol=1e-9, atol=1e-12, err_msg=name)


# -- leaving the map, soil maps, random fields --------------------------------------------------------


def test_a_rover_driving_off_the_map_stops_with_numpy_rovers_status() -> None:
    """Started with the front wheels 4.5 cm inside the map's +x edge, heading out: their contact
    points leave the map after about 4 s. numpy-rover checks once per 20 ms step, Bullet at every
    2 ms step."""
    scenario = {
        "duration_s": 5.0, "dt_s": 0.02, "output_interval_s": 0.5, "terrain": heightmap("flat.nc"),
        "start": {"x": 34.79, "y": 0.0, "heading_deg": 0.0},
    }  # fmt: skip
    bullet = BulletRover().simulate(ONE, scenario)
    numpy_rover = NumpyRover().simulate(ONE, scenario)
    status, reference = str(bullet["status"].values[0]), str(numpy_rover["status"].values[0])
    assert status.startswith(f"{OFF_MAP} at t = ") and reference.startswith(f"{OFF_MAP} at t = ")
    t, t_ref = (float(s.split("t = ")[1].split(" s")[0]) for s in (status, reference))
    assert 3.0 < t < 5.0 and abs(t - t_ref) <= 0.02 + 1e-9
    assert np.isnan(bullet["x"][0, -1]) and not np.isnan(bullet["x"][0, 0])


def test_a_soil_map_of_one_class_is_the_uniform_soil() -> None:
    x, y = np.linspace(10.0, 20.0, 21), np.linspace(-8.0, 0.0, 17)
    one_class = SoilClassMap(x, y, np.ones((21, 17), dtype=int), {1: "lunar-simulant"})
    common = dict(
        vehicle=Vehicle(), soil=get_soil("lunar-simulant").replace(cohesion=7600.0),
        model=load_terrain_model("ishigami-wheel"), slope=Slope(10.0),
        drive=Drive(np.full(4, 0.3), np.zeros(4)), duration=1.0, dt=0.02, output_interval=0.5,
        terrain=CRATER, start=StartPose(15.0, -4.0, 0.0), base_soil=get_soil("lunar-simulant"),
    )  # fmt: skip
    uniform = run_traverse(**common)  # type: ignore[arg-type]
    mapped = run_traverse(**common, soil_map=one_class)  # type: ignore[arg-type]
    assert uniform.status == mapped.status == ["ok"]
    for name in ("position", "roll_pitch_yaw", "sinkage", "wheel_forces"):
        np.testing.assert_allclose(getattr(mapped, name), getattr(uniform, name), rtol=1e-12, atol=1e-15)


def test_a_random_field_drives_like_numpy_rover() -> None:
    """A cohesion field of 5 KL modes on the tilted plane, 2 s: both backends read the same soil
    under every wheel (numpy-rover at 2 ms steps, so that only the dynamics differ)."""
    inputs = xr.Dataset({f"cohesion_mode_{k}": ("sample", [(-1.0) ** k]) for k in range(1, 6)})
    scenario = {
        "duration_s": 2.0, "dt_s": 0.002, "output_interval_s": 0.5,
        "terrain": heightmap("tilted-plane-10deg.nc"),
        "fields": {"cohesion": {"mean": 8000.0, "std": 2000.0, "correlation_length_m": 2.0, "n_modes": 5}},
    }  # fmt: skip
    bullet = BulletRover().simulate(inputs, scenario)
    numpy_rover = NumpyRover().simulate(inputs, scenario)
    uniform = BulletRover().simulate(ONE.assign(cohesion=("sample", [8000.0])), {**scenario, "fields": None})
    assert bullet["status"].values[0] == numpy_rover["status"].values[0] == "ok"
    # The cross-backend tolerances at short steps (test_bullet_vs_numpy): 0.5 mm, 1e-3 of slip.
    tolerances = {"x": 5e-4, "y": 5e-4, "z": 5e-4, "slip_ratio": 1e-3, "sinkage": 1e-6}
    for name, tolerance in tolerances.items():
        assert float(abs(bullet[name] - numpy_rover[name]).max()) < tolerance, name
    # The field matters: the cohesion under the wheels is about 6600 Pa, and the path and slip
    # differ from the uniform 8000 Pa's by several times those tolerances (1.5 mm, 0.02).
    assert float(abs(bullet["y"] - uniform["y"]).max()) > 2 * tolerances["y"]
    assert float(abs(bullet["slip_ratio"] - uniform["slip_ratio"]).max()) > 5 * tolerances["slip_ratio"]


# -- a crater wall against numpy-rover --------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_crater_wall_traverse_agrees_with_numpy_rover(soil: str) -> None:
    """10 s along the crater's south inner wall (12 deg, curving) at the tolerances of
    test_bullet_vs_numpy's planar traverses: 2 cm of path, 0.03 of mean slip, 2 deg of attitude.
    Measured: 1.1 mm / 0.0015 / 0.03 deg on the lunar simulant, 0.5 mm / 0.0002 / 0.006 deg on
    Toyoura sand (numpy-rover's 20 ms step against Bullet's 2 ms)."""
    scenario = {
        "soil": soil, "duration_s": 10.0, "dt_s": 0.02, "terrain": heightmap("crater.nc"),
        "start": {"x": 15.0, "y": -4.0, "heading_deg": 0.0},
    }  # fmt: skip
    # Each soil's own cohesion (8 kPa on Toyoura sand would need shorter steps, docs/rover.md), off-nominal.
    nominal = BulletRover().parameters(scenario)["cohesion"].nominal
    inputs = xr.Dataset({"cohesion": ("sample", [0.95 * nominal])})
    bullet = BulletRover().simulate(inputs, scenario)
    numpy_rover = NumpyRover().simulate(inputs, scenario)
    assert bullet["status"].values.tolist() == numpy_rover["status"].values.tolist() == ["ok"]
    assert float(numpy_rover["x"][0, -1]) - 15.0 > 0.05  # it drove
    path = np.hypot(bullet["x"] - numpy_rover["x"], bullet["y"] - numpy_rover["y"])
    assert float(path.max()) < 0.02
    assert float(abs(bullet["z"] - numpy_rover["z"]).max()) < 0.02
    mean_slip = [float(ds["slip_ratio"].mean()) for ds in (bullet, numpy_rover)]
    assert abs(mean_slip[0] - mean_slip[1]) < 0.03, mean_slip
    for angle in ("roll", "pitch", "yaw"):
        assert float(abs(bullet[angle] - numpy_rover[angle]).max()) < 2.0, angle


def test_the_gui_option_is_checked_and_says_when_there_is_no_display(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(UserInputError, match=r"bullet-rover option gui = 'yes': must be true or false"):
        BulletRover(gui="yes")  # type: ignore[arg-type]
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr(sys, "platform", "linux")
    # Without a display pybullet would end the process: the backend refuses first, in words.
    with pytest.raises(UserInputError, match=r"gui = true: no display .*DISPLAY is not set.*run without it"):
        BulletRover(gui=True).simulate(ONE, {"duration_s": 0.1, "output_interval_s": 0.1, "dt_s": 0.01})


def test_crossing_into_another_soil_class_drives_like_numpy_rover(tmp_path: Path) -> None:
    """Flat map, lunar simulant up to x = 0.25 m and Toyoura sand beyond (nearest cell of a 0.1 m
    class grid): at 1 rad/s the front wheels cross after about 2 s, the rear ones never. Both
    backends at 2 ms steps, 3 s. (A start with wheels on both soils starts every wheel at their mean
    static sinkage, and the backends then part in the settling: kept clear of here.)"""
    x, y = np.linspace(-1.0, 2.0, 31), np.linspace(-1.0, 1.0, 21)
    classes = np.where(x[:, None] < 0.3, 1, 2) + 0 * y[None, :]
    soil_map = xr.Dataset(
        {"soil_class": (("x", "y"), classes.astype(np.int8))},
        coords={"x": ("x", x, {"units": "m"}), "y": ("y", y, {"units": "m"})},
    )
    soil_map.to_netcdf(tmp_path / "split.nc")
    scenario = {
        "duration_s": 3.0, "dt_s": 0.002, "output_interval_s": 0.5, "wheel_speed_rad_s": 1.0,
        "terrain": heightmap("flat.nc"), "start": {"x": 0.0, "y": 0.0, "heading_deg": 0.0},
        "soil_map": {"file": str(tmp_path / "split.nc"), "classes": {1: "lunar-simulant", 2: "toyoura-sand"}},
    }  # fmt: skip
    bullet = BulletRover().simulate(ONE, scenario)
    numpy_rover = NumpyRover().simulate(ONE, scenario)
    uniform = BulletRover().simulate(ONE, {**scenario, "soil_map": None})
    assert bullet["status"].values[0] == numpy_rover["status"].values[0] == "ok"
    for name, tolerance in {"x": 5e-4, "y": 5e-4, "z": 5e-4}.items():
        assert float(abs(bullet[name] - numpy_rover[name]).max()) < tolerance, name
    # The slip and sinkage at the short-step tolerances away from the crossing (at 2.5 s the front
    # wheels are in its transient, which a step sooner or later shifts: 0.004 of slip there).
    steady = [0.0, 0.5, 1.0, 1.5, 2.0, 3.0]
    # (sinkage: 10 um, 0.13 % of the 8 mm the front wheels sink into the sand; measured 3 um)
    for name, tolerance in {"slip_ratio": 1e-3, "sinkage": 1e-5}.items():
        gap = abs(bullet[name] - numpy_rover[name])
        assert float(gap.sel(time=steady).max()) < tolerance, name
        assert float(gap.max()) < 10 * tolerance, name
    # Into the weaker soil, the slip rises (0.32 to 0.44).
    assert float(bullet["slip_ratio"][0, -1].mean()) > float(bullet["slip_ratio"][0, 2].mean()) + 0.05
    front, rear = ["front_left", "front_right"], ["rear_left", "rear_right"]
    end = bullet.isel(time=-1)
    crossed = abs(end["sinkage"] - uniform.isel(time=-1)["sinkage"])
    assert float(crossed.sel(wheel=front).min()) > 1e-3  # the front wheels sink into the sand
    assert float(crossed.sel(wheel=rear).max()) < float(crossed.sel(wheel=front).min()) / 10


def test_compiled_soil_class_lookup_is_the_maps() -> None:
    soil_map = SoilClassMap.from_file(DATA / "crater-soil.nc", {1: "lunar-simulant", 2: "toyoura-sand"})
    x, y = soil_map.x, soil_map.y
    rows = np.ascontiguousarray(np.searchsorted(soil_map.codes, soil_map.classes))
    axes = (x[0], (x[-1] - x[0]) / (x.size - 1), x.size, y[0], (y[-1] - y[0]) / (y.size - 1), y.size)
    px, py = RNG.uniform(10.0, 20.0, 400), RNG.uniform(-9.0, -1.0, 400)  # around the weak patch
    px[:50] = x[RNG.integers(0, x.size, 50)] + 0.25  # exactly half-way between nodes
    out = np.full(400, -1, dtype=rows.dtype)
    assert nearest_rows(rows, *axes, px, py, out)
    np.testing.assert_array_equal(out, soil_map.rows_at(px, py))
    assert 0 < out.sum() < out.size  # both classes met
    assert not nearest_rows(rows, *axes, px, py, out)  # unchanged
