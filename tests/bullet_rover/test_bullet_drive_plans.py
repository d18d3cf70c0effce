"""bullet-rover under drive plans: the rebuilt multibody keeps its motion, and a plan that changes
speed and steering mid-run drives as numpy-rover does when it is given the same commands leg by leg."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob_bullet_rover._compiled import hold_locked_wheels
from uqmob_bullet_rover.backend import BulletRover
from uqmob_bullet_rover.client import fresh_world, import_pybullet
from uqmob_bullet_rover.multibody import build_rover, change_wheel_speeds, resteer, set_wheel_speeds
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.scenario import parse_scenario
from uqmob_numpy_rover.simulation import Drive, RoverSystem, run
from uqmob_numpy_rover.vehicle import Vehicle

ONE = xr.Dataset({"cohesion": ("sample", [7600.0])})


def _link_states(p, rover):  # type: ignore[no-untyped-def]
    """Wheel centres, velocities and spins, (4, 9). With forward kinematics: after a step Bullet's
    cached link positions are those at the step's start, and a new body's are current."""
    states = p.getLinkStates(
        rover.body, list(rover.wheel_links), computeLinkVelocity=1, computeForwardKinematics=1,
        physicsClientId=rover.client,
    )  # fmt: skip
    return np.array([[*s[0], *s[6], *s[7]] for s in states])


def test_resteering_keeps_the_motion_and_turns_only_the_wheels() -> None:
    p = import_pybullet()
    client = fresh_world((0.0, 0.0, -9.81), 2e-3)
    rover = build_rover(p, client, Vehicle(), np.zeros(4), (1.0, 2.0, 0.1))
    set_wheel_speeds(p, rover, [0.3, 0.3, 0.3, 0.3])
    p.resetBaseVelocity(rover.body, [0.01, -0.02, 0.003], [0.02, 0.01, -0.05], physicsClientId=client)
    for _ in range(5):
        p.stepSimulation(physicsClientId=client)
    before = _link_states(p, rover)
    base = p.getBasePositionAndOrientation(rover.body, physicsClientId=client)
    same = resteer(p, rover, Vehicle(), np.zeros(4))
    np.testing.assert_allclose(_link_states(p, same), before, atol=1e-12)  # centres, velocities, spins
    np.testing.assert_allclose(np.hstack(p.getBasePositionAndOrientation(same.body, physicsClientId=client)),
                               np.hstack(base), atol=1e-15)  # fmt: skip
    steer = np.deg2rad([10.0, 8.0, -10.0, -8.0])
    turned = resteer(p, same, Vehicle(), steer)
    after = _link_states(p, turned)
    np.testing.assert_allclose(after[:, :3], before[:, :3], atol=1e-12)  # the wheels turn about their centres
    np.testing.assert_allclose(turned.axles[:, :2], [[-np.sin(d), np.cos(d)] for d in steer], atol=1e-15)
    np.testing.assert_array_equal(turned.wheel_speed_command, [0.3] * 4)
    joints = p.getJointStates(turned.body, list(turned.wheel_links), physicsClientId=client)
    change_wheel_speeds(p, turned, [0.1, 0.2, 0.3, 0.4])
    again = p.getJointStates(turned.body, list(turned.wheel_links), physicsClientId=client)
    np.testing.assert_allclose([j[0] for j in again], [j[0] for j in joints], atol=1e-15)  # angles kept
    np.testing.assert_allclose([j[1] for j in again], [0.1, 0.2, 0.3, 0.4], atol=1e-15)


@pytest.mark.slow
def test_a_straight_run_then_an_arc_drives_as_numpy_rover_does() -> None:
    """1 s straight at 0.3 rad/s, then 2 s on a left arc of radius 0.5 m at 0.4 rad/s, flat lunar
    simulant: the plan changes speed and steering at t = 1 s (the Bullet rover is rebuilt there).
    The reference is numpy-rover given each leg's commands (from the same plan) as constant
    commands, the second leg started from the first's final state. At numpy-rover's 5 ms step the
    dynamics agree to the short-step tolerances of test_bullet_vs_numpy (0.5 mm, 0.01 deg);
    measured 0.013 mm and 0.0013 deg of yaw; the motors' work agrees to 0.1 %."""
    dt = 0.005
    scenario = {
        "slope_deg": 0.0, "duration_s": 3.0, "dt_s": dt, "output_interval_s": 0.5,
        "drive": [
            {"duration_s": 1.0, "wheel_speed_rad_s": 0.3},
            {"duration_s": 2.0, "wheel_speed_rad_s": 0.4, "curvature_1_m": 2.0},
        ],
    }  # fmt: skip
    rover = BulletRover()
    bullet = rover.simulate(ONE, scenario)
    assert bullet["status"].values[0] == "ok"
    sc = parse_scenario(rover.resolve_scenario(scenario))
    commands = sc.commands()
    soil, vehicle = rover.sample_soil_and_vehicle(sc, {"cohesion": 7600.0})
    state, legs = None, []
    for start, duration in ((0.0, 1.0), (1.0, 2.0)):
        speed, steering = commands.at(start, np.zeros((1, 3)), np.zeros(1))
        system = RoverSystem(
            vehicle, soil, rover.model, sc.slope(), Drive(np.array(speed[0]), np.array(steering[0])), 1
        )
        legs.append(run(system, duration, dt, 0.5, state=state))
        state = legs[-1].final_state
    end = legs[-1]
    assert float(bullet["yaw"][0, -1]) > 3.0  # deg: it turned
    np.testing.assert_allclose([bullet["x"][0, -1], bullet["y"][0, -1]], end.position[0, -1, :2], atol=5e-4)
    assert abs(float(bullet["yaw"][0, -1]) - np.degrees(end.roll_pitch_yaw[0, -1, 2])) < 0.01
    # The first leg's path too, and the motors' work over both legs.
    np.testing.assert_allclose(bullet["x"][0, :3], legs[0].position[0, :, 0], atol=5e-4)
    work = legs[0].energy[0, -1] + end.energy[0, -1]
    np.testing.assert_allclose(float(bullet["energy"][0, -1]), work, rtol=5e-3)


