"""Conformance checks every terrain model must pass; third parties run them on their own models.

Each check is a small named function; :func:`check_terrain_model` runs them all on every preset
soil (or the soils given) and raises :class:`uqmob.errors.ConformanceError` listing every check
that fails, on which soil and why; when all pass it returns a :class:`ConformanceReport` saying
what was checked. The project's tests run them over every model registered under
``uqmob.terrain_models``.

Among them, :func:`check_no_net_work`: the soil may only take energy from a wheel, apart from its
vertical spring (see its docstring and docs/terramechanics.md).

Examples
--------
>>> from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
>>> check_terrain_model(BekkerWongWheelModel())
ConformanceReport(model='BekkerWongWheelModel', checks=11, soils=('lunar-simulant', 'toyoura-sand'))
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from uqmob.errors import ConformanceError
from uqmob_terramechanics.protocol import DifferentiableTerrainModel, TerrainModel, WheelForces, WheelState
from uqmob_terramechanics.soil import SOIL_PRESETS, Soil, get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL, Wheel

Check = Callable[[TerrainModel, Soil, Wheel], None]
OUTPUTS = ("fx", "fy", "fz", "torque")


def _grid() -> WheelState:
    h = np.array([0.0, 1e-6, 1e-3, 8e-3, 0.03])[:, None, None]
    s = np.array([-1.0, -0.3, 0.0, 0.5, 1.0])[None, :, None]
    beta = np.deg2rad([-90.0, -20.0, 0.0, 20.0, 90.0])[None, None, :]
    return WheelState(h, s, beta)


def _forces(model: TerrainModel, state: WheelState, soil: Soil, wheel: Wheel) -> WheelForces:
    result = model.forces(state, soil, wheel)
    if not isinstance(result, WheelForces):
        raise ConformanceError(f"forces returned {type(result).__name__}, not WheelForces")
    return result


def check_is_terrain_model(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """The object has the protocol's ``forces`` method."""
    if not isinstance(model, TerrainModel):
        raise ConformanceError(f"{type(model).__name__} has no forces(state, soil, wheel) method")


