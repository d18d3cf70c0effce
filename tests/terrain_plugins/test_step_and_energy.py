"""A third party's terrain models through both rovers: the automatic step, the energy audit, the check.

The models (``plugin/``) are installed with pip as a third party's package would be: issue 14's
simple traction model, which the default steps were not tuned for, and a model that pushes a
wheel the way it slips (it does work on the rover).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob.errors import ConformanceError
from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.scenario import parse_scenario
from uqmob_numpy_rover.simulation import run
from uqmob_numpy_rover.step_size import StepSizeError, StepSizeWarning
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import SOIL_PRESETS
from uqmob_terramechanics.testing import check_terrain_model

pytestmark = pytest.mark.usefixtures("terrain_plugins")

SIMPLE = "test-simple-traction"
FLAT_SAND = {"soil": "toyoura-sand", "slope_deg": 0.0, "duration_s": 3.0, "output_interval_s": 0.5}
RIM_SPEED = 0.3 * 0.055  # the paper's wheels at 0.3 rad/s [m/s]
#: Around the sand's nominal values: the audit must flag every one of them at the old step.
OFF_NOMINAL = xr.Dataset(
    {
        "friction_angle": ("sample", [38.0, 34.0, 42.0]),
        "cohesion": ("sample", [80.0, 70.0, 90.0]),
        "body_mass": ("sample", [12.2, 11.5, 13.0]),
    }
)


def _final_position(out: xr.Dataset) -> np.ndarray:
    return np.stack([out[name].values[:, -1] for name in ("x", "y", "z")], axis=-1)


def _speed_over_the_last_second(out: xr.Dataset) -> np.ndarray:
    return np.hypot(out["x"][:, -1] - out["x"][:, -3], out["y"][:, -1] - out["y"][:, -3]).values / 1.0


@pytest.mark.slow
def test_numpy_rover_picks_a_step_at_which_halving_moves_the_rover_less_than_a_millimetre() -> None:
    rover = NumpyRover(terrain_model=SIMPLE)
    choice = rover.step_choice(FLAT_SAND)
    assert choice.auto and choice.converged and choice.dt_s < 0.02 / 8  # 20 ms is far too long
    # Checked here, not read from the search: the chosen step against half of it, and the physics.
    inputs = OFF_NOMINAL.isel(sample=[0])
    at_step = rover.simulate(inputs, {**FLAT_SAND, "dt_s": choice.dt_s})
    halved = rover.simulate(inputs, {**FLAT_SAND, "dt_s": choice.dt_s / 2.0})
    assert np.linalg.norm(_final_position(at_step) - _final_position(halved)) < 1e-3
    assert at_step["status"].values.tolist() == ["ok"]
    speed = _speed_over_the_last_second(at_step)
    assert 0.5 * RIM_SPEED < speed[0] < RIM_SPEED  # slower than its rims on flat ground, but driving
    # dt_s = "auto" runs at that step.
    auto = rover.simulate(inputs, FLAT_SAND)
    np.testing.assert_array_equal(_final_position(auto), _final_position(at_step))
    assert auto.attrs["dt_s"] == choice.dt_s


def test_the_old_20_ms_step_is_flagged_by_the_energy_audit_on_every_run() -> None:
    """At 20 ms the linearly implicit step overshoots the traction: ~3 x rim speed, slip -1."""
    rover = NumpyRover(terrain_model=SIMPLE)
    flat = rover.simulate(OFF_NOMINAL, {**FLAT_SAND, "dt_s": 0.02})
    assert (_speed_over_the_last_second(flat) > 2.0 * RIM_SPEED).all()  # faster than its wheels turn
    slope = rover.simulate(OFF_NOMINAL, {**FLAT_SAND, "slope_deg": 10.0, "dt_s": 0.02})
    for out in (flat, slope):
        statuses = out["status"].values.tolist()
        assert all(s.startswith("unphysical: energy gained ") for s in statuses), statuses


def test_bullet_rover_at_its_old_2_ms_step_ends_uphill_and_is_flagged() -> None:
    """Issue 14's bullet-rover case: nominal sand, 10 deg side slope, 2 ms Bullet steps."""
    out = BulletRover(terrain_model=SIMPLE).simulate(
        OFF_NOMINAL.isel(sample=[0]), {**FLAT_SAND, "slope_deg": 10.0, "dt_s": 0.02}
    )
    assert out["y"].values[0, -1] > 0.0  # ended uphill: the energy came from nowhere
    assert out["status"].values[0].startswith("unphysical: energy gained ")