@pytest.mark.slow
def test_waypoint_following_agrees_with_numpy_rover() -> None:
    """Two waypoints on flat ground, 40 s (the controller updates every 0.5 s, so the Bullet rover
    is rebuilt some 60 times): the same path and outputs as numpy-rover's own waypoint run, at the
    cross-backend tolerances (2 cm of path); measured 0.23 mm, and both arrive within 0.03 s."""
    scenario = {
        "slope_deg": 0.0, "duration_s": 40.0, "dt_s": 0.02, "output_interval_s": 1.0,
        "waypoints": [[0.2, 0.0], [0.35, 0.12]],
    }  # fmt: skip
    bullet = BulletRover().simulate(ONE, scenario)
    numpy_rover = NumpyRover().simulate(ONE, scenario)
    assert bullet["status"].values[0] == numpy_rover["status"].values[0] == "ok"
    assert set(bullet.data_vars) == set(numpy_rover.data_vars)  # cross_track_error, time_to_goal
    assert float(abs(bullet["x"] - numpy_rover["x"]).max()) < 0.02
    assert float(abs(bullet["y"] - numpy_rover["y"]).max()) < 0.02
    assert float(abs(bullet["cross_track_error"] - numpy_rover["cross_track_error"]).max()) < 0.002
    arrived = [float(ds["time_to_goal"][0]) for ds in (bullet, numpy_rover)]
    assert np.isfinite(arrived).all() and abs(arrived[0] - arrived[1]) < 1.0, arrived
    np.testing.assert_allclose(bullet["energy"], numpy_rover["energy"], rtol=0.01, atol=1e-3)


def test_held_locked_wheel_forces_settle_on_the_soils_and_leave_turning_wheels_alone() -> None:
    """A locked wheel on a stiff fading damper (c = 30,000 N s/m, 1/4 of the rover's mass, 2 ms):
    explicit, the velocity flips and grows; held, it settles at the creep speed where the damper
    balances the pull, the soil's own force."""
    mass, dt, c, pull = 13.4 / 4.0, 2e-3, 3.0e4, 5.0
    for hold in (False, True):
        v, previous, held = 0.0, np.zeros((1, 2)), np.zeros(1, dtype=bool)
        history = []
        for _ in range(400 if hold else 20):  # explicit, 20 steps grow it past any bound
            forces = np.array([[-c * v, 0.0, 30.0, 0.0]])
            if hold:
                hold_locked_wheels(
                    forces, np.array([[v, 0.0, 0.0]]), np.array([True]), previous, held, dt / mass
                )
            v += dt * (forces[0, 0] + pull) / mass
            history.append(v)
        if hold:
            np.testing.assert_allclose(history[-1], pull / c, rtol=1e-3)  # the creep speed, settled in 0.8 s
        else:
            assert abs(history[-1]) > 1.0  # explicit: unstable
    forces = np.array([[1.0, 2.0, 30.0, 0.1]] * 2)
    hold_locked_wheels(
        forces, np.zeros((2, 3)), np.array([False, True]), np.zeros((2, 2)), np.zeros(2, bool), 1.0
    )
    np.testing.assert_array_equal(forces, [[1.0, 2.0, 30.0, 0.1]] * 2)  # first step as computed


