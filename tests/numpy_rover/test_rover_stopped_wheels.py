"""Stopped wheels: friction-like forces that a linearly implicit step must not overshoot.

With the joints held still, a wheel's horizontal force opposes its sliding velocity at full size
above the 1 mm/s creep speed and fades to zero at rest. Its tangent derivative along the slide
is zero above the creep speed, so before the secant of
:func:`uqmob_numpy_rover.wheel_contact.secant_along_sliding` the step was explicit there: at the
default 0.02 s a rover parked on the 10 deg lunar slope chattered sideways at about 0.1 m/s and
slid 15 cm in 3 s, and a rover pushed at 0.5 mm/s on flat sand ended at 5 cm/s.
"""

from __future__ import annotations

import numpy as np
import pytest

from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.simulation import run
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED

SOILS = ["lunar-simulant", "toyoura-sand"]


def _pushed(state: RoverState, speed: float) -> RoverState:
    velocity = state.velocity.copy()
    velocity[:, 0] = speed
    return RoverState(state.position, state.rotation, velocity, state.angular_velocity, state.wheel_angle)


@pytest.mark.parametrize("soil", SOILS)
def test_a_rover_parked_on_the_slope_creeps_and_does_not_chatter(make_system, soil) -> None:
    """At the default step, as at a quarter of it: a creep below the creep speed, nothing more."""
    finals = []
    for dt in (0.02, 0.005):
        system, _ = make_system({"soil": soil, "slope_deg": 10.0, "wheel_speed_rad_s": 0.0})
        start = system.initial_state()
        traj = run(system, 3.0, dt, 0.02)  # every 0.02 s: a chatter between outputs would show
        assert traj.status == ["ok"]
        lateral = np.diff(traj.position[0, :, 1]) / 0.02
        # The first step from rest is explicit (at rest the faded force and its slope are zero), a
        # drop of g sin(10 deg) dt; then the slide slows to a creep, downhill (on sand the body's
        # settling roll moves the centre of mass back by 0.06 mm/s once, at either step).
        assert lateral.max() < 0.1 * DEFAULT_CREEP_SPEED  # was ~0.1 m/s, flipping sign every step
        assert np.abs(lateral[10:]).max() < DEFAULT_CREEP_SPEED
        finals.append(traj.final_state.position[0, :2] - start.position[0, :2])
    moved = [float(np.linalg.norm(f)) for f in finals]
    assert max(moved) < 3e-3  # was 0.15 m at 0.02 s
    assert abs(moved[0] - moved[1]) < 1.5e-3  # the step hardly matters any more


@pytest.mark.parametrize("soil", SOILS)
@pytest.mark.parametrize("push", [5e-4, 2e-3, 5e-3, 0.05])
def test_a_pushed_rover_with_locked_wheels_stops_and_loses_energy(make_system, soil, push) -> None:
    system, _ = make_system({"soil": soil, "slope_deg": 0.0, "wheel_speed_rad_s": 0.0})
    state = _pushed(system.initial_state(), push)
    energy0 = system.mechanical_energy(state)[0]
    traj = run(system, 2.0, 0.02, 0.1, state=state)
    final = traj.final_state
    assert traj.status == ["ok"]
    assert np.linalg.norm(final.velocity) < 1e-9 and np.linalg.norm(final.angular_velocity) < 1e-9
    assert system.mechanical_energy(final)[0] < energy0
    slide = final.position[0, 0] - state.position[0, 0]
    assert 0.0 <= slide < push * 2.0  # it slides forward, never back, and stops within 2 s
    assert np.abs(final.position[0, 1]) < 1e-15  # the symmetric rover stays on its line


def test_driven_wheels_keep_their_tangent_linearisation(make_system) -> None:
    """The secant is for stopped joints only: a driven wheel's force at rest is its traction."""
    system, _ = make_system({"slope_deg": 10.0})
    assert not system.contact.stopped.any()
    mixed, _ = make_system({"slope_deg": 10.0, "wheel_speed_rad_s": [0.0, 0.3, 0.0, 0.3]})
    assert mixed.contact.stopped.tolist() == [True, False, True, False]
