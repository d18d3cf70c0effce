"""Structure errors are worded for a TOML file, not in pydantic's vocabulary."""

from __future__ import annotations

import pytest

from uqmob.errors import StudyError
from uqmob.study import parse_study

HEAD = '[study]\nname = "w"\nbackend = "ishigami"\nseed = 1\n'
PARAMS = '[parameters.x1]\ndistribution = "uniform"\nlower = 0.0\nupper = 1.0\n'


def problems(text: str) -> list[str]:
    with pytest.raises(StudyError) as info:
        parse_study(text, source="w.toml")
    return info.value.problems


def test_empty_lists_and_wrong_table_types_read_plainly() -> None:
    found = problems(
        HEAD + PARAMS + '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n'
        "[analysis]\nellipse_probabilities = []\n"
    )
    assert "w.toml: [analysis].ellipse_probabilities = []: must have at least 1 entry" in found
    found = problems("study = 3\n" + PARAMS + '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n')
    assert "w.toml: [study] = 3: must be a table" in found
    assert not any("valid dictionary" in p or "after validation" in p for p in found)


def test_parameter_problems_name_the_key_as_written_once_each() -> None:
    methods = '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n'
    text = (
        HEAD
        + "[parameters]\nx1 = 3.0\n\n"
        + '[parameters.x2]\ndistribution = "normal"\nmean = 0.0\nstdev = 1.0\n'
        + '[parameters.x3]\ndistribution = "uniform"\nlower = 0.0\nupper = 1.0\nunits = 5\n'
        + methods
    )
    assert problems(text) == [
        "w.toml: [parameters].x1 = 3.0: must be a table "
        "([parameters.x1] with a distribution and its numbers)",
        "w.toml: [parameters.x2].stdev = 1.0: not a number of a normal (did you mean 'std'?); "
        "allowed: mean, std, units, description",
        "w.toml: [parameters.x3].units = 5: must be a string",
    ]
    (found,) = problems(HEAD + PARAMS.replace("x1", "X1") + methods)  # one problem, not also "snake_case"
    assert "w.toml: [parameters.X1]: backend 'ishigami' has no parameter 'X1' (did you mean 'x1'?)" in found


def test_a_key_that_needs_quotes_is_quoted_as_the_file_must_write_it() -> None:
    methods = '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n'
    (found,) = problems(HEAD + PARAMS.replace("x1", '"x 1"') + methods)
    expected = "w.toml: [parameters.\"x 1\"]: backend 'ishigami' has no parameter 'x 1'"
    assert found.startswith(expected), found
    # without the backend check, the UQ layer's own objection, quoted the same way
    with pytest.raises(StudyError) as info:
        parse_study(HEAD + PARAMS.replace("x1", '"x 1"') + methods, source="w.toml", check_backend=False)
    assert info.value.problems == ['w.toml: [parameters."x 1"]: name must be snake_case']


def test_a_bad_units_entry_does_not_hide_the_definitions_problems() -> None:
    methods = '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n'
    text = HEAD + '[parameters.x1]\ndistribution = "normal"\nmean = 0.0\nunits = 5\n' + methods
    assert problems(text) == [
        "w.toml: [parameters.x1].units = 5: must be a string",
        "w.toml: [parameters.x1]: missing 'std' (a normal needs mean, std)",
    ]


def test_a_bad_study_key_does_not_hide_the_scenarios_problems() -> None:
    """All problems at once: before, a misspelt seed stopped the backend's checks of the scenario."""
    from pathlib import Path

    demo = (Path(__file__).parents[2] / "studies" / "demo-lunar-quick.toml").read_text()
    text = demo.replace("seed = 7", "sede = 42").replace('soil = "lunar-simulant"', 'soil = "sand"')
    text = text.replace("slope_deg = 10.0", "slope_deg = 90.0")
    found = problems(text)
    assert "w.toml: [study].seed: missing; required: an integer" in found
    assert any(p.startswith("w.toml: [study].sede = 42: unknown key (did you mean 'seed'?)") for p in found)
    # each scenario value on its own line, as a key path
    assert any(p.startswith("w.toml: [scenario].soil = 'sand': unknown soil preset 'sand'") for p in found)
    assert found.count("w.toml: [scenario].slope_deg = 90.0: must be a number in [0, 45]") == 1  # once


def test_a_misspelt_parameter_still_has_its_definition_checked() -> None:
    methods = '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n'
    text = HEAD + '[parameters.x11]\ndistribution = "normal"\nmean = 0.0\nstd = -1.0\n' + methods
    found = problems(text)
    assert any("[parameters.x11]: backend 'ishigami' has no parameter 'x11'" in p for p in found), found
    assert "w.toml: [parameters.x11].std = -1.0: must be > 0" in found
