"""The paper's wheel-soil model (Ishigami et al. 2007): eqs. (20)-(24) by Gauss-Legendre quadrature.

The normal stress has a kink at the angle of maximum stress ``theta_m``, so each side of it is
integrated separately with an ``nodes``-point Gauss-Legendre rule (``2*nodes`` evaluations per
wheel). Two engines compute the same numbers: ``"numpy"``, the readable reference built from
:mod:`uqmob_terramechanics.contact`, and ``"numba"`` (default), a fused compiled loop over wheel
states from :mod:`uqmob_terramechanics._kernel`.
"""

from __future__ import annotations

import functools
from typing import Literal

import numpy as np

from uqmob.errors import UserInputError, unknown_name_message
from uqmob_terramechanics import contact
from uqmob_terramechanics.protocol import Array, WheelForces, WheelState
from uqmob_terramechanics.soil import NUMERIC_FIELDS, Soil, check_pressure_sinkage
from uqmob_terramechanics.wheel import Wheel

Engine = Literal["numba", "numpy"]
ENGINES: tuple[str, ...] = ("numba", "numpy")


@functools.cache
def gauss_legendre(nodes: int) -> tuple[Array, Array]:
    """Symmetric Gauss-Legendre nodes and weights on [-1, 1] (cached: do not modify)."""
    from uqmob_terramechanics._kernel import symmetric_gauss_legendre

    return symmetric_gauss_legendre(nodes)


