"""`uqmob backends [NAME]`: what is installed, and what a study can set for one backend."""

from __future__ import annotations

import pytest

from uqmob.cli import main
from uqmob_numpy_rover.backend import NumpyRover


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
    for name, info in rover.parameters().items():
        row = next(line for line in lines if line.split()[:1] == [name])
        assert f"{info.units}, {info.nominal:g}" in row and info.description in row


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