def check_shapes_broadcast(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """State (3, 4) against soil fields of shape (3, 1) gives four arrays of shape (3, 4)."""
    per_sample = soil.replace(cohesion=np.full((3, 1), float(np.mean(soil.cohesion))))
    state = WheelState(np.full((3, 4), 2e-3), np.zeros((1, 4)), 0.1)
    f = _forces(model, state, per_sample, wheel)
    for name in OUTPUTS:
        if np.shape(getattr(f, name)) != (3, 4):
            raise ConformanceError(f"{name} has shape {np.shape(getattr(f, name))}, expected (3, 4)")


def check_finite_everywhere(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """Finite outputs over sinkage 0..30 mm, slip -1..1, slip angle -90..90 deg."""
    f = _forces(model, _grid(), soil, wheel)
    if not np.all(np.isfinite(f.as_array())):
        raise ConformanceError("non-finite force or torque on the limit grid")


def check_no_contact_no_force(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """Zero or negative sinkage gives exactly zero forces and torque."""
    f = _forces(model, WheelState(np.array([0.0, -1e-3]), 0.4, -0.3), soil, wheel)
    if not np.all(f.as_array() == 0.0):
        raise ConformanceError("non-zero force at zero or negative sinkage")


def check_normal_force_supports(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """Positive sinkage gives a positive normal force that grows with sinkage."""
    fz = _forces(model, WheelState(np.linspace(1e-4, 1e-2, 12), 0.2, 0.0), soil, wheel).fz
    if not (np.all(fz > 0.0) and np.all(np.diff(fz) > 0.0)):
        raise ConformanceError("normal force is not positive and increasing in sinkage")


def check_side_force_resists_slip(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """F_y is odd in the slip angle and opposes the lateral slip (beta < 0 gives F_y > 0)."""
    beta = np.deg2rad(np.array([2.0, 10.0, 25.0]))
    left = _forces(model, WheelState(3e-3, 0.3, beta), soil, wheel).fy
    right = _forces(model, WheelState(3e-3, 0.3, -beta), soil, wheel).fy
    if not np.allclose(left, -right, rtol=1e-10, atol=1e-12):
        raise ConformanceError("side force is not odd in the slip angle")
    if not (np.all(right > 0.0) and np.all(left < 0.0)):
        raise ConformanceError("side force does not oppose the lateral slip")


def check_batch_equals_one_by_one(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """Each element of a batch equals the same state evaluated alone."""
    rng = np.random.default_rng(0)
    state = WheelState(rng.uniform(0, 0.01, 6), rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6))
    batch = _forces(model, state, soil, wheel).as_array()
    for i in range(6):
        one = WheelState(state.sinkage[i], state.slip_ratio[i], state.slip_angle[i])
        alone = _forces(model, one, soil, wheel).as_array()
        if not np.allclose(alone, batch[i], rtol=1e-12, atol=1e-12):
            raise ConformanceError(f"batch element {i} differs from the same state alone")


def check_inputs_not_mutated(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """The state arrays are left as they were."""
    state = _grid()
    before = [a.copy() for a in (state.sinkage, state.slip_ratio, state.slip_angle)]
    _forces(model, state, soil, wheel)
    for a, b in zip((state.sinkage, state.slip_ratio, state.slip_angle), before, strict=True):
        if not np.array_equal(a, b):
            raise ConformanceError("forces() modified its input state")


def check_picklable(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """A pickled copy computes the same forces (needed to ship models to worker processes)."""
    state = WheelState(np.array([1e-3, 5e-3]), 0.3, -0.2)
    try:
        copy = pickle.loads(pickle.dumps(model))
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise ConformanceError(f"the model cannot be pickled ({type(exc).__name__}: {exc})") from exc
    if not np.array_equal(
        _forces(copy, state, soil, wheel).as_array(), _forces(model, state, soil, wheel).as_array()
    ):
        raise ConformanceError("a pickled copy of the model gives different forces")


def check_exact_derivatives(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """A model offering ``force_derivatives``: its forces are ``forces``', its slopes the differences'.

    Models without the optional method pass, and so does one whose ``force_derivatives`` declines
    (returns None, the protocol's way of saying "use finite differences"). Otherwise its forces
    must equal ``forces`` to 1e-10 and its slopes central differences of ``forces`` (steps 1e-8 m in
    sinkage, 1e-6 in slip ratio and slip angle) to 1e-5 of each output's largest slope along that
    axis, plus the differences' own round-off (1e3 machine epsilons of the largest force per step),
    on six contact states at off-grid values (two per-sample soils of shape (2, 1)).
    """
    if not isinstance(model, DifferentiableTerrainModel):
        return
    mean_cohesion = float(np.mean(soil.cohesion))
    mean_phi = float(np.mean(soil.friction_angle))
    per_sample = soil.replace(
        cohesion=mean_cohesion * np.array([[0.83], [1.17]]),
        friction_angle=mean_phi + np.array([[-2.3], [1.9]]),
    )
    shape = (2, 3)
    evaluate = model.force_derivatives(per_sample, wheel, shape)
    if evaluate is None:
        return
    h = np.broadcast_to([2.13e-3, 4.87e-3, 8.71e-3], shape)
    s = np.broadcast_to([0.113, 0.287, -0.193], shape)
    beta = np.broadcast_to(np.deg2rad([-11.7, -24.3, 7.9]), shape)
    forces, d = np.full((*shape, 4), np.nan), np.full((*shape, 4, 3), np.nan)
    evaluate(h, s, beta, forces, d)

    def at(dh: float, ds: float, db: float) -> np.ndarray:
        return _forces(model, WheelState(h + dh, s + ds, beta + db), per_sample, wheel).as_array()

    expected = at(0.0, 0.0, 0.0)
    largest = float(np.abs(expected).max())
    bad = np.argwhere(~np.isclose(forces, expected, rtol=1e-10, atol=1e-10 * largest))
    if bad.size:
        i, k, a = bad[0]
        raise ConformanceError(
            f"force_derivatives' {OUTPUTS[a]} = {forces[i, k, a]!r} differs from forces()' "
            f"{expected[i, k, a]!r} at sample {i}, state {k}"
        )
    for axis, (name, step) in enumerate((("sinkage", 1e-8), ("slip ratio", 1e-6), ("slip angle", 1e-6))):
        delta = np.zeros(3)
        delta[axis] = step
        central = (at(*delta) - at(*-delta)) / (2.0 * step)
        allowed = 1e-5 * np.abs(central).max(axis=(0, 1)) + 1e3 * np.finfo(float).eps * largest / step
        bad = np.argwhere(np.abs(d[..., axis] - central) > allowed)
        if bad.size:
            i, k, a = bad[0]
            raise ConformanceError(
                f"force_derivatives' slope of {OUTPUTS[a]} in {name} = {d[i, k, a, axis]!r} differs from "
                f"the central difference {central[i, k, a]!r} at sample {i}, state {k}"
            )


def work_grid() -> tuple[WheelState, np.ndarray, np.ndarray, np.ndarray]:
    """The states of :func:`check_no_net_work` and a motion that has each: ``(state, vx, vy, rim)``.

    Sinkage 1 um to 45 mm; slip ratio -1 to 1 (finer near 0, where traction builds up); slip
    angle -60 to 60 deg. The rim speed ``r w`` and the travel ``vx`` follow from the slip ratio
    (eq. 18: driving ``s = 1 - vx/(r w)``, braking ``s = r w/vx - 1``, scaled so the larger is
    1 m/s) and the lateral speed from the slip angle (``vy = |vx| tan(beta)``).

    Examples
    --------
    >>> state, vx, vy, rim = work_grid()
    >>> state.shape == vx.shape == rim.shape, float(rim.max()), float(vx.max())
    (True, 1.0, 1.0)
    """
    h = np.array([1e-6, 2e-5, 2e-4, 1e-3, 3e-3, 5e-3, 1e-2, 2e-2, 3e-2, 4.5e-2])[:, None, None]
    fine = np.linspace(-0.05, 0.05, 21)
    s = np.unique(np.concatenate([np.linspace(-1.0, 1.0, 41), fine, [-1e-4, 1e-4]]))[None, :, None]
    beta = np.deg2rad([-60.0, -30.0, -10.0, -2.0, 0.0, 2.0, 10.0, 30.0, 60.0])[None, None, :]
    h, s, beta = np.broadcast_arrays(h, s, beta)
    rim = np.where(s >= 0.0, 1.0, 1.0 + s)
    vx = np.where(s >= 0.0, 1.0 - s, 1.0)
    vy = np.abs(vx) * np.tan(beta)
    return WheelState(h, s, beta), vx, vy, rim


def check_no_net_work(model: TerrainModel, soil: Soil, wheel: Wheel) -> None:
    """The soil does no net work on a wheel moving with any state of :func:`work_grid`.

    The power of the soil's forces on a wheel whose centre moves at ``(vx, vy)`` in the wheel frame
    while its rim turns at ``r w`` is ``fx vx + fy vy - (torque / r) r w`` (the normal force's
    ``fz vz`` is the vertical spring's, zero here: the sinkage is held). A soil can only
    dissipate: this must not be positive beyond round-off (1e-9 of the sum of the three terms'
    sizes). A model that does work makes a rover gain energy from nothing, which the rovers'
    energy audit then reports run by run.
    """
    state, vx, vy, rim = work_grid()
    f = _forces(model, state, soil, wheel)
    terms = (f.fx * vx, f.fy * vy, -f.torque / wheel.radius * rim)
    power = terms[0] + terms[1] + terms[2]
    size = np.abs(terms[0]) + np.abs(terms[1]) + np.abs(terms[2])
    bad = power > 1e-9 * size + 1e-300
    if bad.any():
        worst = np.unravel_index(
            int(np.argmax(np.where(bad, power / np.maximum(size, 1e-300), -np.inf))), bad.shape
        )
        raise ConformanceError(
            f"the soil does work on the wheel at {int(bad.sum())} of {bad.size} states; e.g. at sinkage "
            f"{state.sinkage[worst]:.3g} m, slip ratio {state.slip_ratio[worst]:.3g}, slip angle "
            f"{np.rad2deg(state.slip_angle[worst]):.3g} deg it puts in {power[worst]:.3g} W at 1 m/s "
            f"(fx = {f.fx[worst]:.3g} N, fy = {f.fy[worst]:.3g} N, torque = {f.torque[worst]:.3g} N m): "
            "traction or side force in the direction of slip?"
        )


CHECKS: tuple[Check, ...] = (
    check_is_terrain_model,
    check_shapes_broadcast,
    check_finite_everywhere,
    check_no_contact_no_force,
    check_normal_force_supports,
    check_side_force_resists_slip,
    check_no_net_work,
    check_batch_equals_one_by_one,
    check_inputs_not_mutated,
    check_picklable,
    check_exact_derivatives,
)


@dataclass(frozen=True)
class ConformanceReport:
    """What :func:`check_terrain_model` checked and passed: the model, how many checks, which soils."""

    model: str
    checks: int
    soils: tuple[str, ...]

    def __str__(self) -> str:
        return f"{self.model}: all {self.checks} conformance checks passed on {', '.join(self.soils)}"


def check_terrain_model(
    model: TerrainModel, soil: Soil | str | Sequence[Soil | str] | None = None, wheel: Wheel = PAPER_WHEEL
) -> ConformanceReport:
    """Run every check in :data:`CHECKS` on every soil; raise ConformanceError listing each failure.

    Parameters
    ----------
    model : TerrainModel
    soil : soil, preset name, or a sequence of them, optional
        Default: every preset soil (:data:`~uqmob_terramechanics.soil.SOIL_PRESETS`).
    wheel : Wheel

    Returns
    -------
    ConformanceReport
        When every check passed on every soil (print it to see what was checked).

    Raises
    ------
    ConformanceError
        Naming every failing check with its soil and reason, one per line.

    Examples
    --------
    >>> from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
    >>> print(check_terrain_model(BekkerWongWheelModel(), "toyoura-sand"))
    BekkerWongWheelModel: all 11 conformance checks passed on toyoura-sand
    """
    if soil is None:
        soils = [get_soil(name) for name in SOIL_PRESETS]
    elif isinstance(soil, str | Soil):
        soils = [get_soil(soil)]
    else:
        soils = [get_soil(one) for one in soil]
    name = type(model).__name__
    failures = []
    for one in soils:
        for check in CHECKS:
            try:
                check(model, one, wheel)
            except ConformanceError as exc:
                failures.append(f"{name}: {check.__name__} on {one.name}: {exc}")
                if check is check_is_terrain_model:
                    raise ConformanceError(failures[-1]) from exc  # nothing else can run
    if failures:
        raise ConformanceError("\n".join(failures))
    return ConformanceReport(name, len(CHECKS), tuple(one.name for one in soils))
