"""The two directions of the Bullet-soil coupling: wheel states out of Bullet, wheel loads into it.

:func:`read_body` reads the body (the rover's centre of mass and attitude). :func:`read_wheels`
reads where each wheel is and how it moves (one ``getLinkStates`` call for the four links) and
expresses it in the wheel frames of :mod:`uqmob_bullet_rover.frames`: the local velocities
``(vx, vy, vz)``, the rim speed ``r w`` (the wheel's absolute spin about its axle, joint speed plus
the body's rotation, as in ``numpy-rover``) and the sinkage ``r - (height of the wheel centre above
the terrain)``.

:func:`apply_wheel_loads` (or :func:`apply_world_loads`, for loads already in world coordinates)
applies the soil's force on each wheel at the wheel's centre, in world coordinates (``WORLD_FRAME``:
the point is a world point, not an offset), and the soil's moment
``-torque * axle`` on the wheel link (``WORLD_FRAME`` too; the terrain model's torque is positive
when it opposes forward rolling, and a positive turn about the left-pointing axle rolls forward).
Acting at the wheel centre, the force reaches the body through the joint; the moment acts on the
wheel against its velocity motor. This is eq. (17)'s ``J^T [F_e; N_e]`` with ``F_e`` at each
wheel's centroid, the same point ``numpy-rover`` uses. Bullet clears applied loads after every
``stepSimulation``: they are applied again before every step.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType

import numpy as np
import numpy.typing as npt

from uqmob_bullet_rover._compiled import body_state, terrain_wheel_kinematics, wheel_kinematics
from uqmob_bullet_rover.frames import to_world
from uqmob_bullet_rover.ground import Ground, WheelGround
from uqmob_bullet_rover.multibody import RoverBody

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BodyState:
    """The rover's rigid-body state read from Bullet (world frame).

    ``position`` and ``velocity`` are those of the rover's centre of mass (body and wheels), as in
    ``numpy-rover``'s outputs; ``rotation`` is body to world.
    """

    position: Array  # (3,)
    rotation: Array  # (3, 3)
    velocity: Array  # (3,)
    angular_velocity: Array  # (3,)


@dataclass(frozen=True, eq=False)
class WheelKinematics:
    """Each wheel's frame, local velocities, rim speed and sinkage; arrays over the four wheels."""

    frames: Array  # (4, 3, 3), rows: heading, left, normal (world)
    centres: Array  # (4, 3) world
    axles: Array  # (4, 3) world, pointing to each wheel's left
    local_velocity: Array  # (4, 3): vx, vy, vz in the wheel frame
    rim_speed: Array  # (4,) r * (absolute spin about the axle) [m/s]
    sinkage: Array  # (4,) [m]


def read_body(p: ModuleType, rover: RoverBody) -> BodyState:
    """The rover's centre of mass, attitude and velocities from Bullet's base state.

    The wheels only spin about axles fixed in the body, so the rover's centre of mass is a point
    of the body: ``rover.body_offset`` below the base's centre of mass.
    """
    position, orientation = p.getBasePositionAndOrientation(rover.body, physicsClientId=rover.client)
    velocity, angular = p.getBaseVelocity(rover.body, physicsClientId=rover.client)
    angular_velocity = np.array(angular)
    rotation, com, com_velocity = body_state(
        np.array(position), np.array(orientation), np.array(velocity), angular_velocity, rover.body_offset
    )
    return BodyState(
        position=com, rotation=rotation, velocity=com_velocity, angular_velocity=angular_velocity
    )


def read_wheels(
    p: ModuleType, rover: RoverBody, rotation: Array, normal: Array, radius: float
) -> WheelKinematics:
    """Wheel frames, local velocities, rim speeds and sinkages of the four wheels.

    Parameters
    ----------
    p : module
        ``pybullet``.
    rover : RoverBody
    rotation : ndarray, shape (3, 3)
        The body's attitude (from :func:`read_body`), which carries the wheels' steered headings.
    normal : ndarray, shape (3,)
        Terrain normal (world).
    radius : float
        Wheel radius [m].
    """
    states = p.getLinkStates(
        rover.body, list(rover.wheel_links), computeLinkVelocity=1, physicsClientId=rover.client
    )
    centres = np.array([s[0] for s in states])
    velocities = np.array([s[6] for s in states])
    spins = np.array([s[7] for s in states])
    frames, axles, local, rim, sinkage = wheel_kinematics(
        rotation, centres, velocities, spins, rover.axles, normal, radius
    )
    return WheelKinematics(
        frames=frames, centres=centres, axles=axles, local_velocity=local, rim_speed=rim, sinkage=sinkage
    )


def read_wheels_on(
    p: ModuleType, rover: RoverBody, rotation: Array, ground: Ground, previous_normals: Array | None
) -> tuple[WheelKinematics, WheelGround]:
    """:func:`read_wheels` on any terrain: each wheel against the tangent plane of the ground under it.

    ``previous_normals`` (4, 3) are the normals under the wheels at the previous step (None at
    the first): they locate the contact points (:meth:`uqmob_bullet_rover.ground.Ground.at`).
    """
    states = p.getLinkStates(
        rover.body, list(rover.wheel_links), computeLinkVelocity=1, physicsClientId=rover.client
    )
    centres = np.array([s[0] for s in states])
    velocities = np.array([s[6] for s in states])
    spins = np.array([s[7] for s in states])
    under = ground.at(centres, previous_normals)
    frames, axles, local, rim, sinkage = terrain_wheel_kinematics(
        rotation, centres, velocities, spins, rover.axles, under.normals, under.offsets, ground.radius
    )
    wheels = WheelKinematics(
        frames=frames, centres=centres, axles=axles, local_velocity=local, rim_speed=rim, sinkage=sinkage
    )
    return wheels, under


def apply_wheel_loads(
    p: ModuleType, rover: RoverBody, wheels: WheelKinematics, forces: npt.ArrayLike, torques: npt.ArrayLike
) -> None:
    """Apply soil forces ``(4, 3)`` (wheel frames) at the wheel centres and resistive torques ``(4,)``.

    Parameters
    ----------
    forces : array_like, shape (4, 3)
        ``(fx, fy, fz)`` on each wheel in its wheel frame [N] (the terrain model's convention).
    torques : array_like, shape (4,)
        Resistive axle torque of each wheel [N m], positive opposing forward rolling.
    """
    world = to_world(wheels.frames, forces)
    moments = -np.asarray(torques, dtype=np.float64)[:, None] * wheels.axles
    apply_world_loads(p, rover, wheels.centres, world, moments)


def apply_world_loads(p: ModuleType, rover: RoverBody, points: Array, forces: Array, moments: Array) -> None:
    """Apply world-frame forces ``(4, 3)`` at world points ``(4, 3)`` and moments ``(4, 3)`` to the wheels."""
    for k, link in enumerate(rover.wheel_links):
        p.applyExternalForce(
            rover.body,
            link,
            forces[k].tolist(),
            points[k].tolist(),
            p.WORLD_FRAME,
            physicsClientId=rover.client,
        )
        p.applyExternalTorque(
            rover.body, link, moments[k].tolist(), p.WORLD_FRAME, physicsClientId=rover.client
        )
