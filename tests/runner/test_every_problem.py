"""``uqmob validate`` reports every problem of a study file in one pass, whatever its section."""

from __future__ import annotations

from pathlib import Path

from uqmob.cli import main

#: One problem in every section; a problem behind another (the soil behind a misspelt scenario
#: key, the terrain model behind a misspelt option) must not hide.
STUDY = """
[study]
name = "everything-wrong"
backend = "numpy-rover"
seed = 1
sede = 3

[backend]
terrain_model = "ishigami-whel"
damping_ration = 0.4

[scenario]
soil = "toyoura-snad"
duraton_s = 2.0

[parameters.cohesion]
distribution = "gaussian"
mean = 80.0
std = 10.0

[parameters.friction_angle]
distribution = "normal"
mean = 38.0
std = -2.0

[[methods]]
name = "pce"
kind = "pce"
oder = 2

[analysis]
ellipse_probabilities = [0.68, 1.5]
"""

EXPECTED = (
    "[study].sede = 3: unknown key (did you mean 'seed'?)",
    "[backend].damping_ration = 0.4: unknown option (did you mean 'damping_ratio'?)",
    "[backend].terrain_model = 'ishigami-whel': unknown terrain model 'ishigami-whel' (did you mean "
    "'ishigami-wheel'?)",
    "[scenario].duraton_s = 2.0: unknown scenario key 'duraton_s' (did you mean 'duration_s'?)",
    "[scenario].soil = 'toyoura-snad': unknown soil preset 'toyoura-snad' (did you mean 'toyoura-sand'?)",
    "[parameters.cohesion].distribution = 'gaussian': unknown (did you mean 'normal'?)",
    "[parameters.friction_angle].std = -2.0: must be > 0",
    "methods[0] (name 'pce'): pce: unknown setting 'oder' (did you mean 'order'?)",
    "[analysis].ellipse_probabilities[1] = 1.5: must be less than 1",
)


def test_one_problem_in_every_section_is_reported_in_one_validate(tmp_path: Path, capsys) -> None:
    path = tmp_path / "wrong.toml"
    path.write_text(STUDY)
    assert main(["validate", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    for expected in EXPECTED:
        assert sum(f"{path}: {expected}" in line for line in lines) == 1, (expected, lines)
    assert len(lines) == len(EXPECTED), lines  # each once, nothing else


def test_the_issue_trio_misspelt_key_negative_std_unknown_soil(tmp_path: Path, capsys) -> None:
    """Issue 14's case: the soil was reported only once the scenario key was fixed."""
    path = tmp_path / "trio.toml"
    path.write_text(
        '[study]\nname = "trio"\nbackend = "numpy-rover"\nseed = 1\n'
        '[scenario]\nsoil = "mars-dust"\nslope = 5.0\n'
        '[parameters.cohesion]\ndistribution = "normal"\nmean = 80.0\nstd = -1.0\n'
        '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 10\n'
    )
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "[scenario].slope = 5.0: unknown scenario key 'slope'" in err
    assert "[scenario].soil = 'mars-dust': unknown soil preset 'mars-dust'" in err
    assert "[parameters.cohesion].std = -1.0: must be > 0" in err
