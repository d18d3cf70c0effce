"""bullet-rover under drive plans: the rebuilt multibody keeps its motion, and a plan that changes
speed and steering mid-run drives as numpy-rover does when it is given the same commands leg by leg."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from uqmob_bullet_rover.backend import BulletRover
from uqmob_bullet_rover.client import fresh_world, import_pybullet
from uqmob_bullet_rover.multibody import build_rover, change_wheel_speeds, resteer, set_wheel_speeds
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
