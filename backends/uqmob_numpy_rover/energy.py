"""The energy audit of a run: the rover may gain mechanical energy only from its wheel motors.

The wheel-soil contact can only take energy from a rover (shearing and compacting soil
dissipates), apart from the soil's vertical spring, which stores what it gives back. So over any
stretch of a run

    E(t) - E(0) + S(t) - S(0) <= W(t)

with ``E`` the rover's kinetic plus gravitational potential energy, ``S`` the energy stored in the
soil's vertical spring (:class:`SoilSpring`: ``sum_k integral_0^h_k fz(h) dh`` over the wheels,
``fz(h)`` the terrain model's normal force at sinkage ``h`` and no slip) and ``W`` the work of
the wheel motors (``integral sum_k torque_k w_k dt``, the soil's resistive torque on each wheel
times the wheel's joint speed: an ideal speed controller applies exactly that torque). The
vertical damper only dissipates; so does a normal force that grows with slip, as far as the
rover's vertical motion is concerned, to first order (the difference is a fraction of the
tolerance on the paper's soils).

:class:`EnergyAudit` accumulates ``W`` over the steps of a run (trapezoidal rule on the torques at
the states the integrator visits) and takes ``E + S`` at the output times, both state functions,
so that a wheel landing in one long step between two states is no error of the audit. A gain
beyond :func:`energy_tolerance` is not physics: a step too long for the wheel forces (the
linearly implicit step of a force that saturates can overshoot, and a rover then drives faster
than its wheels turn), or a terrain model that does work on the wheel. Such a run gets the status
``unphysical: energy gained ...`` (a failure) instead of ``ok``.

The energy the motors put in is also an output (``energy``, J, cumulative from t = 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]

#: A run may gain this fraction of the kinetic energy it has at its wheels' rim speed ...
RIM_ENERGY_FRACTION = 0.25
#: ... plus this fraction of the motors' net work ...
WORK_FRACTION = 1e-3
#: ... and never less than this [J] (a rover with locked wheels has no rim speed).
ENERGY_FLOOR_J = 1e-6
#: The start of every failure status the audit writes.
UNPHYSICAL = "unphysical: energy gained"


def mechanical_energy(
    mass: Array, inertia_body: Array, gravity: float, position: Array, rotation: Array, velocity: Array,
    omega: Array,
) -> Array:  # fmt: skip
    """Kinetic plus gravitational potential energy [J] of rigid rovers, shape (n,).

    ``mass`` (n,), ``inertia_body`` (n, 3, 3) about the centre of mass in the body frame,
    ``position`` and ``velocity`` of the centre of mass (n, 3), ``rotation`` body to world
    (n, 3, 3), ``omega`` the angular velocity in the world frame (n, 3). The wheels' spin about
    their axles at the commanded joint speed adds a constant, left out.

    Examples
    --------
    A 2 kg body 1 m up moving at 3 m/s, not turning: 9 J + 2 * 9.81 J.

    >>> e = mechanical_energy(np.array([2.0]), np.eye(3)[None], 9.81, np.array([[0.0, 0.0, 1.0]]),
    ...                       np.eye(3)[None], np.array([[3.0, 0.0, 0.0]]), np.zeros((1, 3)))
    >>> round(float(e[0]), 6)
    28.62
    """
    w_body = np.einsum("nji,nj->ni", rotation, omega)  # R^T w
    rotational = 0.5 * np.einsum("ni,nij,nj->n", w_body, inertia_body, w_body)
    translational = 0.5 * mass * np.sum(velocity * velocity, axis=1)
    return np.asarray(translational + rotational + mass * gravity * position[:, 2])


def energy_tolerance(mass: Array, rim_speed: float, work: Array) -> Array:
    """The gain [J] a run may show before it is flagged.

    A quarter of the kinetic energy ``m v^2 / 2`` of the rover at its fastest wheel's rim speed
    ``v``, plus a thousandth of the motors' net work ``work``, at least a micro-joule. A rover that
    drives faster than its wheels turn has gained more than that; on the paper's soils a run at a
    converged step never gains anything (its energy less the motors' work is largest at t = 0).
    Oscillating forces make the motor power swing without net work, so the net work, not the
    integral of its magnitude, sets the relative part.

    Examples
    --------
    The paper's 13.4 kg rover at 0.3 rad/s on wheels of 55 mm: 0.46 mJ, plus 5 mJ for 5 J of work.

    >>> energy_tolerance(np.array([13.4, 13.4]), 0.3 * 0.055, np.array([0.0, 5.0])).round(5).tolist()
    [0.00046, 0.00546]
    """
    rim_energy = 0.5 * np.asarray(mass, dtype=np.float64) * rim_speed**2
    return np.asarray(
        np.maximum(ENERGY_FLOOR_J, RIM_ENERGY_FRACTION * rim_energy) + WORK_FRACTION * np.abs(work)
    )


class SoilSpring:
    """The energy stored in the soil's normal force under each wheel, ``integral_0^h fz dh`` [J].

    Tabulated once per run on a grid of sinkages from 0 to the wheel radius (closer near 0,
    where wheels sit) at no slip; between grid points ``fz`` is linear, so the integral is exact
    for that interpolant.

    Parameters
    ----------
    normal_force : callable
        ``normal_force(h)``: the terrain model's ``fz`` [N] at sinkages ``h`` of shape (n, m) [m], no slip.
    n : int
        Number of runs (their soils may differ).
    radius : float
        Wheel radius [m].
    points : int
        Grid points.

    Examples
    --------
    A linear spring of 1000 N/m stores 0.5 k h^2:

    >>> spring = SoilSpring(lambda h: 1000.0 * h, 1, 0.05)
    >>> round(float(spring.energy(np.full((1, 4), 0.01))[0]), 9)  # four wheels, 0.05 J each
    0.2
    """

    def __init__(
        self, normal_force: Callable[[Array], Array], n: int, radius: float, points: int = 160
    ) -> None:
        self.grid = radius * np.linspace(0.0, 1.0, points) ** 2
        fz = np.asarray(normal_force(np.broadcast_to(self.grid, (n, points)).copy()), dtype=np.float64)
        self.fz = np.maximum(fz, 0.0)  # (n, points): the total normal force never pulls
        steps = np.diff(self.grid)
        self._widths = steps
        self._fz_flat = self.fz.ravel()
        self._row_start = (np.arange(n) * points)[:, None]
        self.stored = np.concatenate(
            [np.zeros((n, 1)), np.cumsum(0.5 * (self.fz[:, 1:] + self.fz[:, :-1]) * steps, axis=1)], axis=1
        )

    def _locate(self, sinkage: Array) -> tuple[Array, Array, Array, Array, npt.NDArray[np.intp]]:
        # The grid is r (j / (m - 1))^2, so the interval of h is found by arithmetic, not a search:
        # this runs at every integration step.
        top = self.grid[-1]
        h = np.fmin(np.fmax(sinkage, 0.0), top)  # fmax takes NaN (a failed run) to 0
        j = np.minimum((np.sqrt(h / top) * (self.grid.size - 1)).astype(np.intp), self.grid.size - 2)
        flat = j + self._row_start[: j.shape[0]]
        fz = self._fz_flat
        return h - self.grid[j], self._widths[j], fz[flat], fz[flat + 1], flat

    def energy(self, sinkage: Array) -> Array:
        """The stored energy summed over the wheels, (n,), from their sinkages (n, k) [m]."""
        d, width, f0, f1, j = self._locate(sinkage)
        stored = self.stored.ravel()[j] + f0 * d + 0.5 * (f1 - f0) / width * d * d
        return np.asarray(np.sum(np.where(np.isfinite(sinkage), stored, np.nan), axis=1))

    def normal_force(self, sinkage: Array) -> Array:
        """The tabulated no-slip normal force [N] at sinkages (n, k) [m] (linear between grid points)."""
        d, width, f0, f1, _ = self._locate(sinkage)
        return np.asarray(f0 + (f1 - f0) * d / width)


class EnergyAudit:
    """Accumulates the motors' work and the largest energy gain of ``n`` runs.

    Call :meth:`step` with the wheel loads of every integration step (the first one included, in
    order) and :meth:`record` at every output time, then :meth:`flag` once at the end.

    The soil's stored energy is the state function :meth:`SoilSpring.energy` (the no-slip normal
    force's integral, exact whatever the step) plus the path integral (trapezoidal, over the
    steps) of the difference between the model's normal force at the wheel's slip and the no-slip
    one: a normal force that changes with slip is not a spring of the sinkage alone (a wheel
    sliding at ``s = -1`` sinks deeper under the same load), and leaving the difference out read
    as a gain.

    Parameters
    ----------
    n : int
        Number of runs (samples).
    n_out : int
        Number of output times.
    wheel_speed : ndarray, shape (4,) or (n, 4)
        The joint speeds [rad/s].
    mass : ndarray, shape (n,)
        The rovers' masses [kg] (for :func:`energy_tolerance`).
    radius : float
        Wheel radius [m].
    spring : SoilSpring, optional
        The soil's no-slip spring (default: no stored energy but what :meth:`step` integrates).

    Examples
    --------
    A rover whose energy rises by 1 J while the motors put in nothing is flagged:

    >>> audit = EnergyAudit(1, 2, np.zeros(4), np.array([13.4]), 0.055)
    >>> alive, still = np.array([True]), np.zeros((1, 4))
    >>> audit.step(0.1, still, still, still, alive)
    >>> audit.record(0, np.array([5.0]), still, alive)
    >>> audit.step(0.1, still, still, still, alive)
    >>> audit.record(1, np.array([6.0]), still, alive)
    >>> status = ["ok"]
    >>> audit.flag(status, alive)
    >>> print(status[0])  # doctest: +NORMALIZE_WHITESPACE
    unphysical: energy gained 1 J beyond the 0 J the wheel motors put in (allowed: 1e-06 J):
    a step too long for the wheel forces, or a terrain model that does work
    """

    def __init__(
        self,
        n: int,
        n_out: int,
        wheel_speed: Array,
        mass: Array,
        radius: float,
        spring: SoilSpring | None = None,
    ) -> None:
        self.spring = spring
        self.wheel_speed = np.broadcast_to(np.asarray(wheel_speed, dtype=np.float64), (n, 4))
        self.mass = np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,))
        self.rim_speed = float(radius * np.abs(self.wheel_speed).max(initial=0.0))
        self.work = np.zeros(n)  # motors [J]
        self.extra = np.zeros(n)  # the normal force's work beyond the no-slip spring's [J]
        self.gain = np.full(n, -np.inf)  # the largest E(t) + S(t) - E(0) - S(0) - W(t) [J]
        self.energy = np.full((n, n_out), np.nan)  # the motors' work at the output times [J]
        self._start: Array | None = None
        self._speeds = np.array(self.wheel_speed, dtype=np.float64, order="C")
        self._radius = float(radius)
        # The no-slip spring's table (a zero force when there is none), for the compiled step.
        self._grid = spring.grid if spring is not None else np.array([0.0, 1.0])
        self._table = np.ascontiguousarray(spring.fz if spring is not None else np.zeros((n, 2)))
        self._last_power = np.zeros(n)
        self._last_beyond = np.zeros((n, 4))
        self._last_sinkage = np.zeros((n, 4))
        self._started = False

    def set_wheel_speed(self, wheel_speed: Array) -> None:
        """The joint speeds [rad/s] (n, 4) from now on (a drive plan's new commands).

        The motors' power at each step is its torque times its own step's speeds, so the
        trapezoidal work stays right across a change; the tolerance takes the fastest rim speed
        commanded so far.
        """
        np.copyto(self._speeds, np.broadcast_to(wheel_speed, self._speeds.shape))
        self.wheel_speed = self._speeds
        self.rim_speed = max(self.rim_speed, float(self._radius * np.abs(self._speeds).max(initial=0.0)))

    def step(self, dt: float, torque: Array, fz: Array, sinkage: Array, alive: Mask) -> None:
        """Add the stretch since the previous call, from the wheels' torques, the model's normal
        forces (no damper) and the sinkages at this step, each (n, 4).

        Called at every integration step: compiled (:func:`_audit_step`), a few microseconds.
        """
        _audit_step(
            dt, np.ascontiguousarray(torque, dtype=np.float64), np.ascontiguousarray(fz, dtype=np.float64),
            np.ascontiguousarray(sinkage, dtype=np.float64), np.ascontiguousarray(alive), self._speeds,
            self._grid, self._table, self._last_power, self._last_beyond, self._last_sinkage, self.work,
            self.extra, self._started,
        )  # fmt: skip
        self._started = True

    def record(self, k: int, mechanical: Array, sinkage: Array, alive: Mask) -> None:
        """Output time ``k``: the runs' mechanical energy (n,) and wheel sinkages (n, 4) now."""
        energy = mechanical + self.extra
        if self.spring is not None:
            energy = energy + self.spring.energy(sinkage)
        if self._start is None:
            self._start = np.array(energy, dtype=np.float64)
        a = alive
        self.energy[a, k] = self.work[a]
        gain = energy - self._start - self.work
        self.gain[a] = np.maximum(self.gain[a], gain[a])

    def flag(self, status: list[str], judged: Mask) -> None:
        """Mark the ``judged`` runs (those that did not fail otherwise) that gained energy."""
        allowed = energy_tolerance(self.mass, self.rim_speed, self.work)
        for i in np.flatnonzero(judged & (self.gain > allowed)):
            status[i] = (
                f"{UNPHYSICAL} {self.gain[i]:.3g} J beyond the {self.work[i]:.3g} J the wheel motors "
                f"put in (allowed: {allowed[i]:.2g} J): a step too long for the wheel forces, or a "
                "terrain model that does work"
            )


@numba.njit(cache=True)
def _audit_step(  # type: ignore[no-untyped-def]
    dt,
    torque,
    fz,
    sinkage,
    alive,
    speeds,
    grid,
    table,
    last_power,
    last_beyond,
    last_sinkage,
    work,
    extra,
    started,
):
    """:meth:`EnergyAudit.step` for every run, in place: the motors' power (trapezoidal) and the
    slip part of the normal force (its excess over the tabulated no-slip spring) over the sinkage."""
    m = grid.shape[0]
    top = grid[m - 1]
    for i in range(torque.shape[0]):
        power = 0.0
        acc = 0.0
        for k in range(torque.shape[1]):
            power += torque[i, k] * speeds[i, k]
            h = sinkage[i, k]
            inside = min(max(h, 0.0), top) if h == h else 0.0
            j = min(int(math.sqrt(inside / top) * (m - 1)), m - 2)
            spring = table[i, j] + (table[i, j + 1] - table[i, j]) * (inside - grid[j]) / (
                grid[j + 1] - grid[j]
            )
            beyond = fz[i, k] - spring
            if started:
                d = (last_beyond[i, k] + beyond) * (h - last_sinkage[i, k])
                if d == d:  # a NaN sinkage (a failed run) adds nothing
                    acc += d
            last_beyond[i, k] = beyond
            last_sinkage[i, k] = h
        if started and alive[i]:
            work[i] += 0.5 * dt * (last_power[i] + power)
            extra[i] += 0.5 * acc
        last_power[i] = power
