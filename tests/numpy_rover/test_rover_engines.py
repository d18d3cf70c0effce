"""The compiled engine (``kernels.py``) equals the readable numpy reference at round-off."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.spatial.transform import Rotation

from uqmob.errors import UserInputError
from uqmob_numpy_rover import kernels
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.integrator import advance, velocity_increment
from uqmob_numpy_rover.simulation import MAX_ANGULAR_SPEED, MAX_SPEED, MAX_TILT_DEG, RoverSystem
from uqmob_numpy_rover.wheel_contact import WheelContact
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import Wheel

RIM = 0.3 * 0.055


def _shaken_state(system: RoverSystem, seed: int) -> RoverState:
    """The resting state, tilted, lowered and set moving: forward, reversing, creeping, one wheel lifted."""
    rng = np.random.default_rng(seed)
    rest = system.initial_state()
    n = system.n
    tilt = Rotation.from_rotvec(rng.normal(0.0, 0.02, (n, 3))).as_matrix()
    velocity = rng.normal(0.0, 1.0, (n, 3)) * RIM
    velocity[0] *= 0.01  # below the creep speed
    velocity[1, 0] = -2.0 * RIM  # rolling back faster than the wheels turn forward
    omega = rng.normal(0.0, 0.05, (n, 3))
    position = rest.position + rng.normal(0.0, 5e-4, (n, 3))
    position[2] += 0.03 * system.slope.normal  # one rover lifted off the ground
    return RoverState(position, tilt @ rest.rotation, velocity, omega, np.zeros((n, 4)))


def _compiled_evaluation(system: RoverSystem, state: RoverState, jacobian: bool) -> dict[str, np.ndarray]:
    n, contact, props = system.n, system.contact, system.props
    geometry = (
        props.wheel_offsets,
        np.broadcast_to(system.drive.steering, (n, 4)).astype(float),
        np.broadcast_to(system.slope.normal, (n, 4, 3)).copy(),
        np.zeros((n, 4)),
        system.radius,
        np.broadcast_to(system.drive.wheel_speed, (n, 4)).astype(float),
        contact.creep_speed,
    )
    body = (state.position, state.rotation, state.velocity, state.angular_velocity)
    by_differences = jacobian and contact.derivatives is None
    states = np.empty((3, 4 if by_differences else 1, n, 4))
    kernels.model_states(*body, *geometry, states)
    raw = contact.soil_forces(states[0, 0], states[1, 0], states[2, 0])
    derivatives = np.empty((n if jacobian else 0, 4, 4, 3))
    if by_differences:
        jacobian_raw = contact.soil_forces(states[0], states[1], states[2], contact.jacobian_model)
        kernels.finite_differences(jacobian_raw, states, derivatives)
    elif jacobian:
        contact.derivatives(states[0, 0], states[1, 0], states[2, 0], np.empty((n, 4, 4)), derivatives)
    out = {
        "force": np.empty((n, 6)),
        "mass_matrix": np.empty((n, 6, 6)),
        "damping": np.full((n, 6, 6), 7.0),
        "stiffness": np.full((n, 6, 6), 7.0),
        "wheel_forces": np.empty((n, 4, 4)),
        "slip_ratio": np.empty((n, 4)),
        "slip_angle": np.empty((n, 4)),
        "sinkage": np.empty((n, 4)),
    }
    kernels.wheel_loads(
        *body,
        *geometry,
        np.broadcast_to(contact.damping, (n, 4)).copy(),
        raw,
        derivatives,
        props.mass,
        props.inertia,
        np.broadcast_to(props.wheel_spin_inertia, (n,)).copy(),
        system.gravity,
        *out.values(),
    )
    return out


@pytest.mark.parametrize(
    ("scenario", "jacobian_options"),
    [
        ({"slope_deg": 10.0, "steering_deg": [8.0, 8.0, 0.0, 0.0]}, None),
        ({"soil": "toyoura-sand", "slope_deg": 20.0, "heading_deg": 30.0}, {}),  # force-model Jacobians
        ({"slope_deg": 10.0, "wheel_speed_rad_s": [0.0, 0.3, 0.0, 0.3]}, None),  # two stopped wheels
    ],
)
@pytest.mark.parametrize(("method", "jacobian_rtol"), [("analytic", 1e-12), ("finite-difference", 1e-9)])
def test_one_evaluation_equals_the_numpy_reference(
    make_system, scenario, jacobian_options, method, jacobian_rtol
) -> None:
    system, _ = make_system(scenario, n=6, cohesion=np.linspace(6000.0, 9000.0, 6))
    if jacobian_options == {}:
        system.contact.jacobian_model = None
    if method == "finite-difference":
        system.contact.derivatives = None
    assert (system.contact.derivatives is None) == (method == "finite-difference")
    state = _shaken_state(system, seed=3)
    reference = system.evaluate(state)
    compiled = _compiled_evaluation(system, state, jacobian=True)
    c = reference.contact
    assert (compiled["sinkage"][2] <= 0.0).all() and (c.forces[2] == 0.0).all()  # the lifted rover
    np.testing.assert_allclose(compiled["sinkage"], reference.sinkage, rtol=1e-12, atol=1e-17)
    np.testing.assert_allclose(compiled["slip_ratio"], c.slip_ratio, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(compiled["slip_angle"], c.slip_angle, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(compiled["wheel_forces"], c.forces, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(compiled["force"], reference.force, rtol=1e-12, atol=1e-11)
    np.testing.assert_allclose(compiled["mass_matrix"], reference.mass_matrix, rtol=1e-13, atol=1e-16)
    # Forward differences amplify the round-off of their base states by 1 / step.
    damping, stiffness = reference.linearisation.damping, reference.linearisation.stiffness
    for got, want in ((compiled["damping"], damping), (compiled["stiffness"], stiffness)):
        np.testing.assert_allclose(got, want, rtol=jacobian_rtol, atol=jacobian_rtol * np.abs(want).max())


def test_a_step_without_jacobians_keeps_the_old_linearisation(make_system) -> None:
    system, _ = make_system({"slope_deg": 10.0}, n=3)
    state = _shaken_state(system, seed=5)
    compiled = _compiled_evaluation(system, state, jacobian=False)
    assert (compiled["damping"] == 7.0).all() and (compiled["stiffness"] == 7.0).all()
    np.testing.assert_allclose(compiled["force"], system.evaluate(state).force, rtol=1e-12, atol=1e-11)


def test_implicit_euler_step_equals_velocity_increment_and_advance() -> None:
    rng = np.random.default_rng(11)
    n, dt = 8, 0.02
    a = rng.normal(size=(n, 6, 6))
    mass_matrix = a @ np.swapaxes(a, 1, 2) + 6.0 * np.eye(6)
    damping = -rng.uniform(0.0, 50.0, (n, 6, 6))
    stiffness = rng.normal(0.0, 100.0, (n, 6, 6))
    force = rng.normal(0.0, 10.0, (n, 6))
    rotation = Rotation.from_rotvec(rng.normal(0.0, 0.3, (n, 3))).as_matrix()  # upright enough
    state = RoverState(
        rng.normal(size=(n, 3)), rotation, rng.normal(0.0, 0.01, (n, 3)), rng.normal(0.0, 0.1, (n, 3)),
        np.zeros((n, 4)),
    )  # fmt: skip
    wheel_speed = np.array([0.3, 0.3, 0.2, 0.2])
    u = np.concatenate([state.velocity, state.angular_velocity], axis=1)
    du = velocity_increment(mass_matrix, force, damping, stiffness, u, dt)
    expected = advance(state, u + du, np.broadcast_to(wheel_speed, (n, 4)), dt)

    arrays = [np.array(x) for x in (state.position, state.rotation, state.velocity, state.angular_velocity)]
    wheel_angle, codes = np.zeros((n, 4)), np.zeros(n, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    alive[3] = False
    speeds = np.broadcast_to(wheel_speed, (n, 4)).copy()
    kernels.implicit_euler_step(
        *arrays, wheel_angle, force, mass_matrix, damping, stiffness, speeds, dt, alive,
        np.tile([0.0, 0.0, 1.0], (n, 1)), 1e9, 1e9, MAX_TILT_DEG, codes,
    )  # fmt: skip
    assert (codes == kernels.FINE).all()
    live = alive
    for got, want in zip(
        [*arrays, wheel_angle],
        [expected.position, expected.rotation, expected.velocity, expected.angular_velocity],
        strict=False,
    ):
        np.testing.assert_allclose(got[live], want[live], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(wheel_angle[live], expected.wheel_angle[live], rtol=1e-15)
    # A dead sample stands still.
    assert np.array_equal(arrays[0][3], state.position[3]) and (wheel_angle[3] == 0.0).all()


def test_implicit_euler_step_flags_divergence_and_keeps_the_old_state() -> None:
    n = 2
    position, velocity, omega = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    rotation = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    force = np.zeros((n, 6))
    force[1, 0] = 1e6  # 1e6 N on a unit mass: far beyond MAX_SPEED after one step
    mass_matrix = np.broadcast_to(np.eye(6), (n, 6, 6)).copy()
    zero = np.zeros((n, 6, 6))
    codes = np.zeros(n, dtype=np.int64)
    kernels.implicit_euler_step(
        position, rotation, velocity, omega, np.zeros((n, 4)), force, mass_matrix, zero, zero,
        np.zeros((n, 4)), 0.01, np.ones(n, dtype=bool), np.tile([0.0, 0.0, 1.0], (n, 1)), MAX_SPEED,
        MAX_ANGULAR_SPEED, MAX_TILT_DEG, codes,
    )  # fmt: skip
    assert codes.tolist() == [kernels.FINE, kernels.DIVERGED]
    assert (position == 0.0).all() and (velocity == 0.0).all()


@pytest.mark.parametrize(
    ("slope_deg", "tolerance"),
    [
        (10.0, 1e-10),  # the paper's traverse
        # A tall rover tips over on a steep slope that the others slide down sideways: round-off
        # grows fastest in the unstable motion before the tip.
        (35.0, 1e-8),
    ],
)
def test_traverses_agree_between_engines(slope_deg: float, tolerance: float) -> None:
    inputs = xr.Dataset(
        {
            "cohesion": ("sample", [8000.0, 6500.0, 8000.0]),
            "friction_angle": ("sample", [37.2, 33.0, 37.2]),
            "com_height": ("sample", [0.10, 0.10, 0.60]),
        }
    )
    scenario = {"slope_deg": slope_deg, "duration_s": 2.0, "output_interval_s": 0.1}
    compiled = NumpyRover(engine="numba").simulate(inputs, scenario)
    reference = NumpyRover(engine="numpy").simulate(inputs, scenario)
    status = compiled["status"].values.tolist()
    assert status == reference["status"].values.tolist()
    assert status[2].startswith("tipped over") == (slope_deg > 30.0)
    # Round-off of two summation orders, grown over 100 steps, against the size of each kind of output
    # (an attitude angle's round-off is that of the whole rotation matrix).
    groups = (("x", "y", "z"), ("roll", "pitch", "yaw"), ("slip_ratio",), ("slip_angle",), ("sinkage",))
    for names in (*groups, ("fx", "fy", "fz"), ("torque",)):
        scale = max(float(np.nanmax(np.abs(reference[name].values))) for name in names)
        for name in names:
            got, want = compiled[name].values, reference[name].values
            assert np.array_equal(np.isnan(got), np.isnan(want)), name
            assert np.nanmax(np.abs(got - want)) <= tolerance * scale, name


def test_unknown_engine_is_rejected_with_a_suggestion() -> None:
    expected = r"option engine = 'numby': unknown engine \(did you mean 'numpy'\?\)"
    with pytest.raises(UserInputError, match=expected):
        NumpyRover(engine="numby")


@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_contact_inputs_and_forces_are_wheel_contact_without_jacobian(soil: str) -> None:
    """Forward, reversing, braking, creeping, locked and airborne wheels, with the damper: the same forces."""
    rng = np.random.default_rng(7)
    contact = WheelContact(load_terrain_model("ishigami-wheel"), get_soil(soil), Wheel(0.055, 0.06), 250.0)
    n = 64
    local = np.column_stack([rng.normal(0.0, 0.01, n), rng.normal(0.0, 0.005, n), rng.normal(0.0, 0.01, n)])
    local[:8] *= 0.02  # below the creep speed
    rim = rng.normal(0.0, 0.0165, n)
    rim[8:12] = 0.0  # locked wheels
    sinkage = rng.uniform(-0.002, 0.01, n)
    reference = contact.evaluate(local[:, 0], local[:, 1], local[:, 2], rim, sinkage, jacobian=False)
    slip_ratio, slip_angle, direction, scale, scale_long = kernels.contact_inputs(
        local, rim, contact.creep_speed
    )
    np.testing.assert_allclose(slip_ratio, reference.slip_ratio, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(slip_angle, reference.slip_angle, rtol=1e-13, atol=1e-15)
    raw = contact.soil_forces(sinkage, slip_ratio, slip_angle)
    forces = kernels.contact_forces(
        raw, direction, scale, scale_long, sinkage, local[:, 2], float(contact.damping)
    )
    np.testing.assert_allclose(forces, reference.forces, rtol=1e-13, atol=1e-12)
    assert (forces[:, 2] >= 0.0).all() and (forces[sinkage <= 0.0] == 0.0).all()
