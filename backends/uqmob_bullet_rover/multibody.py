"""The rover as a PyBullet multibody: a box body and four revolute wheels, from the shared vehicle.

Every number comes from :class:`uqmob_numpy_rover.vehicle.Vehicle` (through
:func:`~uqmob_numpy_rover.vehicle.mass_properties` for the wheel positions), so both backends drive
the same rover:

- base link: the body without the wheels, its frame at the body's own centre of mass (which sits
  above the rover's by ``4 m_w (com_height - r) / m_b``), with the vehicle's body inertia;
- four child links, one per wheel in ``WHEEL_NAMES`` order, each a revolute joint about the wheel's
  axle (pointing to the wheel's left, so a positive joint speed rolls the wheel forward), its frame
  at the wheel centre and turned by the wheel's steering angle about the body's z axis; inertia of
  a solid cylinder of the wheel's mass and size.

The collision shapes only give the bodies a shape: every link's collision group and mask are 0, so
Bullet never makes contacts for them and the wheel-soil model is the only thing touching the ground.
Bullet's default linear and angular damping (0.04) is set to 0 on every link, so the soil is the
only dissipation, as in ``numpy-rover``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
import numpy.typing as npt

from uqmob_numpy_rover.vehicle import WHEEL_NAMES, Vehicle, mass_properties, wheel_inertia

Array = npt.NDArray[np.float64]

#: Joint-motor torque limit [N m]: far above the soil's resistive torque (about 1 N m), so the
#: velocity-controlled wheels hold their set speed as ``numpy-rover``'s ideal controller does.
MOTOR_TORQUE_LIMIT = 100.0


@dataclass(frozen=True)
class RoverBody:
    """What the multibody builder returns: Bullet ids and the fixed geometry of the links.

    Attributes
    ----------
    client : int
        Physics client the body lives in.
    body : int
        Multibody id.
    wheel_links : tuple of int
        Link (and joint) index of each wheel, in ``WHEEL_NAMES`` order.
    body_offset : ndarray, shape (3,)
        The body's own centre of mass relative to the rover's, body frame [m].
    axles : ndarray, shape (4, 3)
        Wheel axles in the body frame (pointing to each wheel's left).
    total_mass : float
        Body plus wheels [kg].
    wheel_speed_command : ndarray, shape (4,)
        The wheel joints' velocity-motor targets [rad/s] (set by :func:`set_wheel_speeds`).
    """

    client: int
    body: int
    wheel_links: tuple[int, ...]
    body_offset: Array
    axles: Array
    total_mass: float
    wheel_speed_command: Array = field(default_factory=lambda: np.zeros(4))


def box_from_inertia(mass: float, inertia: tuple[float, float, float]) -> tuple[float, float, float]:
    """Edge lengths (x, y, z) [m] of the solid box with this mass and principal inertia.

    Examples
    --------
    >>> from uqmob_numpy_rover.vehicle import box_inertia
    >>> [round(v, 6) for v in box_from_inertia(12.2, box_inertia(12.2, 0.44, 0.30, 0.30))]
    [0.44, 0.3, 0.3]
    """
    ixx, iyy, izz = inertia
    squares = (6.0 * (iyy + izz - ixx) / mass, 6.0 * (ixx + izz - iyy) / mass, 6.0 * (ixx + iyy - izz) / mass)
    # Inertias that no box has (triangle inequality violated) still get a small visible shape.
    return tuple(float(np.sqrt(max(s, 1e-6))) for s in squares)  # type: ignore[return-value]


def cylinder_inertia(mass: float, radius: float, width: float) -> tuple[float, float, float]:
    """Principal inertia (forward, axle, up) [kg m^2] of a solid cylinder whose axis is the axle.

    ``numpy-rover``'s :func:`~uqmob_numpy_rover.vehicle.wheel_inertia` on the link's axes.

    Examples
    --------
    >>> [round(v, 7) for v in cylinder_inertia(0.3, 0.05, 0.06)]
    [0.0002775, 0.000375, 0.0002775]
    """
    transverse, spin = (float(v) for v in wheel_inertia(mass, radius, width))
    return (transverse, spin, transverse)


def _scalar(vehicle: Vehicle, name: str) -> float:
    value = np.asarray(getattr(vehicle, name), dtype=np.float64)
    if value.size != 1:
        raise ValueError(f"bullet-rover builds one rover at a time: vehicle {name} must be a scalar")
    return float(value.reshape(()))


def steered_axles(steering: npt.ArrayLike) -> Array:
    """Axle directions (body frame) of wheels steered by ``steering`` [rad] (positive: to the left).

    Examples
    --------
    >>> (steered_axles([0.0, np.pi / 2]).round(12) + 0.0).tolist()
    [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]
    """
    steering = np.asarray(steering, dtype=np.float64)
    return np.stack([-np.sin(steering), np.cos(steering), np.zeros_like(steering)], axis=-1)


def build_rover(
    p: ModuleType,
    client: int,
    vehicle: Vehicle,
    steering: npt.ArrayLike = (0.0, 0.0, 0.0, 0.0),
    position: npt.ArrayLike = (0.0, 0.0, 0.0),
    rotation: npt.ArrayLike | None = None,
) -> RoverBody:
    """Create the rover in ``client`` with its centre of mass at ``position`` and attitude ``rotation``.

    Parameters
    ----------
    p : module
        The ``pybullet`` module (see :func:`uqmob_bullet_rover.client.import_pybullet`).
    client : int
        Physics client id.
    vehicle : Vehicle
        The rover; every field a scalar.
    steering : array_like, shape (4,)
        Steering angle of each wheel [rad], positive to the left; part of the links' frames (no
        steering joint): a drive plan's new steering rebuilds the rover with :func:`resteer`.
    position : array_like, shape (3,)
        World position of the rover's centre of mass (body and wheels) [m].
    rotation : array_like, shape (3, 3), optional
        Body-to-world rotation; identity by default.

    Examples
    --------
    >>> from uqmob_bullet_rover.client import fresh_world, import_pybullet
    >>> p = import_pybullet()
    >>> rover = build_rover(p, fresh_world((0.0, 0.0, -9.81), 1e-3), Vehicle())
    >>> p.getNumJoints(rover.body, physicsClientId=rover.client), round(rover.total_mass, 6)
    (4, 13.4)
    """
    from scipy.spatial.transform import Rotation

    props = mass_properties(vehicle, 1)
    body_mass, wheel_mass = _scalar(vehicle, "body_mass"), _scalar(vehicle, "wheel_mass")
    radius, width = float(vehicle.wheel_radius), float(vehicle.wheel_width)
    body_inertia = tuple(_scalar(vehicle, f"body_inertia_{a}") for a in ("xx", "yy", "zz"))
    wheel_offsets = props.wheel_offsets[0]  # (4, 3), relative to the rover's centre of mass
    body_offset = -wheel_mass * wheel_offsets.sum(axis=0) / body_mass
    steering = np.broadcast_to(np.asarray(steering, dtype=np.float64), (len(WHEEL_NAMES),))

    box = p.createCollisionShape(
        p.GEOM_BOX,
        halfExtents=[0.5 * v for v in box_from_inertia(body_mass, body_inertia)],  # type: ignore[arg-type]
        physicsClientId=client,
    )
    # Bullet's cylinders lie along their local z; turn them so the axis is the link's y (the axle).
    wheel_shape = p.createCollisionShape(
        p.GEOM_CYLINDER,
        radius=radius,
        height=width,
        collisionFrameOrientation=p.getQuaternionFromEuler([np.pi / 2, 0.0, 0.0]),
        physicsClientId=client,
    )
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
    base_position = np.asarray(position, dtype=np.float64) + rot @ body_offset
    n = len(WHEEL_NAMES)
    body = p.createMultiBody(
        baseMass=body_mass,
        baseCollisionShapeIndex=box,
        basePosition=base_position.tolist(),
        baseOrientation=Rotation.from_matrix(rot).as_quat().tolist(),
        linkMasses=[wheel_mass] * n,
        linkCollisionShapeIndices=[wheel_shape] * n,
        linkVisualShapeIndices=[-1] * n,
        linkPositions=(wheel_offsets - body_offset).tolist(),
        linkOrientations=[p.getQuaternionFromEuler([0.0, 0.0, float(d)]) for d in steering],
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * n,
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
        linkParentIndices=[0] * n,
        linkJointTypes=[p.JOINT_REVOLUTE] * n,
        linkJointAxis=[[0.0, 1.0, 0.0]] * n,
        physicsClientId=client,
    )
    wheel_inertia = cylinder_inertia(wheel_mass, radius, width)
    for link, inertia in [(-1, body_inertia)] + [(k, wheel_inertia) for k in range(n)]:
        p.changeDynamics(
            body,
            link,
            localInertiaDiagonal=list(inertia),
            linearDamping=0.0,
            angularDamping=0.0,
            jointDamping=0.0,
            physicsClientId=client,
        )
        p.setCollisionFilterGroupMask(body, link, 0, 0, physicsClientId=client)
    return RoverBody(
        client=client,
        body=body,
        wheel_links=tuple(range(n)),
        body_offset=body_offset,
        axles=steered_axles(steering),
        total_mass=body_mass + n * wheel_mass,
    )


def set_wheel_speeds(p: ModuleType, rover: RoverBody, speeds: npt.ArrayLike, spin_up: bool = True) -> None:
    """Velocity-control every wheel joint to ``speeds`` [rad/s] (positive rolls forward).

    With ``spin_up`` the joints also start at that speed (an ideal controller from t = 0, like
    ``numpy-rover``'s), instead of accelerating from rest in the first step.
    """
    speeds = np.broadcast_to(np.asarray(speeds, dtype=np.float64), (len(rover.wheel_links),))
    rover.wheel_speed_command[:] = speeds
    if spin_up:
        for link, w in zip(rover.wheel_links, speeds, strict=True):
            p.resetJointState(rover.body, link, 0.0, float(w), physicsClientId=rover.client)
    p.setJointMotorControlArray(
        rover.body,
        list(rover.wheel_links),
        p.VELOCITY_CONTROL,
        targetVelocities=speeds.tolist(),
        forces=[MOTOR_TORQUE_LIMIT] * len(rover.wheel_links),
        physicsClientId=rover.client,
    )


def resteer(p: ModuleType, rover: RoverBody, vehicle: Vehicle, steering: npt.ArrayLike) -> RoverBody:
    """The rover with its wheels steered to ``steering`` [rad], in the same motion: a new multibody.

    The steering angles are part of the wheel links' frames (:func:`build_rover`), so a drive
    plan's new steering rebuilds the rover: the body keeps its pose and velocity, every wheel its
    joint angle, spin and speed command, and the wheels turn about their vertical axes through
    their centres at once, as ``numpy-rover``'s ideal steering turns them. The rover's mass, inertia
    and wheel positions do not change, so a run between two changes is the same multibody as a run
    with constant commands.
    """
    client = rover.client
    position, orientation = p.getBasePositionAndOrientation(rover.body, physicsClientId=client)
    velocity, angular = p.getBaseVelocity(rover.body, physicsClientId=client)
    joints = p.getJointStates(rover.body, list(rover.wheel_links), physicsClientId=client)
    targets = [rover.wheel_speed_command[k] for k in range(len(rover.wheel_links))]
    rotation = np.reshape(p.getMatrixFromQuaternion(orientation), (3, 3))
    p.removeBody(rover.body, physicsClientId=client)
    com = np.asarray(position) - rotation @ rover.body_offset
    new = build_rover(p, client, vehicle, steering, com, rotation)
    p.resetBasePositionAndOrientation(new.body, position, orientation, physicsClientId=client)
    p.resetBaseVelocity(new.body, velocity, angular, physicsClientId=client)
    for link, joint in zip(new.wheel_links, joints, strict=True):
        p.resetJointState(new.body, link, joint[0], joint[1], physicsClientId=client)
    set_wheel_speeds(p, new, targets, spin_up=False)
    return new


def change_wheel_speeds(p: ModuleType, rover: RoverBody, speeds: npt.ArrayLike) -> None:
    """A new speed command [rad/s], taken at once: each joint keeps its angle and turns at its new speed.

    ``numpy-rover``'s ideal speed controller, as :func:`set_wheel_speeds` with ``spin_up`` at t = 0.
    """
    speeds = np.broadcast_to(np.asarray(speeds, dtype=np.float64), (len(rover.wheel_links),))
    joints = p.getJointStates(rover.body, list(rover.wheel_links), physicsClientId=rover.client)
    for link, joint, w in zip(rover.wheel_links, joints, speeds, strict=True):
        p.resetJointState(rover.body, link, joint[0], float(w), physicsClientId=rover.client)
    set_wheel_speeds(p, rover, speeds, spin_up=False)
