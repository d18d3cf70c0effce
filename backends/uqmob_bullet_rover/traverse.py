"""One traverse of one rover in this process's Bullet world, recorded like ``numpy-rover``'s.

Everything that is not "how the rover moves" is ``numpy-rover``'s, so the two backends differ only
in their dynamics: :class:`uqmob_numpy_rover.simulation.RoverSystem` (for one sample) gives the mass
properties, the wheel contact (terrain model, slip mirroring and low-speed fade, the vertical soil
damper and its coefficient from ``damping_ratio``), the static sinkage and the initial state, and
the result is a :class:`uqmob_numpy_rover.simulation.Trajectory` with the same failure rules.

Each Bullet step:

1. read the body and the four wheel links from Bullet (:mod:`uqmob_bullet_rover.coupling`);
2. wheel-frame velocities, rim speeds and sinkages; slip ratio and slip angle; the four wheels
   through the terrain model in one vectorised call (``WheelContact.soil_forces``); the reversing
   mirror, low-speed fade and vertical damper of ``WheelContact.evaluate`` (``numpy-rover``'s
   compiled :func:`~uqmob_numpy_rover.kernels.contact_inputs` and
   :func:`~uqmob_numpy_rover.kernels.contact_forces`);
3. apply the forces at the wheel centres and the resistive torques on the wheel links;
4. ``stepSimulation``: Bullet's semi-implicit Euler for the multibody, with the wheel joints'
   velocity motors solved as constraints.

Off today's plane (a heightmap, a start pose, soil that varies) step 2 takes the ground under
each wheel's contact point (:class:`uqmob_bullet_rover.ground.Ground`, ``numpy-rover``'s
geometry) and the soil there (``numpy-rover``'s ``WheelSoils``, looked up again only when it can
have changed, :class:`_SoilCache`); a wheel off the map ends the run ``off map``. A drive plan is
asked on ``numpy-rover``'s step grid before step 1 (new speeds at once, new steering by
rebuilding the rover). Wheels told to stand still get their horizontal forces through the
linearly implicit step of the fade's damper (:func:`~uqmob_bullet_rover._compiled.hold_locked_wheels`),
which the explicit step cannot carry.

Time step: the scenario's ``dt_s`` split into equal sub-steps no longer than ``max_step`` (2 ms by
default). The wheel forces enter explicitly, once per step, and act as stiff velocity dampers
(at the paper's 16.5 mm/s rim speed, 1 mm/s of velocity moves the slip ratio by 0.06: thousands
of N s/m on a 13.4 kg rover) and a stiff vertical spring (about 100 rad/s). Measured on the paper's
side-slope traverse: steps up to 5 ms are stable on both soils, 10 ms diverges on the lunar
simulant within 0.4 s; 2 ms keeps a factor 2.5 of margin for off-nominal soils, and moves the final
position of a 30 s traverse by 0.01 mm against 1 ms. ``numpy-rover``'s linearly implicit 20 ms steps
cannot be used with explicitly applied forces.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from uqmob_bullet_rover._compiled import (
    FAILURES,
    bilinear,
    failure_code,
    hold_locked_wheels,
    nearest_rows,
    world_loads,
)
from uqmob_bullet_rover.client import fresh_world, import_pybullet
from uqmob_bullet_rover.coupling import BodyState, apply_world_loads, read_body, read_wheels, read_wheels_on
from uqmob_bullet_rover.ground import Ground
from uqmob_bullet_rover.heightfield import load_ground
from uqmob_bullet_rover.multibody import build_rover, change_wheel_speeds, resteer, set_wheel_speeds
from uqmob_numpy_rover.drive_plan import DriveCommands
from uqmob_numpy_rover.dynamics import RoverState
from uqmob_numpy_rover.energy import EnergyAudit, mechanical_energy
from uqmob_numpy_rover.frames import Slope, roll_pitch_yaw
from uqmob_numpy_rover.ground import WheelSoils
from uqmob_numpy_rover.kernels import contact_forces, contact_inputs
from uqmob_numpy_rover.simulation import (
    MAX_ANGULAR_SPEED,
    MAX_SPEED,
    MAX_TILT_DEG,
    OFF_MAP,
    OK,
    Drive,
    RoverSystem,
    Trajectory,
    failure_status,
    output_times,
    stuck_reasons,
)
from uqmob_numpy_rover.slip import DEFAULT_CREEP_SPEED
from uqmob_numpy_rover.vehicle import Vehicle
from uqmob_terrain.protocol import Terrain
from uqmob_terrain.scenario import StartPose
from uqmob_terrain.soil_map import SoilClassMap
from uqmob_terramechanics.protocol import TerrainModel, WheelState
from uqmob_terramechanics.soil import Soil

Array = npt.NDArray[np.float64]

DEFAULT_MAX_STEP = 2e-3
"""Longest Bullet step [s]: stable with explicit wheel forces on both paper soils (see module docstring)."""


def substeps(dt: float, max_step: float = DEFAULT_MAX_STEP) -> int:
    """Bullet steps per scenario step ``dt``: the fewest equal parts no longer than ``max_step``.

    Examples
    --------
    >>> substeps(0.02, 0.0025), substeps(0.001, 0.0025)
    (8, 1)
    """
    return max(1, math.ceil(dt / max_step - 1e-9))


def run_traverse(
    vehicle: Vehicle,
    soil: Soil,
    model: TerrainModel,
    slope: Slope,
    drive: Drive,
    duration: float,
    dt: float,
    output_interval: float,
    gravity: float = 9.81,
    damping_ratio: float = 0.5,
    creep_speed: float = DEFAULT_CREEP_SPEED,
    max_step: float = DEFAULT_MAX_STEP,
    *,
    terrain: Terrain | None = None,
    start: StartPose | None = None,
    soil_map: SoilClassMap | None = None,
    fields: Mapping[str, tuple[Any, Array]] | None = None,
    field_grid: tuple[Array, Array] | None = None,
    base_soil: Soil | None = None,
    commands: DriveCommands | None = None,
    show_ground: bool = True,
    gui: bool = False,
) -> Trajectory:
    """Simulate one rover (scalar ``vehicle`` and ``soil`` fields) in Bullet; a one-sample Trajectory.

    Bullet steps ``dt / substeps(dt, max_step)``; outputs are recorded every ``output_interval``,
    t = 0 included, at the times ``numpy-rover`` records them; after a failure the remaining outputs
    are NaN and ``status`` says what happened and when.

    ``terrain`` (default: the plane of ``slope``) is the ground, ``start`` the pose on it (default:
    the origin, heading ``+x``), ``soil_map``, ``fields`` and ``base_soil`` the soil under each
    wheel (default: ``soil`` everywhere), all as for ``numpy-rover``'s
    :class:`~uqmob_numpy_rover.simulation.RoverSystem`, which places the rover at rest on the
    ground; ``field_grid`` is the grid ``(x, y)`` the ``fields`` were expanded on. On a plane
    through the origin from the default start this is the planar rover exactly; on any other
    terrain each wheel meets the tangent plane of the ground under it
    (:mod:`uqmob_bullet_rover.ground`) and a wheel whose contact point leaves the map stops the
    run with status ``off map``. ``commands`` (default: ``drive`` throughout) is a drive plan or a
    waypoint follower (:mod:`uqmob_numpy_rover.drive_plan`), asked on ``numpy-rover``'s step
    grid (every ``dt``) whenever its commands may change: a new speed is taken at once by every
    joint (and by the energy audit's work), a new steering rebuilds the rover in the same motion
    (:func:`~uqmob_bullet_rover.multibody.resteer`). ``show_ground`` adds the terrain to the
    Bullet world as a static body without collisions (:mod:`uqmob_bullet_rover.heightfield`), for
    a viewer; ``gui`` runs in PyBullet's GUI window, the camera on the rover's start.
    """
    p = import_pybullet()
    system = RoverSystem(
        vehicle, soil, model, slope, drive, 1, gravity, damping_ratio, creep_speed,
        terrain=terrain, start=start, soil_map=soil_map, fields=fields, base_soil=base_soil,
    )  # fmt: skip
    radius = system.radius
    ground = Ground(system.terrain, radius)
    # Today's planar rover: one normal, the plane through the origin, one soil (numpy-rover's test).
    planar = system.start_ground is None
    parts = substeps(dt, max_step)
    step = dt / parts
    # The same step counts and output times as numpy-rover's run(), in units of the Bullet step.
    n_steps = round(duration / dt) * parts
    every = max(1, round(output_interval / dt)) * parts
    n_out = n_steps // every + 1
    time = output_times(n_out, every // parts, dt)

    client = fresh_world((0.0, 0.0, -gravity), step, gui)
    if show_ground or gui:
        load_ground(p, client, system.terrain)
    initial = system.initial_state()
    if gui:
        p.resetDebugVisualizerCamera(1.2, -60.0, -25.0, initial.position[0].tolist(), physicsClientId=client)
    rover = build_rover(p, client, vehicle, drive.steering, initial.position[0], initial.rotation[0])
    set_wheel_speeds(p, rover, drive.wheel_speed)

    record = _Record(n_out)
    props = system.props
    # The commands in force (a drive plan changes them; the energy audit is told).
    speeds = np.array(np.broadcast_to(drive.wheel_speed, (1, 4)), dtype=np.float64, order="C")
    steering = np.array(np.broadcast_to(drive.steering, (4,)), dtype=np.float64)
    planned = commands is not None and not commands.constant
    audit = EnergyAudit(1, n_out, speeds, props.mass, radius, system.soil_spring())
    alive = np.ones(1, dtype=bool)
    status = OK
    normal = slope.normal
    contact = system.contact
    damping = np.asarray(contact.damping, dtype=np.float64).reshape(-1)
    one_damping = bool(np.all(damping == damping[0]))
    soils = system.soils
    cached = _SoilCache(soils, soil_map, field_grid)
    normals = None if system.start_ground is None else system.start_ground.normals[0]
    # Locked wheels' horizontal forces made stable (_compiled.hold_locked_wheels), a quarter of the mass each.
    held_force, held = np.zeros((4, 2)), np.zeros(4, dtype=bool)
    hold_gain = step / (float(props.mass[0]) / 4.0)
    body = read_body(p, rover)
    for k in range(n_steps + 1):
        if planned and k % parts == 0:
            assert commands is not None
            t = (k // parts) * dt
            if commands.changes_at(t, dt):
                yaw = np.array([math.atan2(body.rotation[1, 0], body.rotation[0, 0])])
                new_speeds, new_steering = (
                    np.asarray(c, dtype=np.float64)[0] for c in commands.at(t, body.position[None], yaw)
                )
                if not np.array_equal(new_steering, steering):
                    rover = resteer(p, rover, vehicle, new_steering)
                    steering = new_steering.copy()
                    body = read_body(p, rover)
                if not np.array_equal(new_speeds, speeds[0]):
                    change_wheel_speeds(p, rover, new_speeds)
                    speeds[0] = new_speeds
                    audit.set_wheel_speed(speeds)
        if planar:
            wheels = read_wheels(p, rover, body.rotation, normal, radius)
        else:
            wheels, under = read_wheels_on(p, rover, body.rotation, ground, normals)
            if not under.inside:
                status = failure_status(OFF_MAP, k * step)
                break
            normals, normal = under.normals, under.tilt_normal
        if wheels.sinkage.max() >= radius:
            status = failure_status("stuck: a wheel sank deeper than its radius", k * step)
            break
        slip_ratio, slip_angle, direction, scale, scale_long = contact_inputs(
            wheels.local_velocity, wheels.rim_speed, creep_speed
        )
        if soils.varies:
            here = cached.at(under.foot_x, under.foot_y)
            state = WheelState(wheels.sinkage[None], slip_ratio[None], slip_angle[None])
            raw = np.ascontiguousarray(model.forces(state, here, contact.wheel).as_array()[0])
        else:
            raw = contact.soil_forces(wheels.sinkage, slip_ratio, slip_angle)
        vz = wheels.local_velocity[:, 2]
        if one_damping:
            forces = contact_forces(raw, direction, scale, scale_long, wheels.sinkage, vz, damping[0])
        else:  # wheels on different soils at the start: each its own damper
            forces = np.concatenate([
                contact_forces(
                    raw[i : i + 1], direction[i : i + 1], scale[i : i + 1], scale_long[i : i + 1],
                    wheels.sinkage[i : i + 1], vz[i : i + 1], damping[i],
                )
                for i in range(4)
            ])  # fmt: skip
        stopped = speeds[0] == 0.0
        if stopped.any():
            hold_locked_wheels(forces, wheels.local_velocity, stopped, held_force, held, hold_gain)
        world, moments = world_loads(forces, wheels.frames, wheels.axles)
        audit.step(step, forces[None, :, 3], raw[None, :, 2], wheels.sinkage[None], alive)
        if k % every == 0:
            record.add(k // every, body, wheels.sinkage, slip_ratio, slip_angle, forces)
            energy = mechanical_energy(
                props.mass, props.inertia, gravity, body.position[None], body.rotation[None],
                body.velocity[None], body.angular_velocity[None],
            )  # fmt: skip
            audit.record(k // every, energy, wheels.sinkage[None], alive)
        if k == n_steps:
            break
        apply_world_loads(p, rover, wheels.centres, world, moments)
        p.stepSimulation(physicsClientId=client)
        body = read_body(p, rover)
        problem = _failure(body, normal)
        if problem:
            status = failure_status(problem, (k + 1) * step)
            break
    if status == OK:
        # Judged by the last commands, as numpy-rover judges a drive plan.
        last = Drive(speeds[0].copy(), steering.copy()) if planned else drive
        reasons = stuck_reasons(
            record.position[None], record.angles[None, :, 2], last, radius, every * step,
            system.props.wheel_offsets,
        )  # fmt: skip
        statuses = [reasons[0] or OK]
        audit.flag(statuses, alive)  # a run that failed otherwise is not judged
        status = statuses[0]
    joints = p.getJointStates(rover.body, list(rover.wheel_links), physicsClientId=client)
    final = RoverState(
        body.position[None],
        body.rotation[None],
        body.velocity[None],
        body.angular_velocity[None],
        np.array([[j[0] for j in joints]]),
    )
    return record.trajectory(time, status, final, audit.energy)


class _SoilCache:
    """Each wheel's soil (numpy-rover's :class:`~uqmob_numpy_rover.ground.WheelSoils`), cheaply.

    ``WheelSoils.at`` costs about half a millisecond for four wheels (longer than a Bullet step),
    so it is called only when a wheel enters a cell of another soil-map class (or at every step
    for a random field without a separable KL expansion). A random field whose expansion is
    separable is read at every step from its realisation on the grid (``RandomField.grid_values``)
    by :func:`~uqmob_bullet_rover._compiled.bilinear`: its modes are products of 1-D eigenvectors
    interpolated linearly between nodes, so the bilinear interpolant of the grid values is the
    field itself (to round-off, tested); a lognormal field is interpolated in its logarithm,
    ``mu + s g``, for the same reason.
    """

    def __init__(
        self, soils: WheelSoils, soil_map: SoilClassMap | None, grid: tuple[Array, Array] | None
    ) -> None:
        self.soils = soils
        self.soil_map = soil_map
        self.soil: Soil | None = None
        if soil_map is not None:  # SoilClassMap.rows_at as a grid of rows, read by a compiled lookup
            x, y = soil_map.x, soil_map.y
            self.rows_grid = np.ascontiguousarray(np.searchsorted(soil_map.codes, soil_map.classes))
            self.axes = (
                float(x[0]), float((x[-1] - x[0]) / (x.size - 1)), x.size,
                float(y[0]), float((y[-1] - y[0]) / (y.size - 1)), y.size,
            )  # fmt: skip
            self.rows = np.full(4, -1, dtype=self.rows_grid.dtype)
        self.fast: dict[str, tuple[Array, bool]] = {}
        for name, (field, xi) in soils.fields.items():
            if grid is not None and field.expansion.method == "separable":
                values = np.asarray(field.grid_values(xi), dtype=np.float64)[0]
                log = field.spec.distribution == "lognormal"
                self.fast[name] = (np.ascontiguousarray(np.log(values) if log else values), log)
        self.grid = grid
        self.exact_every_step = len(self.fast) < len(soils.fields)

    def at(self, x: Array, y: Array) -> Soil:
        """The soil under wheels whose contact points are at ``(x, y)`` (4,): fields (1, 4)."""
        renew = self.soil is None or self.exact_every_step
        if self.soil_map is not None:
            x0, hx, nx, y0, hy, ny = self.axes
            renew = nearest_rows(self.rows_grid, x0, hx, nx, y0, hy, ny, x, y, self.rows) or renew
        if renew:
            self.soil = self.soils.at(x[None], y[None])
        assert self.soil is not None
        if self.fast and not self.exact_every_step:
            assert self.grid is not None
            for name, (values, log) in self.fast.items():
                here = bilinear(values, self.grid[0], self.grid[1], x, y)
                target = getattr(self.soil, name)
                target[0] = np.exp(here) if log else here
        return self.soil


def _failure(body: BodyState, normal: Array) -> str:
    """``numpy-rover``'s failure rules for one rover: diverged or tipped over ('' when fine)."""
    code = failure_code(
        body.position,
        body.rotation,
        body.velocity,
        body.angular_velocity,
        normal,
        MAX_SPEED,
        MAX_ANGULAR_SPEED,
        MAX_TILT_DEG,
    )
    return FAILURES[code]


