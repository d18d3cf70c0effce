"""The backend-swap study pair runs end to end and `uqmob compare` sets the two backends side by side."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pandas as pd
import pytest
import tomli_w

from uqmob.cli import main
from uqmob.executors import make_executor
from uqmob.runner import run_study
from uqmob.study import parse_study

STUDIES = Path(__file__).parents[2] / "studies"


def short_version(name: str) -> str:
    """The shipped study with a 3 s traverse, so both backends run it in seconds."""
    data = tomllib.loads((STUDIES / name).read_text())
    data["scenario"]["duration_s"] = 3.0
    data["scenario"]["output_interval_s"] = 0.5
    for method in data["methods"]:
        if method["kind"] != "pce":
            method["samples"] = 8
    return tomli_w.dumps(data)


@pytest.mark.slow
def test_swap_pair_runs_and_compares(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dirs = []
    with make_executor("process", workers=2) as executor:
        for name in ("swap-numpy-rover.toml", "swap-bullet-rover.toml"):
            study = parse_study(short_version(name), source=name, base_dir=STUDIES)
            out = tmp_path / name.removesuffix(".toml")
            run = run_study(study, out, executor, report=True)
            assert all(m.failed_runs == 0 for m in run.methods.values())
            assert (out / "summary.json").exists() and (out / "report.md").exists()
            dirs.append(out)
    assert main(["compare", *map(str, dirs), "--out", str(tmp_path / "cmp")]) == 0
    report = (tmp_path / "cmp" / "compare.md").read_text()
    assert "swap-numpy-rover (numpy-rover)" in report and "swap-bullet-rover (bullet-rover)" in report
    assert (tmp_path / "cmp" / "figures" / "compare_paths.png").stat().st_size > 10_000
    position = pd.read_csv(tmp_path / "cmp" / "tables" / "compare_final_position.csv")
    assert set(position["method"]) == {"lhs", "srsm"}
    bullet = position[position["study"].str.contains("bullet")]
    # The same designs (same seed and method names) on two engines: the same mean path within 2 cm
    assert (bullet["distance to first [m]"] < 0.02).all()
    assert (bullet["distance to first [m]"] > 0.0).all()  # two engines, not one result twice
    stats = pd.read_csv(tmp_path / "cmp" / "tables" / "compare_final_statistics.csv")
    assert {"x", "y", "roll", "yaw"} <= set(stats["output"])
    units = dict(zip(stats["output"], stats["units"].fillna(""), strict=True))
    assert units["x"] == "m" and units["yaw"] == "deg"


def test_compare_needs_two_result_folders(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", str(tmp_path), "--out", str(tmp_path / "cmp")]) == 2
    assert "at least two result folders" in capsys.readouterr().err
    assert main(["compare", str(tmp_path), str(tmp_path), "--out", str(tmp_path / "cmp")]) == 2
    err = capsys.readouterr().err
    assert "no study results here" in err and "Traceback" not in err
