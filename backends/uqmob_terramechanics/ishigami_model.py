"""The paper's wheel-soil model (Ishigami et al. 2007): eqs. (20)-(24) by Gauss-Legendre quadrature.

The normal stress has a kink at the angle of maximum stress ``theta_m``, so each side of it is
integrated separately with an ``nodes``-point Gauss-Legendre rule (``2*nodes`` evaluations per
wheel). The stress vanishes like ``(theta_f - theta)^n`` at the entry angle and like
``(theta - theta_r)^n`` at the exit angle, which for a non-integer exponent n slows plain
Gauss-Legendre to an algebraic rate (0.8 % error at n = 0.3 with 8 nodes). Each interval is
therefore graded toward its zero-stress end, ``theta = theta_f - (theta_f - theta_m) u^2`` in front
and ``theta = theta_r + (theta_m - theta_r) u^2`` behind, with Gauss-Legendre in u
(:func:`graded_gauss_legendre`).

Two engines compute the same numbers: ``"numpy"``, the readable reference built from
:mod:`uqmob_terramechanics.contact`, and ``"numba"`` (default), a fused compiled loop over wheel
states from :mod:`uqmob_terramechanics._kernel`.
"""

from __future__ import annotations

import functools
import math
import numbers
from typing import Literal

import numpy as np

from uqmob.contract import is_real_number
from uqmob.errors import UserInputError, unknown_name_message
from uqmob_terramechanics import contact
from uqmob_terramechanics.protocol import Array, ForceDerivatives, WheelForces, WheelState
from uqmob_terramechanics.soil import NUMERIC_FIELDS, Soil, check_pressure_sinkage
from uqmob_terramechanics.wheel import Wheel

Engine = Literal["numba", "numpy"]
ENGINES: tuple[str, ...] = ("numba", "numpy")


@functools.cache
def gauss_legendre(nodes: int) -> tuple[Array, Array]:
    """Symmetric Gauss-Legendre nodes and weights on [-1, 1] (cached: do not modify)."""
    from uqmob_terramechanics._kernel import symmetric_gauss_legendre

    return symmetric_gauss_legendre(nodes)


@functools.cache
def graded_gauss_legendre(nodes: int) -> tuple[Array, Array]:
    """Nodes ``t_i`` and weights of the graded rule for ``int_0^1 f(t) dt`` (cached: do not modify).

    Gauss-Legendre in u after ``t = u^2``: ``t_i = u_i^2``, weights ``2 u_i w_i`` (``u_i, w_i`` on
    [0, 1]). The model measures t from each interval's zero-stress end.

    Examples
    --------
    >>> t, w = graded_gauss_legendre(8)
    >>> x, v = gauss_legendre(8)  # the plain rule, mapped to [0, 1], for comparison
    >>> exact = 1 / 1.3  # int_0^1 t^0.3 dt
    >>> plain, graded = float(0.5 * v @ (0.5 * (1 + x)) ** 0.3), float(w @ t**0.3)
    >>> f"{abs(plain - exact) / exact:.0e} {abs(graded - exact) / exact:.0e}", round(float(w.sum()), 14)
    ('5e-04 3e-06', 1.0)
    """
    from uqmob_terramechanics._kernel import graded_gauss_legendre as rule

    t, w = rule(nodes)
    t.flags.writeable = False
    w.flags.writeable = False
    return t, w


