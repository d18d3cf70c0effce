"""The single-wheel curves command writes consistent CSV and PNG files."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from uqmob_terramechanics.curves import COLUMNS, PAPER_WHEEL_LOAD, main


def read(path):
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return rows


@pytest.mark.slow
def test_curves_command_writes_every_curve(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--points", "4"]) == 0
    names = ["drawbar_pull_vs_slip", "side_force_vs_slip_angle", "sinkage_vs_load", "torque_vs_slip"]
    for name in names:
        assert (tmp_path / f"{name}.png").stat().st_size > 5000
        rows = read(tmp_path / f"{name}.csv")
        assert tuple(rows[0]) == COLUMNS
        assert {r["soil"] for r in rows} == {"lunar-simulant", "toyoura-sand"}
        assert {r["model"] for r in rows} == {"ishigami-wheel", "bekker-wong"}
    assert str(tmp_path / "torque_vs_slip.png") in capsys.readouterr().out
    for soil in ("lunar-simulant", "toyoura-sand"):
        rows = [r for r in read(tmp_path / "drawbar_pull_vs_slip.csv") if r["soil"] == soil]
        rows = [r for r in rows if r["model"] == "ishigami-wheel"]
        fx = np.array([float(r["fx_n"]) for r in rows])
        fz = np.array([float(r["fz_n"]) for r in rows])
        np.testing.assert_allclose(fz, PAPER_WHEEL_LOAD, rtol=1e-6)  # each point carries the load
        assert fx[0] < 0.0 and np.all(np.diff(fx) > 0.0)
        side = [r for r in read(tmp_path / "side_force_vs_slip_angle.csv") if r["soil"] == soil]
        fy = np.array([float(r["fy_n"]) for r in side if r["model"] == "ishigami-wheel"])
        assert fy[0] == 0.0 and np.all(fy[1:] > 0.0)


def test_bad_arguments_exit_with_a_message(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--load", "-3"]) == 2
    assert "--load" in capsys.readouterr().err
    assert main(["--out", str(tmp_path), "--radius", "0"]) == 2
    assert "radius" in capsys.readouterr().err
