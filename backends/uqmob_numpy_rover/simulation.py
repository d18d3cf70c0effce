"""One batched traverse: the rover on its slope, stepped in time, recorded every output interval.

:class:`RoverSystem` puts the pieces together for ``n`` samples (vehicle, soil, terrain model,
slope, drive); :func:`run` starts the rovers at rest on the terrain, settled to the sinkage that
carries their weight, and integrates with :mod:`uqmob_numpy_rover.integrator`. Every sample of the
batch advances in the same array operations; a sample that fails (diverges, tips over, sinks) is
frozen and reported, and the others go on untouched.

Two engines compute the same steps: ``"numba"`` (default) runs the per-wheel and per-sample work
in the fused kernels of :mod:`uqmob_numpy_rover.kernels`; ``"numpy"`` is the readable reference
built from :mod:`~uqmob_numpy_rover.dynamics`, :mod:`~uqmob_numpy_rover.wheel_contact` and
:mod:`~uqmob_numpy_rover.integrator`. Both call the terrain model through its plug-in protocol.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from uqmob_numpy_rover import kernels
from uqmob_numpy_rover.dynamics import RoverState, body_forces, mass_matrix, wheel_geometry, wrench_map
from uqmob_numpy_rover.energy import EnergyAudit, SoilSpring, mechanical_energy
from uqmob_numpy_rover.frames import Slope, roll_pitch_yaw
from uqmob_numpy_rover.ground import Ground, GroundModel, PerWheelDerivatives, WheelSoils
from uqmob_numpy_rover.integrator import advance, velocity_increment
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED
from uqmob_numpy_rover.vehicle import Vehicle, mass_properties
from uqmob_numpy_rover.wheel_contact import ContactResult, WheelContact
from uqmob_terrain.contact import local_frames
from uqmob_terrain.heightmap import HeightmapTerrain
from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain
from uqmob_terrain.scenario import StartPose
from uqmob_terrain.soil_map import SoilClassMap
from uqmob_terramechanics.protocol import TerrainModel, WheelState, exact_force_derivatives
from uqmob_terramechanics.soil import Soil
from uqmob_terramechanics.wheel import Wheel

Array = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]

OK = "ok"
#: Limits beyond which a sample counts as failed.
MAX_SPEED = 5.0  # m/s, |v| of the centre of mass (the rover drives at about 0.01 m/s)
MAX_ANGULAR_SPEED = 20.0  # rad/s
MAX_TILT_DEG = 60.0  # angle between the body's up axis and the terrain normal
#: The status reason of a rover whose wheel's contact point left the map.
OFF_MAP = "off map: a wheel left the terrain map"
#: A rover is stuck when it makes headway at less than this fraction of its wheels' rim speed
#: over the last quarter of the run (:func:`stuck_reasons`).
STUCK_SPEED_FRACTION = 0.05
#: What the divergence check caught, added to a "diverged at t = ..." status: a numerical blow-up
#: and a rover sliding away down a slope its wheels cannot hold look alike to it.
DIVERGED_DETAIL = f"(not finite, or faster than {MAX_SPEED:g} m/s or {MAX_ANGULAR_SPEED:g} rad/s)"

#: The ways to compute a step: compiled kernels (default) or the readable numpy reference.
ENGINES: tuple[str, ...] = ("numba", "numpy")
#: How the terrain forces' derivatives are obtained: exact where the model allows, else forward differences.
JACOBIAN_METHODS: tuple[str, ...] = ("analytic", "finite-difference")


@dataclass(frozen=True)
class Drive:
    """What the wheels are told to do: joint speed [rad/s] and steering angle [rad], per wheel.

    Each is (4,) (every sample alike) or (n, 4) (a command per sample).
    """

    wheel_speed: Array  # (4,) or (n, 4)
    steering: Array  # (4,) or (n, 4)


class RoverSystem:
    """The batched rover: mass properties, wheel contact and the terrain, for ``n`` samples.

    Parameters
    ----------
    vehicle : Vehicle
        Fields floats or arrays of shape (n,).
    soil : Soil
        Fields floats or arrays of shape (n,) (reshaped to (n, 1) against the wheels).
    model : TerrainModel
    slope : Slope
    drive : Drive
    n : int
        Number of samples.
    gravity : float
        [m/s^2].
    damping_ratio : float
        zeta of the vertical soil damper (see :mod:`uqmob_numpy_rover.wheel_contact`).
    creep_speed : float
        Low-speed fade of the horizontal wheel forces [m/s] (see :mod:`uqmob_numpy_rover.slip`).
    jacobian_model : TerrainModel, optional
        A cheaper instance of the terrain model for the wheel-force Jacobians (default: ``model``).
    engine : {"numba", "numpy"}
        How :func:`run` steps the rovers: the compiled kernels or the numpy reference.
    jacobian : {"analytic", "finite-difference"}
        ``"analytic"``: exact derivatives of the Jacobian model where
        :func:`~uqmob_terramechanics.protocol.exact_force_derivatives` provides them (the
        ``ishigami-wheel`` model), forward differences otherwise. :attr:`jacobian_method` says which.
    terrain : Terrain, optional
        The ground (:mod:`uqmob_terrain`); default the plane of ``slope``. Off the plane the ground
        under every wheel is evaluated at every step (:mod:`uqmob_numpy_rover.ground`).
    start : StartPose, optional
        Where the rover starts and which way it faces (default: the origin, heading world +x).
    soil_map : SoilClassMap, optional
        Soil classes over the map; the classes whose soil is ``base_soil`` take the samples' values.
    fields : mapping, optional
        Random soil fields ``{soil field: (RandomField, xi (n, m))}`` read at each wheel's contact.
    base_soil : Soil, optional
        The scenario's soil before the samples' values (which soil-map classes are it).
    commands : DriveCommands, optional
        Commands that change over the run (:mod:`uqmob_numpy_rover.drive_plan`: a drive plan or a
        waypoint follower); :func:`run` asks them whenever they may have changed. Default (or a
        ``constant`` one): ``drive`` throughout.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        soil: Soil,
        model: TerrainModel,
        slope: Slope,
        drive: Drive,
        n: int,
        gravity: float = 9.81,
        damping_ratio: float = 0.5,
        creep_speed: float = DEFAULT_CREEP_SPEED,
        jacobian_model: TerrainModel | None = None,
        engine: str = "numba",
        jacobian: str = "analytic",
        terrain: Terrain | None = None,
        start: StartPose | None = None,
        soil_map: SoilClassMap | None = None,
        fields: Mapping[str, tuple[Any, Array]] | None = None,
        base_soil: Soil | None = None,
        commands: Any = None,
    ) -> None:
        if engine not in ENGINES:
            raise ValueError(f"engine {engine!r}: must be one of {ENGINES}")
        if jacobian not in JACOBIAN_METHODS:
            raise ValueError(f"jacobian {jacobian!r}: must be one of {JACOBIAN_METHODS}")
        self.engine = engine
        self.n = n
        self.slope = slope
        self.drive = drive
        self.gravity = gravity
        self.radius = float(vehicle.wheel_radius)
        self.props = mass_properties(vehicle, n)
        self.wheel = Wheel(self.radius, float(vehicle.wheel_width))
        self.soil = _per_sample(soil, n)
        #: Each wheel's commands (n, 4): steering [rad] and joint speed [rad/s].
        self.steering = np.array(np.broadcast_to(drive.steering, (n, 4)), dtype=np.float64, order="C")
        self.wheel_speed = np.array(np.broadcast_to(drive.wheel_speed, (n, 4)), dtype=np.float64, order="C")
        self.terrain: Terrain = (
            terrain if terrain is not None else PlaneTerrain(slope.slope_deg, slope.heading_deg)
        )
        self.start = start if start is not None else StartPose()
        self.commands = None if commands is None or getattr(commands, "constant", False) else commands
        self.ground_model = GroundModel(self.terrain, self.props.wheel_offsets, self.radius)
        #: Whether the rover drives today's plane from the origin (the ground never changes).
        self.planar = self.ground_model.planar
        grid = None
        if fields:  # the grid the study's fields live on (RoverBackend.field_grid's rule)
            if isinstance(self.terrain, HeightmapTerrain):
                grid = (self.terrain.x, self.terrain.y)
            elif soil_map is not None:
                grid = (soil_map.x, soil_map.y)
        self.soils = WheelSoils(self.soil, n, soil_map, fields, base_soil, grid)
        derivatives: Any = None
        self.per_wheel_derivatives: PerWheelDerivatives | None = None
        if jacobian == "analytic" and not self.soils.varies:
            derivatives = exact_force_derivatives(jacobian_model or model, self.soil, self.wheel, (n, 4))
        elif jacobian == "analytic":
            self.per_wheel_derivatives = PerWheelDerivatives.build(
                jacobian_model or model, self._possible_soils(soil_map), self.wheel, n
            )
            derivatives = self.per_wheel_derivatives
        #: The method in use: "analytic" or "finite-difference".
        self.jacobian_method = "finite-difference" if derivatives is None else "analytic"
        # Commands for every sample alike keep a (4,) mask (bullet-rover reads it per wheel).
        speeds = np.asarray(drive.wheel_speed) if np.ndim(drive.wheel_speed) == 1 else self.wheel_speed
        self.contact = WheelContact(
            model, self.soil, self.wheel, 0.0, creep_speed, jacobian_model, derivatives, stopped=speeds == 0.0
        )
        if self.planar and self.start == StartPose() and not self.soils.varies:
            self.start_ground: Ground | None = None
            self.static_sinkage = self._static_sinkage()
        else:
            self.start_ground = self._place_on_ground()
            self.static_sinkage = self._static_sinkage()
        stiffness = self._normal_stiffness(self.static_sinkage)
        quarter_mass = self.props.mass[:, None] / 4.0
        damping = 2.0 * damping_ratio * np.sqrt(np.maximum(stiffness, 0.0) * quarter_mass)
        self.contact.damping = np.broadcast_to(damping, (n, 4)) if self.soils.varies else damping

    def _possible_soils(self, soil_map: SoilClassMap | None) -> Soil:
        """Every soil a wheel may stand on, one per row (k, 1): for the exact derivatives' check."""
        from uqmob_terramechanics.soil import NUMERIC_FIELDS

        base = self.soils.base
        rows: dict[str, list[Array]] = {name: [] for name in NUMERIC_FIELDS}
        soils = [base] + ([] if soil_map is None else list(soil_map.table.values()))
        for soil in soils:
            for name in NUMERIC_FIELDS:
                rows[name].append(
                    np.broadcast_to(np.asarray(getattr(soil, name), dtype=np.float64).reshape(-1), (self.n,))
                )
        pressure_sinkage = soil_map.pressure_sinkage if soil_map is not None else base.pressure_sinkage
        return base.replace(
            **{k: np.concatenate(v)[:, None] for k, v in rows.items()}, pressure_sinkage=pressure_sinkage
        )

    def update_commands(
        self, t: float, dt: float, position: Array, rotation: Array, first: bool = False
    ) -> bool:
        """Ask the drive commands for ``t`` if they may have changed in ``(t - dt, t]`` (or ``first``).

        The new commands are written into :attr:`wheel_speed` and :attr:`steering` in place (the
        arrays the kernels read), and the stopped-wheel mask follows. Returns whether they were asked.
        """
        commands = self.commands
        if commands is None or not (first or commands.changes_at(t, dt)):
            return False
        speed, steering = commands.at(t, position, roll_pitch_yaw(rotation)[:, 2])
        np.copyto(self.wheel_speed, np.broadcast_to(speed, (self.n, 4)))
        np.copyto(self.steering, np.broadcast_to(steering, (self.n, 4)))
        self.contact.stopped = self.wheel_speed == 0.0
        return True

    # -- the resting rover --------------------------------------------------------------------------
    def wheel_load(self) -> Array:
        """A quarter of the weight component normal to the terrain [N], shape (n, 1)."""
        if self.start_ground is not None:
            return (self.props.mass * self.gravity * self.start_ground.tilt_normal[:, 2] / 4.0)[:, None]
        alpha = np.deg2rad(self.slope.slope_deg)
        return (self.props.mass * self.gravity * np.cos(alpha) / 4.0)[:, None]

    def _place_on_ground(self, iterations: int = 4) -> Ground:
        """The start attitude and the ground under the wheels there (the plane at the origin aside).

        The body's z axis is the mean of the four wheels' normals, its x axis in that plane above
        the start heading; the centre of mass is above the start point. Iterated (the wheels'
        contact points move with the attitude); :meth:`initial_state` then sets the height.
        """
        n, start = self.n, self.start
        psi = np.deg2rad(start.heading_deg)
        heading = np.array([np.cos(psi), np.sin(psi)])
        position = np.zeros((n, 3))
        position[:, 0], position[:, 1] = start.x, start.y
        ground_height = float(self.terrain.height(start.x, start.y))
        position[:, 2] = ground_height - self.props.wheel_offsets[:, 0, 2] + self.radius
        normal = np.broadcast_to(self.terrain.normal(start.x, start.y), (n, 3))
        previous: Array | None = None
        ground = None
        for _ in range(iterations):
            rotation = local_frames(normal, heading)
            ground = self.ground_model.evaluate(position, rotation, previous)
            previous, normal = ground.normals, ground.tilt_normal
            position[:, 2] = self._height_on(ground, position, rotation, np.zeros((n, 1)))
        assert ground is not None
        self._start_rotation = local_frames(normal, heading)
        self._start_position = position
        self.contact.soil = self._soil_now(ground)
        return ground

    def _height_on(self, ground: Ground, position: Array, rotation: Array, sinkage: Array) -> Array:
        """The centre of mass height at which the wheels' mean height above their tangent planes is
        ``radius - sinkage`` (mean over the wheels)."""
        arms = np.einsum("nij,nkj->nki", rotation, self.props.wheel_offsets)
        n_k = ground.normals
        rest = position[:, None, 0] * n_k[..., 0] + position[:, None, 1] * n_k[..., 1]
        rest = rest + np.sum(arms * n_k, axis=-1) - ground.offsets
        target = self.radius - np.broadcast_to(sinkage, (self.n, 4))
        return np.asarray((target - rest).mean(axis=1) / n_k[..., 2].mean(axis=1))

    def _soil_now(self, ground: Ground) -> Soil:
        """The soil under every wheel (n, 4) where it varies, else the samples' soil (n, 1)."""
        if not self.soils.varies:
            return self.soil
        soil = self.soils.at(ground.contact_x, ground.contact_y)
        if self.per_wheel_derivatives is not None and self.soils.changed:
            self.per_wheel_derivatives.set_soil(soil)
        return soil

    def _static_sinkage(self, iterations: int = 60) -> Array:
        """Sinkage at which the normal force carries the wheel load (no slip), by bisection, (n, 1)."""
        target = self.wheel_load()
        low, high = np.zeros_like(target), np.full_like(target, self.radius)
        zero = np.zeros_like(target)
        for _ in range(iterations):
            mid = 0.5 * (low + high)
            fz = self.contact.soil_forces(mid, zero, zero)[..., 2]
            low, high = np.where(fz < target, mid, low), np.where(fz < target, high, mid)
        return 0.5 * (low + high)

    def _normal_stiffness(self, sinkage: Array) -> Array:
        zero = np.zeros_like(sinkage)
        step = 1e-7
        upper = self.contact.soil_forces(sinkage + step, zero, zero)[..., 2]
        lower = self.contact.soil_forces(np.maximum(sinkage - step, 0.0), zero, zero)[..., 2]
        return np.asarray((upper - lower) / (sinkage + step - np.maximum(sinkage - step, 0.0)))

    def initial_state(self) -> RoverState:
        """At rest on the slope, body parallel to the terrain, every wheel at the static sinkage.

        The centre of mass starts straight above the world origin (where the terrain surface crosses
        z = 0), so ``x = y = 0`` at t = 0. On other ground, or from another start pose, it starts
        above the start point, the body's z axis along the mean normal under the wheels and the
        wheels' mean height above their tangent planes their radius less the static sinkage.
        """
        n = self.n
        if self.start_ground is not None:
            position = self._start_position.copy()
            rotation = self._start_rotation.copy()
            position[:, 2] = self._height_on(self.start_ground, position, rotation, self.static_sinkage)
            return RoverState(position, rotation, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 4)))
        rotation = np.broadcast_to(self.slope.initial_attitude(), (n, 3, 3)).copy()
        # Height of the centre of mass above the surface: com_height less the sinkage.
        above = -self.props.wheel_offsets[:, 0, 2] + self.radius - self.static_sinkage[:, 0]
        alpha = np.deg2rad(self.slope.slope_deg)
        position = np.zeros((n, 3))
        position[:, 2] = above / np.cos(alpha)
        return RoverState(position, rotation, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 4)))

    # -- forces -----------------------------------------------------------------------------------
    def evaluate(
        self, state: RoverState, reuse: Linearisation | None = None, ground: Ground | None = None
    ) -> Evaluation:
        """All forces on the rovers, and the wheel forces' Jacobians unless ``reuse`` gives them.

        ``reuse`` is the linearisation of an earlier step: the Jacobians change slowly while the
        rover drives, and computing them costs three more calls of the terrain model. ``ground``:
        the ground under the wheels (default the plane of ``slope``).
        """
        fixed = self.commands is None
        steering = self.drive.steering if fixed and np.ndim(self.drive.steering) == 1 else self.steering
        if ground is None:
            geo = wheel_geometry(state, self.props.wheel_offsets, steering, self.slope, self.radius)
        else:
            geo = wheel_geometry(
                state,
                self.props.wheel_offsets,
                steering,
                self.slope,
                self.radius,
                ground.normals,
                ground.offsets,
            )
        u = np.concatenate([state.velocity, state.angular_velocity], axis=1)
        local = (geo.rows @ u[:, None, :, None])[..., 0]
        local[..., 3] += self.radius * (
            self.drive.wheel_speed if fixed and np.ndim(self.drive.wheel_speed) == 1 else self.wheel_speed
        )
        result = self.contact.evaluate(
            local[..., 0], local[..., 1], local[..., 2], local[..., 3], geo.sinkage, jacobian=reuse is None
        )
        to_wrench = wrench_map(geo)
        wheel_wrench = (to_wrench @ result.forces[..., None])[..., 0].sum(axis=1)
        if reuse is None:
            jac = result.jacobian
            assert jac is not None
            # Sum over wheels k and local outputs a of map[k, :, a] (d f_a / d q) rows[k]: one matmul.
            n = self.n
            stacked_map = to_wrench.transpose(0, 2, 1, 3).reshape(n, 6, 16)
            damping = stacked_map @ (jac[..., :4] @ geo.rows).reshape(n, 16, 6)
            stiffness = stacked_map @ (jac[..., 4, None] * geo.rows[..., None, 2, :]).reshape(n, 16, 6)
            reuse = Linearisation(damping, stiffness)
        m, inertia = mass_matrix(self.props.mass, self.props.inertia, state.rotation)
        spin = self.props.wheel_spin_inertia[:, None, None] * self.wheel_speed[:, :, None] * geo.axle
        force = wheel_wrench + body_forces(self.props.mass, inertia, state, spin.sum(axis=1), self.gravity)
        return Evaluation(geo.sinkage, result, force, m, reuse, u)

    def soil_spring(self) -> SoilSpring:
        """The energy stored in the soil under the wheels, tabulated for these samples' soils."""

        def normal_force(h: Array) -> Array:
            # The samples' soil (n, 1): where the soil varies under the wheels, the audit's path
            # integral of the model's normal force beyond this spring counts the difference.
            zero = np.zeros_like(h)
            state = WheelState(sinkage=h, slip_ratio=zero, slip_angle=zero)
            return np.asarray(self.contact.model.forces(state, self.soil, self.wheel).as_array()[..., 2])

        return SoilSpring(normal_force, self.n, self.radius)

    def mechanical_energy(self, state: RoverState) -> Array:
        """Kinetic plus gravitational potential energy [J], shape (n,) (wheel spin at its joint speed)."""
        return mechanical_energy(
            self.props.mass, self.props.inertia, self.gravity, state.position, state.rotation,
            state.velocity, state.angular_velocity,
        )  # fmt: skip


