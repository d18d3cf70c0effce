"""The rover's physics: symmetry, steady slip, side-slope drift, rest, energy, step size, batching."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import fsolve

from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.kernels import PARALLEL_MIN_SAMPLES
from uqmob_numpy_rover.simulation import run
from uqmob_numpy_rover.vehicle import Vehicle, mass_properties
from uqmob_terramechanics.protocol import WheelState

FLAT = {"slope_deg": 0.0, "duration_s": 8.0, "output_interval_s": 0.5}
SIDE = {"slope_deg": 10.0, "duration_s": 6.0, "output_interval_s": 0.5}


def _final(out: xr.Dataset, name: str) -> np.ndarray:
    return out[name].isel(time=-1).values


def quasi_static_straight_drive(rover, wheel_speed: float = 0.3) -> dict[str, float]:
    """Steady straight driving on flat ground solved directly from the wheel model.

    Unknowns: height z of the centre of mass, pitch and the common slip ratio s. Equations: the
    wheels' drawbar pulls cancel, their normal forces carry the weight, and the pitching moment of
    normal forces, drawbar pulls and resistive torques about the centre of mass vanishes.
    """
    vehicle = Vehicle()
    mp = mass_properties(vehicle, 1)
    offsets, r = mp.wheel_offsets[0], vehicle.wheel_radius
    weight = float(mp.mass[0]) * rover.gravity
    soil = __import__("uqmob_terramechanics.soil", fromlist=["get_soil"]).get_soil("lunar-simulant")
    from uqmob_terramechanics.wheel import Wheel

    wheel = Wheel(r, vehicle.wheel_width)

    def wheel_forces(z: float, pitch: float, s: float) -> tuple[np.ndarray, np.ndarray]:
        # Body pitched by `pitch` about y: a body point (x, y, z) sits at height -x sin + z cos.
        height = z - offsets[:, 0] * np.sin(pitch) + offsets[:, 2] * np.cos(pitch)
        sinkage = r - height
        f = rover.model.forces(WheelState(sinkage, np.full(4, s), np.zeros(4)), soil, wheel)
        arm_x = offsets[:, 0] * np.cos(pitch) + offsets[:, 2] * np.sin(pitch)
        arm_z = -offsets[:, 0] * np.sin(pitch) + offsets[:, 2] * np.cos(pitch)
        return np.array([f.fx, f.fz, f.torque]), np.array([arm_x, arm_z])

    def residual(unknowns: np.ndarray) -> list[float]:
        z, pitch, s = unknowns
        (fx, fz, torque), (arm_x, arm_z) = wheel_forces(z, pitch, s)
        moment_y = np.sum(arm_z * fx - arm_x * fz) - np.sum(torque)
        return [fx.sum() / weight, fz.sum() / weight - 1.0, moment_y / weight]

    z, pitch, s = fsolve(residual, [0.099, 0.0, 0.3], xtol=1e-13)
    assert np.max(np.abs(residual(np.array([z, pitch, s])))) < 1e-10
    return {"z": z, "pitch_deg": np.rad2deg(pitch), "slip_ratio": s, "speed": (1 - s) * wheel_speed * r}


def test_flat_straight_drive_is_symmetric_and_slips_as_the_quasi_static_balance(rover) -> None:
    out = rover.simulate(xr.Dataset({"cohesion": ("sample", [8000.0])}), FLAT)
    for name in ("y", "roll", "yaw"):
        assert np.abs(out[name].values).max() < 1e-12, name
    assert np.abs(out["slip_angle"].values).max() < 1e-10
    left, right = (
        out["fz"].sel(wheel=["front_left", "rear_left"]),
        out["fz"].sel(wheel=["front_right", "rear_right"]),
    )
    assert np.allclose(left.values, right.values, rtol=1e-13, atol=0)

    steady = quasi_static_straight_drive(rover)
    slip = _final(out, "slip_ratio")[0]
    assert slip == pytest.approx(np.full(4, steady["slip_ratio"]), abs=1e-6)
    assert _final(out, "z")[0] == pytest.approx(steady["z"], abs=1e-8)
    assert _final(out, "pitch")[0] == pytest.approx(steady["pitch_deg"], abs=1e-5)
    speed = (out["x"].isel(time=-1) - out["x"].isel(time=-3)).values[0] / 1.0
    assert speed == pytest.approx(steady["speed"], rel=1e-5)
    # The drawbar pulls cancel: front wheels pull, rear wheels push back by as much.
    assert _final(out, "fx")[0].sum() == pytest.approx(0.0, abs=1e-8)


def test_side_slope_drifts_downhill_with_roll_near_the_slope_and_negative_slip_angles(rover) -> None:
    out = rover.simulate(xr.Dataset({"cohesion": ("sample", [8000.0])}), SIDE)
    y = out["y"].values[0]
    assert np.all(np.diff(y[1:]) < 0) and y[-1] < -0.01
    assert np.abs(out["roll"].values[0] - 10.0).max() < 0.1
    assert np.all(out["slip_angle"].values[0, 1:] < 0)
    assert np.all(out["x"].values[0, 1:] > 0)
    # The side forces hold the rover against gravity's downhill pull (steady drift).
    weight = 13.4 * rover.gravity
    assert _final(out, "fy")[0].sum() == pytest.approx(weight * np.sin(np.deg2rad(10.0)), rel=2e-3)


def test_steeper_slope_and_weaker_soil_drift_more(rover) -> None:
    def drift(slope: float, cohesion: float, friction: float) -> float:
        inputs = xr.Dataset({"cohesion": ("sample", [cohesion]), "friction_angle": ("sample", [friction])})
        out = rover.simulate(inputs, {**SIDE, "slope_deg": slope})
        return -float(_final(out, "y")[0])

    base = drift(10.0, 8000.0, 37.2)
    assert drift(15.0, 8000.0, 37.2) > 1.2 * base
    assert drift(10.0, 6000.0, 37.2) > base
    assert drift(10.0, 8000.0, 32.0) > base


#: Cohesion of the two samples on each paper soil: the preset's and a tenth of it.
PAPER_COHESIONS = {"lunar-simulant": [8000.0, 800.0], "toyoura-sand": [80.0, 8.0]}


@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
@pytest.mark.parametrize(
    "lift", [0.0, 2.5e-3, -0.5e-3], ids=["at-the-static-sinkage", "dropped-from-2.5mm", "pushed-0.5mm-in"]
)
def test_rover_at_rest_with_stopped_wheels_stays_at_rest(rover, make_system, soil, lift) -> None:
    """Started at, above (in the air on the lunar simulant) or below its static sinkage, it settles into it.

    Flat ground and the rover's left-right and front-rear symmetry leave nothing to push it sideways:
    x, y and the angles stay exactly zero while it falls or rises to the sinkage that carries its weight.
    """
    scenario = {"slope_deg": 0.0, "wheel_speed_rad_s": 0.0, "soil": soil}
    system, _ = make_system(scenario, n=2, cohesion=PAPER_COHESIONS[soil])
    start = system.initial_state()
    lifted = start.position + lift * system.slope.normal
    state = RoverState(lifted, start.rotation, start.velocity, start.angular_velocity, start.wheel_angle)
    traj = run(system, 3.0, 0.02, 0.5, state=state)
    weight = 13.4 * rover.gravity
    static = system.static_sinkage  # (2, 1)
    assert traj.sinkage[:, 0] == pytest.approx(np.broadcast_to(static - lift, (2, 4)), abs=1e-15)
    carried = traj.wheel_forces[:, 0, :, 2].sum(axis=1)
    if lift > 0:  # really dropped: the soil carries less than the weight (nothing, if in the air)
        assert np.all(carried < 0.5 * weight)
        assert np.all((traj.wheel_forces[:, 0, :, 2] == 0.0) == (lift > static))
    elif lift < 0:  # really pushed in: the soil pushes back harder than the weight
        assert np.all(carried > 1.1 * weight)
    assert traj.status == ["ok", "ok"]
    assert np.all(np.isfinite(traj.position)) and np.all(np.isfinite(traj.wheel_forces))
    assert np.all(np.isfinite(traj.sinkage)) and np.all(np.isfinite(traj.roll_pitch_yaw))
    assert np.abs(traj.position[..., :2]).max() < 1e-15
    assert np.abs(traj.roll_pitch_yaw).max() < 1e-15
    horizontal = traj.wheel_forces[..., [0, 1, 3]]
    assert np.abs(horizontal).max() < 1e-20  # round-off of the settling motion, no push
    # Settled into the sinkage that carries a quarter of the weight each, where it started from.
    assert traj.sinkage[:, -1] == pytest.approx(np.broadcast_to(static, (2, 4)), abs=1e-12)
    assert traj.position[:, -1, 2] == pytest.approx(start.position[:, 2], abs=1e-12)
    assert traj.wheel_forces[:, -1, :, 2].sum(axis=1) == pytest.approx(weight, rel=1e-9)
    assert np.linalg.norm(traj.final_state.velocity, axis=1).max() < 1e-12
    assert np.linalg.norm(traj.final_state.angular_velocity, axis=1).max() < 1e-12


def _push(system, state: RoverState, velocity, yaw_rate: float) -> RoverState:
    v = np.broadcast_to(np.asarray(velocity, float), state.velocity.shape).copy()
    w = np.zeros_like(state.angular_velocity)
    w[:, 2] = yaw_rate
    return RoverState(state.position, state.rotation, v, w, state.wheel_angle)


@pytest.mark.parametrize("slope", [0.0, 10.0])
def test_with_the_drive_off_gravity_and_soil_never_add_energy(rover, make_system, slope) -> None:
    """Pushed and spinning, wheels locked: kinetic plus potential energy only ever decreases.

    The soil's normal force is a spring that stores energy as the rover pitches while braking and
    gives it back as it comes to rest; a stiff soil (k_phi x 100) keeps that exchange below 0.5 % of
    the initial kinetic energy, so what the check sees is the work of the tangential wheel forces.
    """
    stiff = {"preset": "lunar-simulant", "k_phi": 100 * 4754.7}
    scenario = {"slope_deg": slope, "wheel_speed_rad_s": 0.0, "soil": stiff}
    system, _ = make_system(scenario, n=2, cohesion=[8000.0, 2000.0])
    state = _push(system, system.initial_state(), [0.15, -0.05, 0.0], 0.2)
    kinetic0 = 0.5 * 13.4 * (0.15**2 + 0.05**2)
    energy = [system.mechanical_energy(state)]
    for _ in range(40):
        state = run(system, 0.05, 0.01, 0.05, state=state).final_state
        energy.append(system.mechanical_energy(state))
    energy = np.array(energy)
    assert np.all(np.diff(energy, axis=0) < 0.005 * kinetic0)
    assert np.all(energy[-1] < energy[0] - 0.95 * kinetic0)
    assert np.linalg.norm(state.velocity, axis=1).max() < 2e-3  # stopped (or creeping, on the slope)


def stored_soil_energy(system, sinkage: np.ndarray, nodes: int = 24) -> np.ndarray:
    """``sum_k U(h_k)``, ``U(h) = int_0^h fz(h', s=0, beta=0) dh'``: the soil's normal force as a spring [J].

    Per sample, shape (n,). ``fz`` grows like ``h^1.5`` (lunar simulant) to ``h^2.2`` (Toyoura sand),
    so ``h' = h t^2`` with Gauss-Legendre in ``t`` makes the integrand smooth: 24 nodes agree with
    400 to 5e-16 J on both paper soils.
    """
    u, w = np.polynomial.legendre.leggauss(nodes)
    t = 0.5 * (u + 1.0)
    fraction, weight = t**2, w * t  # int_0^1 f(x) dx = int_0^1 f(t^2) 2 t dt
    h = np.maximum(sinkage, 0.0)
    nodes_h = fraction[:, None, None] * h
    zero = np.zeros_like(nodes_h)
    fz = system.contact.soil_forces(nodes_h, zero, zero)[..., 2]
    return np.einsum("q,qnk,nk->n", weight, fz, h)


@pytest.mark.parametrize("slope", [0.0, 10.0])
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_kinetic_potential_and_soil_spring_energy_never_increase(rover, make_system, soil, slope) -> None:
    """Wheels locked, rover kicked upward and rolled: K + m g z + soil spring energy only decreases.

    On the paper soils, unmodified. The kick (1 cm/s along the body's up axis, 0.02 rad/s of roll)
    moves the wheels only sideways and along the terrain normal, below the creep speed: their
    longitudinal speed stays exactly 0, so the slip ratio the model sees is 0, and the normal force
    of the model does not depend on the slip angle (checked below). It is then a function of the
    sinkage alone, ``U`` is its potential, and what is left (the creep-regime side force, the
    vertical damper, the clip of a pulling normal force) only dissipates. (A wheel sliding
    lengthwise would not do: the slip ratio it sees, up to -1 for a locked wheel, moves fz by up
    to 17 % on the lunar simulant and 31 % on Toyoura sand, a force that is no spring.)

    Tolerance: E is about 13.1 J (mostly m g z), whose float64 spacing is 1.8e-15 J; the rises
    measured are one such step. The quadrature error of U is below 5e-16 J and smooth in the
    sinkage, so it cancels between neighbouring outputs. 8 steps of E (1.4e-14 J, 1e-11 of the
    kick's energy) are allowed; leaving U out gives rises of 1-8 mJ, and on flat lunar ground
    U 10 % too large or too small gives rises of 1e-6 to 1e-4 J.
    """
    scenario = {"slope_deg": slope, "wheel_speed_rad_s": 0.0, "soil": soil}
    system, _ = make_system(scenario, n=2, cohesion=PAPER_COHESIONS[soil])
    rest = system.initial_state()
    h = system.static_sinkage * np.linspace(0.0, 3.0, 7)
    fz_straight = system.contact.soil_forces(h, np.zeros_like(h), np.zeros_like(h))[..., 2]
    for beta in np.deg2rad([-90.0, -30.0, 5.0, 60.0, 90.0]):
        fz_skewed = system.contact.soil_forces(h, np.zeros_like(h), np.full_like(h, beta))[..., 2]
        assert fz_skewed == pytest.approx(fz_straight, rel=1e-12, abs=1e-12)

    up, roll_axis = rest.rotation[:, :, 2], rest.rotation[:, :, 0]
    state = RoverState(rest.position, rest.rotation, 0.01 * up, 0.02 * roll_axis, rest.wheel_angle)
    kinetic0 = system.mechanical_energy(state) - system.mechanical_energy(rest)
    energy, slip = [], []
    for step in range(51):  # one second at the default step, the state after every step
        ev = system.evaluate(state)
        energy.append(system.mechanical_energy(state) + stored_soil_energy(system, ev.sinkage))
        slip.append(np.abs(ev.contact.slip_ratio).max())
        if step < 50:
            state = run(system, 0.02, 0.02, 0.02, state=state).final_state
    energy = np.array(energy)
    assert max(slip) < 1e-9  # the premise: the model saw no slip ratio (round-off only)
    assert np.all(np.diff(energy, axis=0) <= 8 * np.spacing(np.abs(energy).max()))
    kinetic = system.mechanical_energy(state) - system.props.mass * system.gravity * state.position[:, 2]
    assert np.all(kinetic < 1e-3 * kinetic0)  # at rest (or creeping downhill below 0.2 mm/s)
    assert np.all(energy[-1] < energy[0] - 0.99 * kinetic0)  # dissipated, not stored in the soil


def test_batch_equals_per_sample_loop(rover) -> None:
    """A batch large enough for numba's thread pool against samples run alone (in one thread)."""
    rng = np.random.default_rng(3)
    n = 4 * PARALLEL_MIN_SAMPLES
    inputs = xr.Dataset(
        {
            "cohesion": ("sample", rng.uniform(6500.0, 9500.0, n)),
            "friction_angle": ("sample", rng.uniform(30.0, 41.0, n)),
            "body_mass": ("sample", rng.uniform(11.0, 12.5, n)),
        }
    )
    scenario = {**SIDE, "duration_s": 3.0}
    batch = rover.simulate(inputs, scenario)
    for i in (0, n // 3, n // 2 + 1, n - 1):  # in different threads' chunks
        one = rover.simulate(inputs.isel(sample=[i]), scenario)
        assert set(batch.data_vars) == set(one.data_vars)
        for name in batch.data_vars:  # every output: positions, angles, slip, sinkage, fx, fy, fz, torque
            if name == "status":
                assert batch[name].values[i] == one[name].values[0] == "ok"
                continue
            assert np.allclose(batch[name].values[i], one[name].values[0], rtol=1e-9, atol=1e-12), (i, name)


@pytest.mark.slow
def test_halving_the_step_moves_the_final_position_by_less_than_a_millimetre(rover) -> None:
    """The paper's lunar traverse, 60 s on the 10 deg side slope, at the default step and half of it."""
    inputs = xr.Dataset(
        {"cohesion": ("sample", [8000.0, 7000.0]), "friction_angle": ("sample", [37.2, 33.0])}
    )
    scenario = {"duration_s": 60.0, "output_interval_s": 1.0}
    coarse = rover.simulate(inputs, {**scenario, "dt_s": 0.02})
    fine = rover.simulate(inputs, {**scenario, "dt_s": 0.01})
    moved = np.hypot(_final(coarse, "x") - _final(fine, "x"), _final(coarse, "y") - _final(fine, "y"))
    assert np.all(moved < 1e-3)
    assert np.all(-_final(fine, "y") > 0.1)  # a real traverse, not a rover at rest
