"""`uqmob backends [NAME]`: what is installed, and what a study can set for one backend."""

from __future__ import annotations

import pytest

from uqmob.cli import main
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_terramechanics.soil import SOIL_PRESETS


def test_describe_a_backend_lists_its_options_scenario_keys_and_parameters(capsys) -> None:
    assert main(["backends", "numpy-rover"]) == 0
    text = capsys.readouterr().out
    rover = NumpyRover()
    lines = text.splitlines()
    assert lines[0].startswith("numpy-rover: ")
    assert any(line.split() == ["terrain_model", '"ishigami-wheel"'] for line in lines)  # as TOML writes it
    # the defaults in effect (effective_options), not the constructor's None
    row = next(line for line in lines if line.split()[:1] == ["terrain_options"])
    assert "nodes = 6" in row and row.strip().endswith("}"), row
    for key in rover.scenario_keys():
        assert any(line.split()[:1] == [key] for line in lines), key
    # one column of nominal values per soil preset, read from the presets themselves
    start = lines.index("[parameters.NAME] (units, nominal for each [scenario].soil):")
    assert lines[start + 1].split() == ["units", *SOIL_PRESETS]
    for name, info in rover.parameters().items():
        row = next(line for line in lines[start:] if line.split()[:1] == [name])
        # a soil field from each preset; a vehicle field is the same on every soil
        per_soil = [f"{getattr(soil, name, info.nominal):g}" for soil in SOIL_PRESETS.values()]
        described = f"{info.description} (valid: {info.range_text()})" if info.bounded else info.description
        assert " ".join(row.split()) == " ".join([name, info.units, *per_soil, described])
    # Tables I-II, and the valid range validate holds distributions to
    words = [" ".join(line.split()) for line in lines]
    assert "cohesion Pa 8000 80 soil cohesion c (valid: [0, inf))" in words


def test_describe_a_backend_lists_its_outputs_from_its_template(capsys) -> None:
    assert main(["backends", "numpy-rover"]) == 0
    lines = capsys.readouterr().out.splitlines()
    start = lines.index("outputs (dims, units):")
    rows = {line.split()[0]: line for line in lines[start + 1 :] if line.strip()}
    template = NumpyRover().output_template({})
    assert set(rows) == set(template.data_vars) - {"status"}
    for name, var in template.data_vars.items():
        if name != "status":
            dims = "(" + ", ".join(d for d in var.dims if d != "sample") + ")"
            assert f"{dims}" in rows[name] and f" {var.attrs['units']} " in rows[name], rows[name]
    assert "(time, wheel)" in rows["slip_ratio"] and "(time)" in rows["x"]


def test_a_backend_without_choices_or_template_keeps_the_short_listing(capsys) -> None:
    assert main(["backends", "ishigami"]) == 0
    text = capsys.readouterr().out
    assert "[parameters.NAME] (units, nominal):\n  x1  rad, 0" in text
    assert "not declared by the backend (no output_template)" in text


def test_an_unknown_backend_gets_a_suggestion_and_status_2(capsys) -> None:
    assert main(["backends", "numpy-rovr"]) == 2
    err = capsys.readouterr().err
    assert "unknown backend 'numpy-rovr' (did you mean 'numpy-rover'?)" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("argv", [["backends"]])
def test_the_list_still_lists_every_backend(argv, capsys) -> None:
    assert main(argv) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert {"numpy-rover", "bullet-rover", "ishigami"} <= set(names)