class _Record:
    """Outputs at the recording times, NaN where the run did not get to."""

    def __init__(self, n_out: int) -> None:
        self.position = np.full((n_out, 3), np.nan)
        self.angles = np.full((n_out, 3), np.nan)
        self.slip_ratio = np.full((n_out, 4), np.nan)
        self.slip_angle = np.full((n_out, 4), np.nan)
        self.sinkage = np.full((n_out, 4), np.nan)
        self.forces = np.full((n_out, 4, 4), np.nan)

    def add(
        self, i: int, body: BodyState, sinkage: Array, slip_ratio: Array, slip_angle: Array, forces: Array
    ) -> None:
        self.position[i] = body.position
        self.angles[i] = roll_pitch_yaw(body.rotation)
        self.slip_ratio[i] = slip_ratio
        self.slip_angle[i] = slip_angle
        self.sinkage[i] = sinkage
        self.forces[i] = forces

    def trajectory(self, time: Array, status: str, final: RoverState, energy: Array) -> Trajectory:
        return Trajectory(
            energy=energy,
            time=time,
            position=self.position[None],
            roll_pitch_yaw=self.angles[None],
            slip_ratio=self.slip_ratio[None],
            slip_angle=self.slip_angle[None],
            sinkage=self.sinkage[None],
            wheel_forces=self.forces[None],
            status=[status],
            final_state=final,
        )
