"""Bad inputs give one clear error; degenerate soils give flagged states, never NaN or a bare traceback."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob.errors import UserInputError
from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.registry import construct_terrain_model, load_terrain_model
from uqmob_terramechanics.sinkage import sinkage_for_load
from uqmob_terramechanics.soil import SoilError, get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL, Wheel

SAND = get_soil("toyoura-sand")


# -- sinkage on degenerate soils (B5, W5) ---------------------------------------------------------
def test_zero_load_is_zero_sinkage_even_where_the_soil_pulls():
    soil = SAND.replace(k_phi=0.0)  # no normal stress: F_z is shear alone, slightly negative
    capacity = IshigamiWheelModel().forces(WheelState(PAPER_WHEEL.radius, 0.0, 0.0), soil, PAPER_WHEEL).fz
    assert capacity < 0.0
    sol = sinkage_for_load([0.0, 1.0], soil, PAPER_WHEEL)
    assert sol.sinkage.tolist() == [0.0, PAPER_WHEEL.radius]
    assert sol.converged.tolist() == [True, False] and sol.buried.tolist() == [False, True]
    assert np.all(np.isfinite(sol.forces.as_array())) and sol.forces.fz[0] == 0.0


@pytest.mark.parametrize(
    "model", [IshigamiWheelModel(bulldozing=False), BekkerWongWheelModel()], ids=["ishigami", "bekker-wong"]
)
def test_zero_strength_soil_carries_nothing_and_buries_any_load(model):
    # (Side-wall bulldozing is off: it pushes soil of non-zero weight even at c = phi = 0.)
    soil = SAND.replace(cohesion=0.0, friction_angle=0.0, k_c=0.0, k_phi=0.0)
    f = model.forces(WheelState(np.linspace(0.0, 0.05, 6), 0.5, 0.2), soil, PAPER_WHEEL)
    np.testing.assert_array_equal(f.as_array(), 0.0)
    sol = sinkage_for_load([0.0, 1e-6, 30.0], soil, PAPER_WHEEL, model=model)
    assert sol.sinkage.tolist() == [0.0, PAPER_WHEEL.radius, PAPER_WHEEL.radius]
    assert sol.converged.tolist() == [True, False, False] and sol.buried.tolist() == [False, True, True]


def test_very_small_shear_modulus_is_finite_and_mobilises_full_strength():
    # k -> 0+ is the rigid-plastic limit: tau = (c + sigma tan phi) sign(j) wherever j != 0.
    stiff = SAND.replace(shear_modulus_x=1e-12, shear_modulus_y=1e-12)
    state = WheelState(np.array([1e-3, 5e-3]), 0.5, -0.2)
    f = IshigamiWheelModel().forces(state, stiff, PAPER_WHEEL)
    g = IshigamiWheelModel().forces(
        state, SAND.replace(shear_modulus_x=1e-9, shear_modulus_y=1e-9), PAPER_WHEEL
    )
    assert np.all(np.isfinite(f.as_array()))
    np.testing.assert_allclose(f.as_array(), g.as_array(), rtol=1e-5)
    sol = sinkage_for_load(30.0, stiff, PAPER_WHEEL, slip_ratio=0.5)
    assert sol.converged and np.isfinite(sol.sinkage)


# -- soil values are checked where the soil is built (B6, W5) -------------------------------------
@pytest.mark.parametrize(
    ("change", "fragment"),
    [
        ({"shear_modulus_x": 0.0}, r"shear_modulus_x = 0.0: must be a finite number in \(0, inf\)"),
        ({"shear_modulus_y": -1.0}, "shear_modulus_y = -1.0"),
        ({"cohesion": float("nan")}, r"cohesion = nan: must be a finite number in \[0, inf\)"),
        ({"friction_angle": 95.0}, r"friction_angle = 95.0: must be a finite number in \[0, 90\)"),
        ({"sinkage_exponent": float("inf")}, "sinkage_exponent = inf"),
        ({"density": 0.0}, "density = 0.0"),
        ({"cohesion": "soft"}, "cohesion = 'soft': must be a number"),
        ({"pressure_sinkage": "reese"}, "did you mean 'reece'"),
    ],
)
def test_bad_scalar_soil_values_are_rejected_naming_field_and_range(change, fragment):
    with pytest.raises(SoilError, match=fragment):
        SAND.replace(**change)


def test_bad_array_soil_values_name_the_first_bad_index_and_value():
    cohesion = np.full(100_000, 80.0)
    cohesion[[1234, 5000]] = [-3.0, np.nan]
    with pytest.raises(SoilError) as info:
        SAND.replace(cohesion=cohesion)
    message = str(info.value)
    assert "cohesion[1234] = -3.0" in message and "2 of 100000 values" in message and len(message) < 200
    with pytest.raises(SoilError, match=r"friction_angle\[2, 0\] = 95.0"):
        SAND.replace(friction_angle=np.array([[30.0], [35.0], [95.0]]))
    with pytest.raises(SoilError, match=r"cohesion\[1\] = nan"):
        SAND.replace(cohesion=np.array([80.0, np.nan]))
    with pytest.raises(SoilError, match=r"shear_modulus_x\[0\] = 0.0"):
        SAND.replace(shear_modulus_x=np.array([0.0, 0.1]))
    # Valid arrays, including the range ends, pass and are stored as given.
    ok = SAND.replace(cohesion=np.array([0.0, 1e5]), friction_angle=np.array([[0.0], [89.9]]))
    assert ok.cohesion.tolist() == [0.0, 1e5]


def test_several_bad_fields_are_reported_at_once():
    with pytest.raises(SoilError) as info:
        SAND.replace(cohesion=-1.0, density=np.array([1.0, -2.0]))
    assert "cohesion = -1.0" in str(info.value) and "density[1] = -2.0" in str(info.value)


# -- model options (B6, S3) -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        ({"theta_m_a0": float("nan")}, "theta_m_a0 = nan: must be a finite number"),
        ({"theta_m_a1": float("inf")}, "theta_m_a1 = inf"),
        ({"sinkage_ratio": 5.0}, r"sinkage_ratio = 5.0: must be a finite number in \[0, 1\]"),
        ({"sinkage_ratio": -0.1}, "sinkage_ratio = -0.1"),
        ({"k_slip_coefficients": (0.0, 0.0, 0.02, 0.013)}, "k_x = a_x |beta| + b_x must be > 0"),
        ({"k_slip_coefficients": (0.043, 0.036, -0.02, 0.013)}, "k_y = a_y"),
        ({"k_slip_coefficients": (0.043, 0.036, 0.02)}, "must be 4 finite numbers"),
        ({"k_slip_coefficients": (0.043, float("nan"), 0.02, 0.013)}, "must be 4 finite numbers"),
        ({"nodes": True}, r"nodes = True: must be an integer in \[1, 200\]"),
        ({"nodes": 8.0}, "nodes = 8.0"),
        ({"gravity": "earth"}, "gravity = 'earth'"),
        ({"parallel_min_states": False}, "parallel_min_states = False"),
    ],
)
def test_bad_model_options_name_option_value_and_range(options, fragment):
    with pytest.raises(UserInputError, match=fragment):
        IshigamiWheelModel(**options)


def test_valid_option_extremes_give_finite_forces():
    # theta_m at theta_f (a0 = 1) and at full-diameter sinkage: intervals of zero length.
    state = WheelState(np.array([1e-4, 0.05, 2 * PAPER_WHEEL.radius, 1.0]), np.array([[-1.0], [1.0]]), 0.3)
    for options in (
        {"theta_m_a0": 1.0, "theta_m_a1": 0.0, "sinkage_ratio": 1.0},
        {"theta_m_a0": -1.0, "sinkage_ratio": 0.0},
        {"k_slip_dependent": True, "k_slip_coefficients": (-0.02, 0.036, 0.0, 1e-9)},
    ):
        for engine in ("numba", "numpy"):
            f = IshigamiWheelModel(engine=engine, **options).forces(state, SAND, PAPER_WHEEL)
            assert np.all(np.isfinite(f.as_array())), (options, engine)


def test_wheel_takes_any_real_number_but_not_a_bool():
    with pytest.raises(UserInputError, match="radius = True"):
        Wheel(True, 0.06)
    with pytest.raises(UserInputError, match="width"):
        Wheel(0.055, np.bool_(True))
    wheel = Wheel(np.float32(0.055), np.int64(1))
    assert type(wheel.radius) is float and type(wheel.width) is float
    assert wheel.radius == pytest.approx(0.055, rel=1e-7) and wheel.width == 1.0


# -- load errors stay readable (S3) ---------------------------------------------------------------
def test_bad_load_names_the_first_bad_element_not_the_whole_array():
    loads = np.full(100_000, 30.0)
    loads[[777, 900]] = [-1.0, np.inf]
    with pytest.raises(UserInputError) as info:
        sinkage_for_load(loads, SAND, PAPER_WHEEL)
    message = str(info.value)
    assert "load[777] = -1.0 N" in message and "2 of 100000 loads" in message and len(message) < 200
    with pytest.raises(UserInputError, match=r"load = nan N"):
        sinkage_for_load(np.nan, SAND, PAPER_WHEEL)
    with pytest.raises(UserInputError, match="maxiter"):
        sinkage_for_load(1.0, SAND, PAPER_WHEEL, maxiter=0)


# -- terrain-model options (S4) -------------------------------------------------------------------
def test_unknown_terrain_model_option_gets_a_suggestion():
    with pytest.raises(UserInputError, match="option 'nods' \\(did you mean 'nodes'\\?\\)"):
        load_terrain_model("ishigami-wheel", nods=4)
    with pytest.raises(UserInputError, match="option 'nodes'; allowed: gravity"):
        load_terrain_model("bekker-wong", nodes=3)
    # The model's own validation comes through unchanged.
    with pytest.raises(UserInputError, match=r"sinkage_ratio = 2\.0"):
        load_terrain_model("ishigami-wheel", sinkage_ratio=2.0)
    with pytest.raises(UserInputError, match="gravity = 'moon'"):
        load_terrain_model("bekker-wong", gravity="moon")


class _BuggyWheel:
    """A plugin whose constructor has a bug: the TypeError must reach its author as it is."""

    def __init__(self, stiffness: float = 1.0) -> None:
        self.stiffness = len(stiffness)  # type: ignore[arg-type]

    def forces(self, state, soil, wheel):  # pragma: no cover - never built
        raise AssertionError


class _NeedsOption:
    def __init__(self, stiffness: float) -> None:
        self.stiffness = stiffness

    def forces(self, state, soil, wheel):  # pragma: no cover - never called
        raise AssertionError


def test_errors_inside_a_constructor_are_not_reported_as_bad_options():
    with pytest.raises(TypeError, match="has no len") as info:
        construct_terrain_model(_BuggyWheel, {"stiffness": 2.0}, "buggy")
    assert not isinstance(info.value, UserInputError)
    with pytest.raises(UserInputError, match="option 'stifness' \\(did you mean 'stiffness'"):
        construct_terrain_model(_BuggyWheel, {"stifness": 2.0}, "buggy")
    with pytest.raises(UserInputError, match="missing a required argument: 'stiffness'"):
        construct_terrain_model(_NeedsOption, {}, "needs")
    assert construct_terrain_model(_NeedsOption, {"stiffness": 3.0}).stiffness == 3.0
