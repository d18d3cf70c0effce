"""Soil presets and soil tables, the wheel, and the soil-field listing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from uqmob.errors import UserInputError
from uqmob_terramechanics.soil import (
    NUMERIC_FIELDS,
    SOIL_PRESETS,
    Soil,
    SoilError,
    get_soil,
    soil_fields,
    soil_parameters,
)
from uqmob_terramechanics.wheel import PAPER_WHEEL, Wheel


def test_presets_carry_the_paper_tables():
    lunar, sand = get_soil("lunar-simulant"), get_soil("toyoura-sand")
    assert (lunar.cohesion, lunar.friction_angle) == (8000.0, 37.2)  # Table I means, kPa -> Pa
    assert (sand.cohesion, sand.friction_angle) == (80.0, 38.0)
    assert (lunar.k_c, lunar.k_phi, lunar.density, lunar.sinkage_exponent) == (1.71, 4754.7, 1700.0, 1.0)
    assert (sand.k_c, sand.k_phi, sand.density, sand.sinkage_exponent) == (0.0, 1203.5, 1490.5, 1.7)
    assert (lunar.shear_modulus_x, lunar.shear_modulus_y) == (0.104, 0.031)
    assert (sand.shear_modulus_x, sand.shear_modulus_y) == (0.077, 0.031)
    assert set(SOIL_PRESETS) == {"lunar-simulant", "toyoura-sand"}
    assert all(s.pressure_sinkage == "reece" for s in SOIL_PRESETS.values())


def test_table_of_numbers_round_trips_every_field():
    lunar = get_soil("lunar-simulant")
    table = {name: getattr(lunar, name) for name in NUMERIC_FIELDS}
    again = get_soil(table)
    assert all(getattr(again, name) == getattr(lunar, name) for name in NUMERIC_FIELDS)
    assert again.name == "custom"


def test_preset_with_overrides():
    soil = get_soil({"preset": "lunar-simulant", "cohesion": 800.0})
    assert soil.cohesion == 800.0 and soil.friction_angle == 37.2
    assert "modified" in soil.name


@pytest.mark.parametrize(
    ("spec", "fragment"),
    [
        ("toyora-sand", "did you mean 'toyoura-sand'"),
        ({"preset": "lunar-simulant", "cohesoin": 1.0}, "did you mean 'cohesion'"),
        ({"cohesion": 1.0}, "missing 'friction_angle'"),
        ({"preset": "lunar-simulant", "friction_angle": 95.0}, "friction_angle = 95.0"),
        ({"preset": "lunar-simulant", "density": "heavy"}, "density = 'heavy': must be a number"),
        ({"preset": "lunar-simulant", "pressure_sinkage": "reese"}, "did you mean 'reece'"),
        (3.0, "preset name or a table"),
    ],
)
def test_bad_soil_specs_name_the_problem(spec, fragment):
    with pytest.raises(SoilError, match=fragment):
        get_soil(spec)
    assert issubclass(SoilError, UserInputError)


def test_missing_keys_are_all_reported_at_once():
    with pytest.raises(SoilError) as info:
        get_soil({"cohesion": 1.0})
    assert str(info.value).count("missing") == len(NUMERIC_FIELDS) - 1


def test_replace_and_array_fields():
    soil = get_soil("lunar-simulant").replace(cohesion=np.array([[7000.0], [9000.0]]))
    assert isinstance(soil, Soil) and soil.cohesion.shape == (2, 1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        soil.cohesion = 1.0  # type: ignore[misc]


def test_soil_field_listing_matches_the_dataclass():
    numeric = [
        f.name for f in dataclasses.fields(Soil) if f.name not in ("pressure_sinkage", "name", "description")
    ]
    assert [f.name for f in soil_fields()] == numeric == list(NUMERIC_FIELDS)
    assert {f.name: f.units for f in soil_fields("reece")}["k_c"] == "1"
    assert {f.name: f.units for f in soil_fields("bekker")}["k_c"] == "N/m^(n+1)"
    params = soil_parameters(get_soil("toyoura-sand"))
    assert params["friction_angle"].nominal == 38.0 and params["friction_angle"].units == "deg"


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan"), float("inf")])
def test_wheel_rejects_non_physical_sizes(bad):
    with pytest.raises(UserInputError, match="radius"):
        Wheel(bad, 0.06)
    assert PAPER_WHEEL == Wheel(0.055, 0.06)