class IshigamiWheelModel:
    """Rigid wheel on deformable soil, eqs. (18)-(24) of the paper with JFR's missing pieces.

    Parameters
    ----------
    nodes : int
        Gauss-Legendre nodes on each side of ``theta_m`` (default 8).
    sinkage_ratio : float
        lam in the exit angle ``theta_r = -arccos(1 - lam h / r)`` (JFR: 0.9; Wong-Reece: 0).
    theta_m_a0, theta_m_a1 : float
        ``theta_m = (a0 + a1 s) theta_f`` (JFR: 0.40, 0.15).
    k_slip_dependent : bool
        Use JFR's slip-angle fit for the shear moduli instead of the soil's constant k_x, k_y.
    k_slip_coefficients : tuple of 4 floats
        ``(a_x, b_x, a_y, b_y)`` of that fit, ``k = a |beta| + b`` [m, beta in rad].
    gravity : float
        g [m/s^2] in the soil's weight density rho*g (Reece density term and bulldozing).
        Earth's 9.81 by default: the paper's experiments ran in a laboratory.
    bulldozing : bool
        Include the side-wall bulldozing resistance R_b of eq. (21).
    bulldozing_ramp : float
        0 (default) makes R_b act with ``sign(beta)`` as in JFR; a positive angle [rad] ramps it
        linearly to full strength at ``|beta| = ramp``, which a time-stepping rover may prefer.
    engine : {"numba", "numpy"}
        Compiled fused kernel (default) or the plain numpy reference.
    parallel_min_states : int
        Batches of at least this many wheel states run on numba's thread pool; smaller ones run in
        one thread, where waking the pool would cost more than it saves (see the benchmark).

    Examples
    --------
    >>> from uqmob_terramechanics.soil import get_soil
    >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
    >>> model = IshigamiWheelModel(engine="numpy")
    >>> f = model.forces(WheelState(0.001, [0.0, 0.4], 0.0), get_soil("lunar-simulant"), PAPER_WHEEL)
    >>> f.fz.round(1).tolist(), bool(f.fx[1] > 0 > f.fx[0])
    ([46.6, 43.0], True)
    """

    name = "ishigami-wheel"
    description = "Ishigami et al. (2007) terramechanics wheel model, eqs. (18)-(24) of the paper"

    def __init__(
        self,
        nodes: int = 8,
        sinkage_ratio: float = 0.9,
        theta_m_a0: float = 0.4,
        theta_m_a1: float = 0.15,
        k_slip_dependent: bool = False,
        k_slip_coefficients: tuple[float, float, float, float] = (0.043, 0.036, 0.020, 0.013),
        gravity: float = 9.81,
        bulldozing: bool = True,
        bulldozing_ramp: float = 0.0,
        engine: Engine = "numba",
        parallel_min_states: int = 20_000,
    ) -> None:
        if not (isinstance(nodes, int | np.integer) and 1 <= int(nodes) <= 200):
            raise UserInputError(f"ishigami-wheel option nodes = {nodes!r}: must be an integer in [1, 200]")
        if engine not in ENGINES:
            raise UserInputError(unknown_name_message("ishigami-wheel engine", str(engine), ENGINES))
        for option, value in (("sinkage_ratio", sinkage_ratio), ("gravity", gravity)):
            if not (np.isfinite(value) and value >= 0.0):
                raise UserInputError(
                    f"ishigami-wheel option {option} = {value!r}: must be a finite number >= 0"
                )
        if not (np.isfinite(bulldozing_ramp) and bulldozing_ramp >= 0.0):
            raise UserInputError(
                f"ishigami-wheel option bulldozing_ramp = {bulldozing_ramp!r}: must be >= 0 [rad]"
            )
        if not (isinstance(parallel_min_states, int | np.integer) and parallel_min_states >= 0):
            raise UserInputError(
                f"ishigami-wheel option parallel_min_states = {parallel_min_states!r}: must be an int >= 0"
            )
        if len(tuple(k_slip_coefficients)) != 4:
            raise UserInputError(
                "ishigami-wheel option k_slip_coefficients: must be 4 numbers (a_x, b_x, a_y, b_y)"
            )
        self.nodes = int(nodes)
        self.sinkage_ratio = float(sinkage_ratio)
        self.theta_m_a0 = float(theta_m_a0)
        self.theta_m_a1 = float(theta_m_a1)
        self.k_slip_dependent = bool(k_slip_dependent)
        self.k_slip_coefficients = tuple(float(v) for v in k_slip_coefficients)
        self.gravity = float(gravity)
        self.bulldozing = bool(bulldozing)
        self.bulldozing_ramp = float(bulldozing_ramp)
        self.engine = engine
        self.parallel_min_states = int(parallel_min_states)

    def __repr__(self) -> str:
        options = ", ".join(f"{k}={v!r}" for k, v in vars(self).items())
        return f"{type(self).__name__}({options})"

    def forces(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        """Forces and resistive torque on each wheel state (see :mod:`uqmob_terramechanics.protocol`).

        Parameters
        ----------
        state : WheelState
            Sinkage, slip ratio and slip angle, any broadcastable shapes.
        soil : Soil
            Soil parameters; numeric fields broadcast with the state.
        wheel : Wheel
            Radius and width.
        """
        check_pressure_sinkage(soil.pressure_sinkage)
        if self.engine == "numba":
            return self._forces_numba(state, soil, wheel)
        return self._forces_numpy(state, soil, wheel)

    # -- the readable reference -------------------------------------------------------------------
    def _forces_numpy(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        r, b = wheel.radius, wheel.width
        shape = _common_shape(state, soil)
        h, s, beta = (np.broadcast_to(a, shape) for a in (state.sinkage, state.slip_ratio, state.slip_angle))
        beta = np.clip(beta, -contact.MAX_ABS_SLIP_ANGLE, contact.MAX_ABS_SLIP_ANGLE)
        theta_f, theta_r, theta_m = contact.contact_angles(
            h, s, r, self.sinkage_ratio, self.theta_m_a0, self.theta_m_a1
        )
        theta, weight = self._nodes_and_weights(theta_f, theta_r, theta_m)

        def node(a: object) -> Array:  # a per-wheel value against the trailing node axis
            return np.asarray(a, dtype=np.float64)[..., None]

        tf, tr, tm, sn, bn = node(theta_f), node(theta_r), node(theta_m), node(s), node(beta)
        modulus = contact.pressure_modulus(soil, b, self.gravity)
        sigma = contact.normal_stress(theta, tf, tr, tm, r, node(modulus), node(soil.sinkage_exponent))
        phi = np.deg2rad(np.asarray(soil.friction_angle, dtype=np.float64))
        tan_phi, cohesion = node(np.tan(phi)), node(soil.cohesion)
        kx, ky = contact.shear_moduli(soil, beta, self.k_slip_dependent, self.k_slip_coefficients)  # type: ignore[arg-type]
        tau_x = contact.shear_stress(
            contact.shear_displacement_x(theta, tf, sn, r), node(kx), cohesion, tan_phi, sigma
        )
        tau_y = contact.shear_stress(
            contact.shear_displacement_y(theta, tf, sn, bn, r), node(ky), cohesion, tan_phi, sigma
        )
        cos_t, sin_t = np.cos(theta), np.sin(theta)

        fx = r * b * np.sum(weight * (tau_x * cos_t - sigma * sin_t), axis=-1)
        fz = r * b * np.sum(weight * (tau_x * sin_t + sigma * cos_t), axis=-1)
        torque = r * r * b * np.sum(weight * tau_x, axis=-1)
        fy = r * b * np.sum(weight * tau_y, axis=-1)
        if self.bulldozing:
            depth = contact.rim_depth(theta, tf, r)
            d1, d2 = contact.bulldozing_coefficients(phi)
            weight_density = np.asarray(soil.density, dtype=np.float64) * self.gravity
            r_b = contact.bulldozing_resistance(depth, cohesion, node(weight_density), node(d1), node(d2))
            direction = contact.slip_direction(beta, self.bulldozing_ramp)
            fy = fy + direction * np.sum(weight * r_b * (r - depth * cos_t), axis=-1)
        # The stresses are what the soil suffers; the wheel gets the opposite lateral reaction.
        return WheelForces(fx=fx, fy=0.0 - fy, fz=fz, torque=torque)

    def _nodes_and_weights(self, theta_f: Array, theta_r: Array, theta_m: Array) -> tuple[Array, Array]:
        """Quadrature angles and weights, shape ``(..., 2*nodes)``: front interval, then rear."""
        x, w = gauss_legendre(self.nodes)
        half_f = (0.5 * (theta_f - theta_m))[..., None]
        half_r = (0.5 * (theta_m - theta_r))[..., None]
        theta = np.concatenate(
            [theta_m[..., None] + half_f * (1.0 + x), theta_r[..., None] + half_r * (1.0 + x)], -1
        )
        weight = np.concatenate([half_f * w, half_r * w], axis=-1)
        return theta, weight

    # -- the compiled fast path -------------------------------------------------------------------
    def _forces_numba(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        from uqmob_terramechanics import _kernel

        inputs = (
            state.sinkage,
            state.slip_ratio,
            state.slip_angle,
            *(getattr(soil, f) for f in NUMERIC_FIELDS),
        )
        shape = _common_shape(state, soil)
        size = int(np.prod(shape, dtype=np.int64))
        # One packed (rows, states) array: broadcasting assignment, no per-field temporaries.
        packed = np.empty((len(inputs), *shape))
        for row, value in enumerate(inputs):
            packed[row] = value
        out = np.empty((4, size))
        x, w = gauss_legendre(self.nodes)
        kernel = _kernel.forces_parallel if size >= self.parallel_min_states else _kernel.forces_serial
        kernel(packed.reshape(len(inputs), size), self._params(wheel, soil), x, w, out)
        return WheelForces(*(out[i].reshape(shape) for i in range(4)))

    def _params(self, wheel: Wheel, soil: Soil) -> Array:
        """The constants vector of :data:`uqmob_terramechanics._kernel.PARAMS`."""
        a_x, b_x, a_y, b_y = self.k_slip_coefficients
        return np.array(
            [
                wheel.radius,
                wheel.width,
                self.gravity,
                self.sinkage_ratio,
                self.theta_m_a0,
                self.theta_m_a1,
                float(soil.pressure_sinkage == "bekker"),
                float(self.k_slip_dependent),
                a_x,
                b_x,
                a_y,
                b_y,
                float(self.bulldozing),
                self.bulldozing_ramp,
                contact.MAX_ABS_SLIP_ANGLE,
            ]
        )


def _common_shape(state: WheelState, soil: Soil) -> tuple[int, ...]:
    try:
        return np.broadcast(
            state.sinkage, state.slip_ratio, state.slip_angle, *(getattr(soil, f) for f in NUMERIC_FIELDS)
        ).shape
    except ValueError as exc:
        shapes = {f: np.shape(getattr(soil, f)) for f in NUMERIC_FIELDS if np.shape(getattr(soil, f))}
        raise UserInputError(
            f"wheel state shape {state.shape} does not broadcast with the soil field shapes {shapes}"
        ) from exc