@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_a_rover_with_locked_wheels_creeps_down_the_slope_as_numpy_rover(soil: str) -> None:
    """Locked wheels on the 10 deg slope, 3 s: the rover creeps downhill at the speed the soil's
    fade allows (about 0.17 mm/s), as numpy-rover at 2 ms does (its 20 ms step's first settling
    moves it 1 mm more); before the locked wheels were held, bullet-rover chattered and slid at
    3.7 mm/s."""
    scenario = {"soil": soil, "slope_deg": 10.0, "duration_s": 3.0, "dt_s": 0.002, "wheel_speed_rad_s": 0.0}
    inputs = xr.Dataset({"cohesion": ("sample", [BulletRover().parameters(scenario)["cohesion"].nominal])})
    bullet = BulletRover().simulate(inputs, scenario)
    numpy_rover = NumpyRover().simulate(inputs, scenario)
    assert bullet["status"].values[0] == numpy_rover["status"].values[0] == "ok"
    creep = float(bullet["y"][0, -1] - bullet["y"][0, -3]) / 1.0
    assert -3e-4 < creep < -1e-4  # m/s, downhill
    assert float(abs(bullet["y"] - numpy_rover["y"]).max()) < 2e-5
    np.testing.assert_allclose(bullet["fy"][0, -1], numpy_rover["fy"][0, -1], atol=1e-3)


def test_after_a_stop_the_rover_stands_still_as_numpy_rover_does() -> None:
    """An arc for 1.5 s, then the wheels stop with their steering held (as the waypoint follower
    stops at its goal): on flat ground the rover must stand, not slide or turn."""
    steering = [18.6, 12.8, -18.6, -12.8]
    scenario = {
        "slope_deg": 0.0, "duration_s": 3.0, "dt_s": 0.02, "output_interval_s": 0.5,
        "drive": [
            {"duration_s": 1.5, "wheel_speed_rad_s": [0.254, 0.368, 0.254, 0.368], "steering_deg": steering},
            {"duration_s": 1.5, "wheel_speed_rad_s": 0.0, "steering_deg": steering},
        ],
    }  # fmt: skip
    bullet = BulletRover().simulate(ONE, scenario)
    numpy_rover = NumpyRover().simulate(ONE, scenario)
    assert bullet["status"].values[0] == numpy_rover["status"].values[0] == "ok"
    stopped = bullet.sel(time=slice(2.0, 3.0))
    assert float(abs(stopped["yaw"] - stopped["yaw"][:, 0]).max()) < 0.01  # deg (it turned 1.5 deg before)
    assert float(np.hypot(stopped["x"] - stopped["x"][:, 0], stopped["y"] - stopped["y"][:, 0]).max()) < 1e-5
    assert float(abs(bullet["yaw"][0, -1] - numpy_rover["yaw"][0, -1])) < 0.05


def test_a_drive_plan_gives_numpy_rovers_outputs_at_short_steps() -> None:
    """The same plan through both backends' own plan handling (numpy-rover at 5 ms): every output
    within the short-step tolerances of test_bullet_vs_numpy, the last output included (where the
    plan has ended and both report the stopped wheels)."""
    scenario = {
        "slope_deg": 0.0, "duration_s": 3.0, "dt_s": 0.005, "output_interval_s": 0.5,
        "drive": [
            {"duration_s": 1.0, "wheel_speed_rad_s": 0.3},
            {"duration_s": 2.0, "wheel_speed_rad_s": 0.4, "curvature_1_m": 2.0},
        ],
    }  # fmt: skip
    bullet = BulletRover().simulate(ONE, scenario)
    numpy_rover = NumpyRover().simulate(ONE, scenario)
    assert bullet["status"].values[0] == numpy_rover["status"].values[0] == "ok"
    tolerances = {
        "x": 5e-4, "y": 5e-4, "z": 5e-4, "roll": 0.01, "pitch": 0.01, "yaw": 0.01,
        "slip_ratio": 1e-3, "slip_angle": 0.05, "sinkage": 1e-6, "fx": 0.05, "fy": 0.05, "fz": 0.05,
        "torque": 0.005, "energy": 2e-3,
    }  # fmt: skip
    for name, tolerance in tolerances.items():
        worst = float(abs(bullet[name] - numpy_rover[name]).max())
        assert worst < tolerance, (name, worst)