@dataclass(frozen=True, eq=False)
class Linearisation:
    """The wheel forces' dependence on the rover's motion, shape (n, 6, 6) each.

    ``damping`` is ``d wrench / d u``; ``stiffness`` is ``K`` with ``wrench(x + dt u) ~ wrench(x) - dt K u``
    (the normal forces' growth with sinkage).
    """

    damping: Array
    stiffness: Array


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Forces at one state: per-wheel results and the assembled (n, 6) / (n, 6, 6) arrays."""

    sinkage: Array
    contact: ContactResult
    force: Array
    mass_matrix: Array
    linearisation: Linearisation
    velocity: Array


@dataclass(frozen=True, eq=False)
class Trajectory:
    """What a run recorded at every output time (arrays over (n, time, ...))."""

    time: Array
    position: Array  # (n, t, 3)
    roll_pitch_yaw: Array  # (n, t, 3) rad
    slip_ratio: Array  # (n, t, 4)
    slip_angle: Array  # (n, t, 4) rad
    sinkage: Array
    wheel_forces: Array  # (n, t, 4, 4): fx, fy, fz, torque
    status: list[str]
    final_state: RoverState
    energy: Array  # (n, t) J, work of the wheel motors since t = 0


def run(
    system: RoverSystem,
    duration: float,
    dt: float,
    output_interval: float,
    jacobian_interval: int = 1,
    state: RoverState | None = None,
) -> Trajectory:
    """Integrate every sample from ``state`` (default: :meth:`RoverSystem.initial_state`).

    Steps: ``round(duration/dt)``; outputs every ``round(output_interval/dt)`` steps, t = 0 included.
    Off the plane the ground under the wheels is evaluated at the start of every step and held
    during it (:mod:`uqmob_numpy_rover.ground`); a rover whose wheel's contact point leaves the
    map stops with status ``off map``.
    """
    n_steps = round(duration / dt)
    every = max(1, round(output_interval / dt))
    n_out = n_steps // every + 1
    n = system.n
    state = system.initial_state() if state is None else state
    system.update_commands(0.0, dt, state.position, state.rotation, first=True)
    rec = _Recorder(n, n_out)
    audit = EnergyAudit(n, n_out, system.wheel_speed, system.props.mass, system.radius, system.soil_spring())
    alive = np.ones(n, dtype=bool)
    status = [OK] * n
    if system.engine == "numba":
        final = _run_compiled(system, n_steps, every, dt, jacobian_interval, state, rec, alive, status, audit)
        _flag_stuck(status, rec, system, dt * every)
        audit.flag(status, alive)
        return rec.trajectory(output_times(n_out, every, dt), status, final, audit.energy)
    linear: Linearisation | None = None
    tracked = not system.planar or system.soils.varies
    previous = None if system.start_ground is None else system.start_ground.normals
    tilt_normal = np.broadcast_to(system.slope.normal, (n, 3))
    for step in range(n_steps + 1):
        if step and system.update_commands(step * dt, dt, state.position, state.rotation):
            audit.set_wheel_speed(system.wheel_speed)
        ground = None
        if tracked:
            ground = system.ground_model.evaluate(state.position, state.rotation, previous)
            previous, tilt_normal = ground.normals, ground.tilt_normal
            _fail(status, alive, alive & ~ground.inside.all(axis=1), OFF_MAP, step * dt)
            system.contact.soil = system._soil_now(ground)
        ev = system.evaluate(
            state, None if step % jacobian_interval == 0 else linear, ground if not system.planar else None
        )
        linear = ev.linearisation
        sank = alive & (ev.sinkage.max(axis=1) >= system.radius)
        _fail(status, alive, sank, "stuck: a wheel sank deeper than its radius", step * dt)
        forces = ev.contact.forces
        soil_fz = ev.contact.soil_normal_force
        assert soil_fz is not None
        audit.step(dt, forces[..., 3], soil_fz, ev.sinkage, alive)
        if step % every == 0:
            rec.record(step // every, state, ev, alive)
            audit.record(step // every, system.mechanical_energy(state), ev.sinkage, alive)
        if step == n_steps:
            break
        matrix, force, damping, stiffness = ev.mass_matrix, ev.force, linear.damping, linear.stiffness
        if not alive.all():  # failed samples stand still: a unit mass under no force
            matrix = np.where(alive[:, None, None], matrix, np.eye(6))
            force = np.where(alive[:, None], force, 0.0)
            damping = np.where(alive[:, None, None], damping, 0.0)
            stiffness = np.where(alive[:, None, None], stiffness, 0.0)
        du = velocity_increment(matrix, force, damping, stiffness, ev.velocity, dt)
        new = advance(state, ev.velocity + du, system.wheel_speed, dt)
        diverged = alive & ~_sane(new)
        _fail(status, alive, diverged, "diverged", (step + 1) * dt)
        tipped = alive & (_tilt_deg(new, tilt_normal) > MAX_TILT_DEG)
        _fail(status, alive, tipped, "tipped over", (step + 1) * dt)
        state = new if alive.all() else new.select(alive, state)
    _flag_stuck(status, rec, system, dt * every)
    audit.flag(status, alive)
    return rec.trajectory(output_times(n_out, every, dt), status, state, audit.energy)


def _run_compiled(
    system: RoverSystem,
    n_steps: int,
    every: int,
    dt: float,
    jacobian_interval: int,
    state: RoverState,
    rec: _Recorder,
    alive: Mask,
    status: list[str],
    audit: EnergyAudit,
) -> RoverState:
    """:func:`run`'s loop on the kernels of :mod:`uqmob_numpy_rover.kernels` (state arrays in place)."""
    n, contact, props = system.n, system.contact, system.props
    position, rotation, velocity, omega, wheel_angle = (
        np.array(a, dtype=np.float64, order="C")
        for a in (state.position, state.rotation, state.velocity, state.angular_velocity, state.wheel_angle)
    )
    # The ground under the wheels: the plane's normal and offset 0 everywhere, or refreshed every step.
    normals = np.array(np.broadcast_to(system.slope.normal, (n, 4, 3)), dtype=np.float64, order="C")
    ground_offsets = np.zeros((n, 4))
    tilt_normal = np.array(np.broadcast_to(system.slope.normal, (n, 3)), dtype=np.float64, order="C")
    tracked = not system.planar or system.soils.varies
    previous = None if system.start_ground is None else system.start_ground.normals
    geometry = (
        np.ascontiguousarray(props.wheel_offsets, dtype=np.float64),
        system.steering,
        normals,
        ground_offsets,
        system.radius,
        system.wheel_speed,
        contact.creep_speed,
    )
    damping = np.ascontiguousarray(np.broadcast_to(contact.damping, (n, 4)), dtype=np.float64)
    inertia = (
        np.ascontiguousarray(props.mass, dtype=np.float64),
        np.ascontiguousarray(props.inertia, dtype=np.float64),
        np.ascontiguousarray(np.broadcast_to(props.wheel_spin_inertia, (n,)), dtype=np.float64),
        system.gravity,
    )
    states_now, states_jacobian = np.empty((3, 1, n, 4)), np.empty((3, 4, n, 4))
    derivatives, no_derivatives = np.empty((n, 4, 4, 3)), np.empty((0, 4, 4, 3))
    jacobian_forces = np.empty((n, 4, 4))
    exact = contact.derivatives
    force, mass_matrix = np.empty((n, 6)), np.empty((n, 6, 6))
    damping_jacobian, stiffness = np.zeros((n, 6, 6)), np.zeros((n, 6, 6))
    wheel_forces = np.empty((n, 4, 4))
    slip_ratio, slip_angle, sinkage = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 4))
    codes = np.zeros(n, dtype=np.int64)
    limits = (MAX_SPEED, MAX_ANGULAR_SPEED, MAX_TILT_DEG)
    wheel_speed = system.wheel_speed
    model_states, wheel_loads, implicit_euler_step = _step_kernels(n)
    for step in range(n_steps + 1):
        if step and system.update_commands(step * dt, dt, position, rotation):
            audit.set_wheel_speed(wheel_speed)
        if tracked:
            ground = system.ground_model.evaluate(position, rotation, previous)
            previous = ground.normals
            if not system.planar:
                normals[...] = ground.normals
                ground_offsets[...] = ground.offsets
                tilt_normal[...] = ground.tilt_normal
            _fail(status, alive, alive & ~ground.inside.all(axis=1), OFF_MAP, step * dt)
            contact.soil = system._soil_now(ground)
        refresh = step % jacobian_interval == 0
        states = states_jacobian if refresh and exact is None else states_now
        model_states(position, rotation, velocity, omega, *geometry, states)
        raw = None
        if refresh and exact is not None:
            exact(states[0, 0], states[1, 0], states[2, 0], jacobian_forces, derivatives)
        elif refresh:
            jacobian_raw = contact.soil_forces(states[0], states[1], states[2], contact.jacobian_model)
            kernels.finite_differences(jacobian_raw, states, derivatives)
            raw = jacobian_raw[0] if contact.jacobian_model is None else None
        if raw is None:
            raw = contact.soil_forces(states[0, 0], states[1, 0], states[2, 0])
        wheel_loads(
            position, rotation, velocity, omega, *geometry, damping, raw,
            derivatives if refresh else no_derivatives, *inertia,
            force, mass_matrix, damping_jacobian, stiffness, wheel_forces, slip_ratio, slip_angle, sinkage,
        )  # fmt: skip
        sank = alive & (sinkage.max(axis=1) >= system.radius)
        _fail(status, alive, sank, "stuck: a wheel sank deeper than its radius", step * dt)
        audit.step(dt, wheel_forces[..., 3], raw[..., 2], sinkage, alive)
        if step % every == 0:
            rec.record_arrays(
                step // every, position, rotation, slip_ratio, slip_angle, sinkage, wheel_forces, alive
            )
            energy = mechanical_energy(
                props.mass, props.inertia, system.gravity, position, rotation, velocity, omega
            )
            audit.record(step // every, energy, sinkage, alive)
        if step == n_steps:
            break
        implicit_euler_step(
            position, rotation, velocity, omega, wheel_angle, force, mass_matrix, damping_jacobian,
            stiffness, wheel_speed, dt, alive, tilt_normal, *limits, codes,
        )  # fmt: skip
        if codes.any():
            _fail(status, alive, alive & (codes == kernels.DIVERGED), "diverged", (step + 1) * dt)
            _fail(status, alive, alive & (codes == kernels.TIPPED), "tipped over", (step + 1) * dt)
    return RoverState(position, rotation, velocity, omega, wheel_angle)


def _step_kernels(n: int) -> tuple[Callable[..., None], Callable[..., None], Callable[..., None]]:
    """The per-step kernels for ``n`` samples: on numba's threads from ``PARALLEL_MIN_SAMPLES`` on."""
    chunks = numba.get_num_threads()
    if n < kernels.PARALLEL_MIN_SAMPLES or chunks == 1:
        return kernels.model_states, kernels.wheel_loads, kernels.implicit_euler_step
    return (
        partial(kernels.model_states_parallel, chunks),
        partial(kernels.wheel_loads_parallel, chunks),
        partial(kernels.implicit_euler_step_parallel, chunks),
    )


def _per_sample(soil: Soil, n: int) -> Soil:
    """The soil with every array field shaped (n, 1), to broadcast against the wheel axis."""
    from uqmob_terramechanics.soil import NUMERIC_FIELDS

    changes = {}
    for name in NUMERIC_FIELDS:
        value = np.asarray(getattr(soil, name), dtype=np.float64)
        if value.ndim:
            changes[name] = np.broadcast_to(value.reshape(-1), (n,)).reshape(n, 1)
    return soil.replace(**changes) if changes else soil


def _sane(state: RoverState) -> Mask:
    finite = np.isfinite(state.position).all(axis=1) & np.isfinite(state.rotation).all(axis=(1, 2))
    finite &= np.isfinite(state.velocity).all(axis=1) & np.isfinite(state.angular_velocity).all(axis=1)
    with np.errstate(invalid="ignore"):
        slow = (np.linalg.norm(state.velocity, axis=1) < MAX_SPEED) & (
            np.linalg.norm(state.angular_velocity, axis=1) < MAX_ANGULAR_SPEED
        )
    return np.asarray(finite & slow)


def _tilt_deg(state: RoverState, normal: Array) -> Array:
    """Each rover's tilt [deg] from its terrain normal ``normal`` (n, 3)."""
    up = state.rotation[:, :, 2]
    with np.errstate(invalid="ignore"):
        return np.asarray(np.rad2deg(np.arccos(np.clip(np.sum(up * normal, axis=1), -1.0, 1.0))))


def failure_status(reason: str, t: float) -> str:
    """A failed sample's ``status``: what happened and when.

    Examples
    --------
    >>> failure_status("tipped over", 1.4)
    'tipped over at t = 1.400 s'
    >>> failure_status("diverged", 5.94)
    'diverged at t = 5.940 s (not finite, or faster than 5 m/s or 20 rad/s)'
    """
    detail = f" {DIVERGED_DETAIL}" if reason == "diverged" else ""
    return f"{reason} at t = {t:.3f} s{detail}"


def _fail(status: list[str], alive: Mask, newly: Mask, reason: str, t: float) -> None:
    for i in np.flatnonzero(newly):
        status[i] = failure_status(reason, t)
    alive &= ~newly


def output_times(n_out: int, every: int, dt: float) -> Array:
    """The output times [s]: every ``every`` steps of ``dt``, rounded to the nanosecond.

    The rounding makes ``t`` the float a user types: ``3 * 5 * 0.03`` is 0.44999999999999996, but
    ``.sel(time=0.45)`` should find the output at 0.45 s.

    Examples
    --------
    >>> output_times(4, 3, 0.03).tolist()
    [0.0, 0.09, 0.18, 0.27]
    """
    return np.round(np.arange(n_out, dtype=np.float64) * every * dt, 9)


def stuck_reasons(
    position: Array, yaw: Array, drive: Drive, radius: float, interval: float, wheel_offsets: Array
) -> list[str]:
    """Why each sample counts as stuck ('' if it does not), from its recorded path.

    A sample is stuck when, over the last quarter of the run, its turning wheels advanced along
    their rolling directions at less than :data:`STUCK_SPEED_FRACTION` of their rim speeds (the
    median over those wheels; negative when a wheel moves against its drive). Each wheel's ground
    speed comes from the recorded path: the centre of mass's horizontal velocity plus the yaw rate
    times the wheel's offset, along the body heading turned by the wheel's steering angle. So a
    rover sliding backwards (at any speed) or only sideways is stuck, and one that turns, crabs,
    reverses or spins in place as commanded is not.

    Parameters
    ----------
    position : (n, t, 3)
        The recorded centre of mass [m] (NaN after a failure: those samples are not judged).
    yaw : (n, t)
        The recorded yaw [rad].
    drive : Drive
        The wheels' commands; wheels that stand still are not judged.
    radius : float
        Wheel radius [m].
    interval : float
        Time between outputs [s].
    wheel_offsets : (n, 4, 3) or (4, 3)
        Each wheel centre from the centre of mass, in the body frame [m].

    Examples
    --------
    >>> t = np.arange(9) * 0.5
    >>> forward = np.stack([0.01 * t, 0 * t, 0 * t], -1)  # 1 cm/s along the heading
    >>> path = np.stack([forward, -forward])  # and the same speed backwards
    >>> drive = Drive(np.full(4, 0.3), np.zeros(4))
    >>> offsets = np.array([[0.17, 0.12, 0.0], [0.17, -0.12, 0.0], [-0.17, 0.12, 0.0], [-0.17, -0.12, 0.0]])
    >>> for reason in stuck_reasons(path, np.zeros((2, 9)), drive, 0.055, 0.5, offsets):
    ...     print(repr(reason))
    ''
    'stuck: no headway over the last quarter of the run (the wheels advanced at -61 % of their rim speed)'
    """
    n, n_out = position.shape[:2]
    speeds = np.asarray(drive.wheel_speed, dtype=np.float64)
    turning = speeds != 0.0
    first = (3 * (n_out - 1)) // 4
    if n == 0 or not turning.any() or n_out - 1 - first < 1:
        return [""] * n
    if speeds.ndim == 2:  # a command per sample: judge each sample's turning wheels
        return _stuck_reasons_per_sample(position, yaw, drive, radius, interval, wheel_offsets, first)
    heading = np.unwrap(yaw[:, first:], axis=1)
    velocity = np.diff(position[:, first:, :2], axis=1) / interval  # (n, m, 2)
    yaw_rate = np.diff(heading, axis=1) / interval  # (n, m)
    mid = 0.5 * (heading[:, 1:] + heading[:, :-1])
    cos_h, sin_h = np.cos(mid)[..., None], np.sin(mid)[..., None]  # (n, m, 1)
    offsets = np.broadcast_to(wheel_offsets, (n, 4, 3))[:, None, :, :2]  # (n, 1, 4, 2)
    off_x = cos_h * offsets[..., 0] - sin_h * offsets[..., 1]  # world frame, (n, m, 4)
    off_y = sin_h * offsets[..., 0] + cos_h * offsets[..., 1]
    ground_x = velocity[..., 0, None] - yaw_rate[..., None] * off_y
    ground_y = velocity[..., 1, None] + yaw_rate[..., None] * off_x
    rolling = mid[..., None] + np.asarray(drive.steering)[None, None, :]
    along = ground_x * np.cos(rolling) + ground_y * np.sin(rolling)  # (n, m, 4)
    with np.errstate(invalid="ignore"):  # NaN (a record cut short by a failure) gives no verdict
        advance = np.median(along.mean(axis=1)[:, turning] / (radius * speeds[turning]), axis=1)
    return [
        "stuck: no headway over the last quarter of the run "
        f"(the wheels advanced at {100 * a:.0f} % of their rim speed)"
        if a < STUCK_SPEED_FRACTION
        else ""
        for a in advance
    ]


def _stuck_reasons_per_sample(
    position: Array,
    yaw: Array,
    drive: Drive,
    radius: float,
    interval: float,
    wheel_offsets: Array,
    first: int,
) -> list[str]:
    """:func:`stuck_reasons` with commands (n, 4): the median over each sample's own turning wheels."""
    n = position.shape[0]
    speeds = np.broadcast_to(np.asarray(drive.wheel_speed, dtype=np.float64), (n, 4))
    steering = np.broadcast_to(np.asarray(drive.steering, dtype=np.float64), (n, 4))
    turning = speeds != 0.0
    heading = np.unwrap(yaw[:, first:], axis=1)
    velocity = np.diff(position[:, first:, :2], axis=1) / interval
    yaw_rate = np.diff(heading, axis=1) / interval
    mid = 0.5 * (heading[:, 1:] + heading[:, :-1])
    cos_h, sin_h = np.cos(mid)[..., None], np.sin(mid)[..., None]
    offsets = np.broadcast_to(wheel_offsets, (n, 4, 3))[:, None, :, :2]
    off_x = cos_h * offsets[..., 0] - sin_h * offsets[..., 1]
    off_y = sin_h * offsets[..., 0] + cos_h * offsets[..., 1]
    ground_x = velocity[..., 0, None] - yaw_rate[..., None] * off_y
    ground_y = velocity[..., 1, None] + yaw_rate[..., None] * off_x
    rolling = mid[..., None] + steering[:, None, :]
    along = ground_x * np.cos(rolling) + ground_y * np.sin(rolling)
    safe = np.where(turning, radius * speeds, 1.0)
    ratio = np.where(turning, along.mean(axis=1) / safe, np.nan)
    reasons = []
    for i in range(n):
        if not turning[i].any():
            reasons.append("")
            continue
        with np.errstate(invalid="ignore"):
            a = float(np.median(ratio[i, turning[i]]))
        reasons.append(
            "stuck: no headway over the last quarter of the run "
            f"(the wheels advanced at {100 * a:.0f} % of their rim speed)"
            if a < STUCK_SPEED_FRACTION
            else ""
        )
    return reasons


def _flag_stuck(status: list[str], rec: _Recorder, system: RoverSystem, interval: float) -> None:
    """Mark the samples that ran without failing but made no headway (:func:`stuck_reasons`)."""
    drive = system.drive  # judged on the last commands (a plan's last leg, a follower's stop)
    if system.commands is not None or np.ndim(drive.wheel_speed) != 1 or np.ndim(drive.steering) != 1:
        drive = Drive(system.wheel_speed, system.steering)
    reasons = stuck_reasons(
        rec.position, rec.angles[..., 2], drive, system.radius, interval, system.props.wheel_offsets
    )
    for i, reason in enumerate(reasons):
        if reason and status[i] == OK:
            status[i] = reason


class _Recorder:
    def __init__(self, n: int, n_out: int) -> None:
        self.position = np.full((n, n_out, 3), np.nan)
        self.angles = np.full((n, n_out, 3), np.nan)
        self.slip = np.full((n, n_out, 4, 2), np.nan)
        self.sinkage = np.full((n, n_out, 4), np.nan)
        self.forces = np.full((n, n_out, 4, 4), np.nan)

    def record(self, k: int, state: RoverState, ev: Evaluation, alive: Mask) -> None:
        c = ev.contact
        self.record_arrays(
            k, state.position, state.rotation, c.slip_ratio, c.slip_angle, ev.sinkage, c.forces, alive
        )

    def record_arrays(
        self,
        k: int,
        position: Array,
        rotation: Array,
        slip_ratio: Array,
        slip_angle: Array,
        sinkage: Array,
        forces: Array,
        alive: Mask,
    ) -> None:
        a = alive
        self.position[a, k] = position[a]
        self.angles[a, k] = roll_pitch_yaw(rotation[a])
        self.slip[a, k, :, 0] = slip_ratio[a]
        self.slip[a, k, :, 1] = slip_angle[a]
        self.sinkage[a, k] = sinkage[a]
        self.forces[a, k] = forces[a]

    def trajectory(self, time: Array, status: list[str], final: RoverState, energy: Array) -> Trajectory:
        return Trajectory(
            energy=energy,
            time=time,
            position=self.position,
            roll_pitch_yaw=self.angles,
            slip_ratio=self.slip[..., 0],
            slip_angle=self.slip[..., 1],
            sinkage=self.sinkage,
            wheel_forces=self.forces,
            status=status,
            final_state=final,
        )
