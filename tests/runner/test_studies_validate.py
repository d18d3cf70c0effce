"""Every study shipped in studies/ validates against the installed backends."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from uqmob.cli import main
from uqmob.study import load_study

STUDIES = sorted((Path(__file__).parents[2] / "studies").glob("*.toml"))


def test_the_expected_studies_are_shipped():
    names = {p.name for p in STUDIES}
    assert {
        "paper-case-a-lunar.toml",
        "paper-case-b-toyoura.toml",
        "demo-lunar-quick.toml",
        "swap-numpy-rover.toml",
        "swap-bullet-rover.toml",
        "ishigami-methods.toml",
    } <= names


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_study_validates(path, capsys):
    study = load_study(path)
    assert study.name == path.stem
    assert main(["validate", str(path)]) == 0
    assert "valid" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("case", "soil", "cohesion", "friction"),
    [
        ("paper-case-a-lunar", "lunar-simulant", (8000.0, 1000.0), (37.2, 4.65)),
        ("paper-case-b-toyoura", "toyoura-sand", (80.0, 10.0), (38.0, 2.38)),
    ],
)
def test_paper_cases_follow_table_i_and_table_iii(case, soil, cohesion, friction):
    raw = tomllib.loads((STUDIES[0].parent / f"{case}.toml").read_text())
    assert raw["scenario"] == {
        "soil": soil,
        "slope_deg": 10.0,
        "wheel_speed_rad_s": 0.3,
        "steering_deg": 0.0,
        "duration_s": 60.0,
    }
    p = raw["parameters"]
    assert (p["cohesion"]["mean"], p["cohesion"]["std"]) == cohesion
    assert (p["friction_angle"]["mean"], p["friction_angle"]["std"]) == friction
    methods = {(m["kind"], m.get("samples"), m.get("order")) for m in raw["methods"]}
    assert methods == {("monte-carlo", 500, None), ("latin-hypercube", 100, None), ("pce", None, 2)}


def test_backend_swap_pair_differs_only_in_the_backend():
    a = tomllib.loads((STUDIES[0].parent / "swap-numpy-rover.toml").read_text())
    b = tomllib.loads((STUDIES[0].parent / "swap-bullet-rover.toml").read_text())
    assert (a["study"]["backend"], b["study"]["backend"]) == ("numpy-rover", "bullet-rover")
    for raw in (a, b):
        del raw["study"]["backend"], raw["study"]["name"], raw["study"]["description"]
    assert a == b
