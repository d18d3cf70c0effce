"""Figures and numbers of docs/rover.md: one traverse on each soil, and the step-size study.

Usage: ``.venv/bin/python docs/figures/rover/make_figures.py`` (about a minute). Writes
``traverse_<soil>.png``, ``step_size.png`` and ``numbers.json`` next to this file.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from uqmob_numpy_rover.backend import NumpyRover

HERE = Path(__file__).parent
PAPER = {"slope_deg": 10.0, "wheel_speed_rad_s": 0.3, "duration_s": 60.0, "output_interval_s": 0.5}
SOILS = ("lunar-simulant", "toyoura-sand")
STEPS = (0.04, 0.02, 0.01, 0.005)


def traverse(rover: NumpyRover, soil: str) -> xr.Dataset:
    nominal = rover.parameters({"soil": soil})
    inputs = xr.Dataset({k: ("sample", [nominal[k].nominal]) for k in ("cohesion", "friction_angle")})
    return rover.simulate(inputs, {**PAPER, "soil": soil}).isel(sample=0)


def plot_traverse(out: xr.Dataset, soil: str) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(8, 5.5), constrained_layout=True)
    t = out["time"].values
    axes[0, 0].plot(out["x"], out["y"], color="k")
    axes[0, 0].set(xlabel="x [m]", ylabel="y (uphill) [m]", title="path of the centre of mass")
    axes[0, 0].set_aspect("equal")
    axes[0, 1].plot(t, out["roll"], label="roll")
    axes[0, 1].plot(t, out["pitch"], label="pitch")
    axes[0, 1].plot(t, out["yaw"], label="yaw")
    axes[0, 1].set(xlabel="time [s]", ylabel="[deg]", title="attitude")
    axes[0, 1].legend(frameon=False)
    for wheel in out["wheel"].values:
        axes[1, 0].plot(t, out["slip_ratio"].sel(wheel=wheel), label=str(wheel).replace("_", " "))
        axes[1, 1].plot(t, out["slip_angle"].sel(wheel=wheel))
    axes[1, 0].set(xlabel="time [s]", ylabel="slip ratio [1]", title="slip ratio", ylim=(0, 1))
    axes[1, 0].legend(frameon=False, fontsize=8)
    axes[1, 1].set(xlabel="time [s]", ylabel="slip angle [deg]", title="slip angle")
    fig.suptitle(f"{soil}, 10 deg side slope, wheels at 0.3 rad/s (nominal soil)")
    fig.savefig(HERE / f"traverse_{soil}.png", dpi=80)
    plt.close(fig)


def step_size_study(rover: NumpyRover) -> dict[str, list[float]]:
    inputs = xr.Dataset({"cohesion": ("sample", [8000.0])})
    finals = []
    for dt in STEPS:
        out = rover.simulate(inputs, {**PAPER, "dt_s": dt, "output_interval_s": 1.0}).isel(sample=0, time=-1)
        finals.append([float(out["x"]), float(out["y"]), float(out["yaw"])])
    return {"dt_s": list(STEPS), "final_x_y_yaw": finals}


def plot_step_size(study: dict[str, list[float]]) -> None:
    dt = np.array(study["dt_s"])
    xy = np.array(study["final_x_y_yaw"])[:, :2]
    change = np.hypot(*(xy[:-1] - xy[1:]).T) * 1000.0  # moving from dt to dt/2
    fig, ax = plt.subplots(figsize=(4.5, 3.2), constrained_layout=True)
    ax.loglog(dt[:-1], change, "o-", color="k", label="|final position(dt) - final position(dt/2)|")
    ax.loglog(dt[:-1], change[0] * dt[:-1] / dt[0], ":", color="grey", label="first order")
    ax.axhline(1.0, color="tab:red", lw=0.8)
    ax.set(xlabel="dt [s]", ylabel="change [mm]", title="step-size study, 60 s lunar traverse")
    ax.legend(frameon=False, fontsize=7)
    fig.savefig(HERE / "step_size.png", dpi=80)
    plt.close(fig)


def main() -> None:
    rover = NumpyRover()
    numbers: dict[str, object] = {}
    for soil in SOILS:
        out = traverse(rover, soil)
        plot_traverse(out, soil)
        end = out.isel(time=-1)
        numbers[soil] = {
            "x": float(end["x"]),
            "y": float(end["y"]),
            "roll_deg": float(end["roll"]),
            "yaw_deg": float(end["yaw"]),
            "slip_ratio_front_left": float(end["slip_ratio"].sel(wheel="front_left")),
            "slip_angle_front_left_deg": float(end["slip_angle"].sel(wheel="front_left")),
            "sinkage_mm": (1000 * end["sinkage"]).values.round(3).tolist(),
            "status": str(end["status"].values),
        }
    study = step_size_study(rover)
    plot_step_size(study)
    numbers["step_size"] = study
    (HERE / "numbers.json").write_text(json.dumps(numbers, indent=2) + "\n")
    print(json.dumps(numbers, indent=2))


if __name__ == "__main__":
    main()