class IshigamiWheelModel:
    """Rigid wheel on deformable soil, eqs. (18)-(24) of the paper with JFR's missing pieces.

    Parameters
    ----------
    nodes : int
        Graded Gauss-Legendre nodes on each side of ``theta_m`` (default 8), an integer in [1, 200].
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
        parallel_min_states: int = 64,
    ) -> None:
        if engine not in ENGINES:
            raise UserInputError(unknown_name_message("ishigami-wheel engine", str(engine), ENGINES))
        self.nodes = _integer_option("nodes", nodes, 1, 200)
        self.sinkage_ratio = _number_option("sinkage_ratio", sinkage_ratio, 0.0, 1.0)
        self.theta_m_a0 = _number_option("theta_m_a0", theta_m_a0)
        self.theta_m_a1 = _number_option("theta_m_a1", theta_m_a1)
        self.k_slip_dependent = bool(k_slip_dependent)
        self.k_slip_coefficients = _k_slip_coefficients(k_slip_coefficients)
        self.gravity = _number_option("gravity", gravity, 0.0)
        self.bulldozing = bool(bulldozing)
        self.bulldozing_ramp = _number_option("bulldozing_ramp", bulldozing_ramp, 0.0)
        self.engine = engine
        self.parallel_min_states = _integer_option("parallel_min_states", parallel_min_states, 0)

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

    def force_derivatives(self, soil: Soil, wheel: Wheel, shape: tuple[int, int]) -> ForceDerivatives | None:
        """Forces and their exact derivatives in (sinkage, slip ratio, slip angle), for a simulator.

        Returns an evaluator ``f(sinkage, slip_ratio, slip_angle, forces_out, derivatives_out)`` for
        states of ``shape`` = (samples, wheels) (see :data:`~uqmob_terramechanics.protocol.ForceDerivatives`),
        set up once for ``soil`` (scalars or per-sample fields of shape (samples, 1)), or None if a
        subclass changed the forces (:mod:`uqmob_terramechanics.ishigami_derivatives`).

        Examples
        --------
        >>> from uqmob_terramechanics.soil import get_soil
        >>> from uqmob_terramechanics.wheel import PAPER_WHEEL
        >>> evaluate = IshigamiWheelModel().force_derivatives(get_soil("toyoura-sand"), PAPER_WHEEL, (1, 2))
        >>> forces, d = np.empty((1, 2, 4)), np.empty((1, 2, 4, 3))
        >>> evaluate(np.full((1, 2), 0.01), np.array([[0.2, 0.5]]), np.zeros((1, 2)), forces, d)
        >>> bool((d[0, :, 0, 1] > 0).all())  # more slip, more drawbar pull
        True
        """
        from uqmob_terramechanics.ishigami_derivatives import prepare_force_derivatives

        check_pressure_sinkage(soil.pressure_sinkage)
        return prepare_force_derivatives(self, soil, wheel, shape)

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
        """Quadrature angles and weights, shape ``(..., 2*nodes)``: front interval, then rear.

        Each interval is graded toward its zero-stress end (theta_f in front, theta_r behind).
        """
        t, w = graded_gauss_legendre(self.nodes)
        span_f = (theta_f - theta_m)[..., None]
        span_r = (theta_m - theta_r)[..., None]
        theta = np.concatenate([theta_f[..., None] - span_f * t, theta_r[..., None] + span_r * t], -1)
        weight = np.concatenate([span_f * w, span_r * w], axis=-1)
        return theta, weight

    # -- the compiled fast path -------------------------------------------------------------------
    def _forces_numba(self, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
        from uqmob_terramechanics import _kernel

        soil_values = [getattr(soil, f) for f in NUMERIC_FIELDS]
        uniform_soil = all(isinstance(v, float | int) for v in soil_values)
        if uniform_soil:  # one soil for every state (a single run): the state alone sets the shape
            shape = _state_shape(state)
        else:
            shape = _common_shape(state, soil)
        size = math.prod(shape)
        # One packed (rows, states) array: broadcasting assignment, no per-field temporaries.
        packed = np.empty((3 + len(NUMERIC_FIELDS), *shape))
        packed[0] = state.sinkage
        packed[1] = state.slip_ratio
        packed[2] = state.slip_angle
        if uniform_soil:  # a few microseconds per call instead of one assignment per field
            packed[3:] = np.array(soil_values, dtype=np.float64).reshape(-1, *(1,) * len(shape))
        else:
            for row, value in enumerate(soil_values, start=3):
                packed[row] = value
        out = np.empty((4, size))
        x, w = graded_gauss_legendre(self.nodes)
        kernel = _kernel.forces_parallel if size >= self.parallel_min_states else _kernel.forces_serial
        kernel(packed.reshape(len(packed), size), self._params(wheel, soil), x, w, out)
        return WheelForces(
            out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape), out[3].reshape(shape)
        )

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


def _number_option(option: str, value: object, low: float = -math.inf, high: float = math.inf) -> float:
    """``value`` as a float if it is a real number (not a bool) in ``[low, high]``, finite."""
    if is_real_number(value):
        number = float(value)
        if math.isfinite(number) and low <= number <= high:
            return number
    if math.isinf(low) and math.isinf(high):
        allowed = "a finite number"
    elif math.isinf(high):
        allowed = f"a finite number >= {low:g}"
    else:
        allowed = f"a finite number in [{low:g}, {high:g}]"
    raise UserInputError(f"ishigami-wheel option {option} = {value!r}: must be {allowed}")


def _integer_option(option: str, value: object, low: int, high: float = math.inf) -> int:
    """``value`` as an int if it is an integer (not a bool) in ``[low, high]``."""
    if (
        isinstance(value, numbers.Integral)
        and not isinstance(value, bool | np.bool_)
        and low <= int(value) <= high
    ):
        return int(value)
    allowed = f"in [{low}, {high:g}]" if math.isfinite(high) else f">= {low}"
    raise UserInputError(f"ishigami-wheel option {option} = {value!r}: must be an integer {allowed}")


def _k_slip_coefficients(values: object) -> tuple[float, float, float, float]:
    """Four finite numbers ``(a_x, b_x, a_y, b_y)`` with ``a |beta| + b > 0`` for every |beta| <= 90 deg."""
    try:
        a_x, b_x, a_y, b_y = (_number_option("k_slip_coefficients", v) for v in values)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as exc:
        raise UserInputError(
            f"ishigami-wheel option k_slip_coefficients = {values!r}: "
            "must be 4 finite numbers (a_x, b_x, a_y, b_y)"
        ) from exc
    for axis, a, b in (("x", a_x, b_x), ("y", a_y, b_y)):
        # k is linear in |beta|: positive at both ends of [0, pi/2] means positive everywhere.
        worst = min(b, a * contact.MAX_ABS_SLIP_ANGLE + b)
        if not worst > 0.0:
            raise UserInputError(
                f"ishigami-wheel option k_slip_coefficients = {values!r}: "
                f"k_{axis} = a_{axis} |beta| + b_{axis} must be > 0 [m] for |beta| in [0, 90 deg], "
                f"got {worst:g} m"
            )
    return a_x, b_x, a_y, b_y


def _state_shape(state: WheelState) -> tuple[int, ...]:
    """The broadcast shape of the state's three fields (the usual case: all three alike)."""
    shapes = {np.shape(state.sinkage), np.shape(state.slip_ratio), np.shape(state.slip_angle)}
    if len(shapes) == 1:
        return shapes.pop()
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError as exc:
        raise UserInputError(f"wheel state fields of shapes {sorted(shapes)} do not broadcast") from exc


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