@pytest.mark.slow
def test_bullet_rover_picks_a_converged_bullet_step_and_agrees_with_numpy_rover() -> None:
    scenario = {**FLAT_SAND, "duration_s": 1.5}
    choice = BulletRover(terrain_model=SIMPLE).step_choice(scenario)
    assert choice.auto and choice.converged and choice.dt_s < 0.002  # its 2 ms is too long
    assert choice.changes_m[-1] < 1e-3
    bullet = BulletRover(terrain_model=SIMPLE).simulate(OFF_NOMINAL.isel(sample=[0]), scenario)
    numpy_rover = NumpyRover(terrain_model=SIMPLE).simulate(OFF_NOMINAL.isel(sample=[0]), scenario)
    assert bullet.attrs["dt_s"] == choice.dt_s
    assert bullet["status"].values.tolist() == numpy_rover["status"].values.tolist() == ["ok"]
    # two integrators, each at its own converged step, end within a millimetre of each other
    assert np.linalg.norm(_final_position(bullet) - _final_position(numpy_rover)) < 1e-3
    assert _speed_over_the_last_second(bullet)[0] < RIM_SPEED


def test_a_fixed_step_that_has_not_converged_warns_and_the_floor_stops_the_search() -> None:
    rover = NumpyRover(terrain_model=SIMPLE)
    short = {**FLAT_SAND, "duration_s": 1.0}
    with pytest.warns(StepSizeWarning, match=r"dt_s = 0\.02 s has not converged"):
        assert rover.warm_up({**short, "dt_s": 0.02}) == {"dt_s": 0.02}
    with pytest.raises(StepSizeError, match=r"dt_s = auto: no step from 0\.02 s down to the floor") as caught:
        NumpyRover(terrain_model=SIMPLE, min_step_s=0.004).warm_up(short)
    assert "halving 0.02, 0.01 s moved a final position by" in str(caught.value)
    # and a study whose step converges is told which one it runs at
    assert NumpyRover(terrain_model=SIMPLE).warm_up(short)["dt_s"] < 0.0025


@pytest.mark.parametrize("model", ["ishigami-wheel", SIMPLE])
def test_locked_wheels_on_the_slope_and_a_coasting_rover_never_gain_energy(model: str) -> None:
    """Wheels locked on the 10 deg slope; pushed at three times its rim speed on flat ground, the
    wheels braking it. The audit stays silent and the energy really falls."""
    rover = NumpyRover(terrain_model=model)
    for scenario, push in (
        ({"soil": "toyoura-sand", "slope_deg": 10.0, "wheel_speed_rad_s": 0.0}, 0.0),
        ({"soil": "lunar-simulant", "slope_deg": 0.0}, 3.0 * RIM_SPEED),
    ):
        resolved = rover.resolve_scenario({**scenario, "dt_s": 0.005})
        sc = parse_scenario(resolved)
        values = {k: np.array([p.nominal]) for k, p in rover.parameters(resolved).items()}
        system = rover.build_system(sc, values, 1)
        start = system.initial_state()
        velocity = start.velocity + push * start.rotation[:, :, 0]
        state = RoverState(
            start.position, start.rotation, velocity, start.angular_velocity, start.wheel_angle
        )
        traj = run(system, 2.0, sc.dt_s, 0.1, state=state)
        assert traj.status == ["ok"], traj.status
        before = system.mechanical_energy(state)[0]
        after = system.mechanical_energy(traj.final_state)[0]
        motors = traj.energy[0, -1]
        if push:  # braked to its rim speed, then driven: it gained less than the motors put in
            assert after - before < motors
        else:  # locked: no motor work, and it can only lose height
            assert motors == 0.0 and after <= before
    bullet = BulletRover(terrain_model=model).simulate(
        OFF_NOMINAL.isel(sample=[0]),
        {
            "soil": "toyoura-sand",
            "slope_deg": 10.0,
            "wheel_speed_rad_s": 0.0,
            "duration_s": 1.0,
            "dt_s": 0.01,
        },
    )
    assert bullet["status"].values.tolist() == ["ok"] and float(bullet["energy"][0, -1]) == 0.0


def test_the_energy_output_is_the_integral_of_torque_times_wheel_speed() -> None:
    """Against the recorded torques, integrated independently (outputs at every step)."""
    rover = NumpyRover()
    out = rover.simulate(
        OFF_NOMINAL.isel(sample=[0]), {"duration_s": 2.0, "dt_s": 0.02, "output_interval_s": 0.02}
    )
    power = (out["torque"] * 0.3).sum("wheel").values[0]
    expected = np.concatenate([[0.0], np.cumsum(0.5 * 0.02 * (power[1:] + power[:-1]))])
    np.testing.assert_allclose(out["energy"].values[0], expected, rtol=1e-12, atol=1e-15)
    assert out["energy"].attrs["units"] == "J" and expected[-1] > 0.0


def test_check_terrain_model_catches_the_model_that_injects_energy() -> None:
    report = check_terrain_model(load_terrain_model(SIMPLE))
    assert report.soils == tuple(SOIL_PRESETS)
    with pytest.raises(ConformanceError) as caught:
        check_terrain_model(load_terrain_model("test-injecting"))
    message = str(caught.value)
    for soil in SOIL_PRESETS:
        assert f"InjectingTraction: check_no_net_work on {soil}: the soil does work on the wheel" in message
    # its side force pushes along the slip too, which the older check already saw
    assert "check_side_force_resists_slip" in message
