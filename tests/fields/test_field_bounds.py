"""A random soil field is held to its parameter's valid range like a scalar parameter (review finding:
a friction-angle field reaching -70 deg over the map used to run 'ok')."""

from __future__ import annotations

from pathlib import Path

from scipy import stats

from uqmob.cli import main

ROOT = Path(__file__).resolve().parents[2]

STUDY = """
[study]
name = "field-bounds"
backend = "numpy-rover"
seed = 1

[scenario]
soil = "lunar-simulant"
terrain = {{type = "heightmap", file = "{dem}"}}
start = {{x = 0.0, y = 0.0}}
duration_s = 1.0

[parameters.friction_angle]
field = {{mean = 35.0, std = {std}, correlation_length_m = 5.0, n_modes = 4}}

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 8
"""


def _validate(tmp_path: Path, std: float, capsys) -> tuple[int, str]:
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(dem=ROOT / "studies" / "data" / "terrain" / "flat.nc", std=std))
    code = main(["validate", str(path)])
    out = capsys.readouterr()
    return code, out.out + out.err


def test_a_field_that_leaves_the_valid_range_is_refused_with_how_much(tmp_path, capsys):
    code, text = _validate(tmp_path, 30.0, capsys)
    below = 100 * stats.norm.cdf((0.0 - 35.0) / 30.0)  # the field's pointwise normal
    assert code == 2
    assert "[parameters.friction_angle].field: a normal field of mean 35 and std 30" in text
    assert f"puts {below:.3g} % of its values below 0" in text and "Traceback" not in text


def test_a_field_inside_the_range_validates(tmp_path, capsys):
    code, text = _validate(tmp_path, 3.0, capsys)
    assert code == 0, text
