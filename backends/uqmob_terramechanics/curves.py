"""Single-wheel curves for both paper soils: ``python -m uqmob_terramechanics.curves --out DIR``.

Each point is a wheel carrying a fixed vertical load (default: the paper rover's 13.4 kg over four
wheels under Earth gravity, 32.9 N) at its equilibrium sinkage ``F_z(h; s, beta) = W``
(:func:`~uqmob_terramechanics.sinkage.sinkage_for_load`), so the curves are what a single-wheel
test bed would measure. Written, for each soil and for both shipped terrain models:

- ``drawbar_pull_vs_slip``: F_x / W for slip 0 to 0.9 (slip angle 0);
- ``side_force_vs_slip_angle``: F_y / W for slip angle 0 to 30 deg (beta < 0, so F_y > 0; slip 0.2);
- ``sinkage_vs_load``: sinkage for loads 0 to 3 W (slip 0 and 0.5);
- ``torque_vs_slip``: T / (W r) for slip 0 to 0.9.

Each curve goes to ``DIR/<curve>.csv`` (long format, one row per point) and ``DIR/<curve>.png``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from uqmob.errors import UserInputError
from uqmob_terramechanics.protocol import Array, TerrainModel
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.sinkage import sinkage_for_load
from uqmob_terramechanics.soil import SOIL_PRESETS, get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL, Wheel

PAPER_WHEEL_LOAD = 13.4 * 9.81 / 4.0
"""The paper rover's static load per wheel [N]: 13.4 kg on four wheels, g = 9.81 m/s^2."""

MODELS = ("ishigami-wheel", "bekker-wong")
COLUMNS = (
    "soil",
    "model",
    "slip_ratio",
    "slip_angle_deg",
    "load_n",
    "sinkage_m",
    "fx_n",
    "fy_n",
    "fz_n",
    "torque_nm",
)


def curve_points(
    soil_name: str, model: TerrainModel, wheel: Wheel, load: float, points: int = 31
) -> dict[str, dict[str, Array]]:
    """The four curves of one soil and one model, each a dict of equal-length columns.

    Examples
    --------
    >>> from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
    >>> c = curve_points("toyoura-sand", IshigamiWheelModel(), PAPER_WHEEL, 30.0, points=4)
    >>> sorted(c)
    ['drawbar_pull_vs_slip', 'side_force_vs_slip_angle', 'sinkage_vs_load', 'torque_vs_slip']
    >>> c["drawbar_pull_vs_slip"]["slip_ratio"].tolist()
    [0.0, 0.3, 0.6, 0.9]
    """
    soil = get_soil(soil_name)
    slip = np.linspace(0.0, 0.9, points)
    beta_deg = np.linspace(0.0, 30.0, points)
    loads = np.linspace(0.0, 3.0 * load, points)

    def solve(w: npt.ArrayLike, s: npt.ArrayLike, beta_deg: npt.ArrayLike) -> dict[str, Array]:
        w, s, beta_deg = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (w, s, beta_deg)))
        sol = sinkage_for_load(w, soil, wheel, slip_ratio=s, slip_angle=-np.deg2rad(beta_deg), model=model)
        if not np.all(sol.converged | (w == 0.0)):
            raise UserInputError(f"{soil_name}: the wheel buries at some of the loads up to {w.max():g} N")
        f = sol.forces
        return {
            "slip_ratio": s.ravel(),
            "slip_angle_deg": beta_deg.ravel(),
            "load_n": w.ravel(),
            "sinkage_m": sol.sinkage.ravel(),
            "fx_n": f.fx.ravel(),
            "fy_n": f.fy.ravel(),
            "fz_n": f.fz.ravel(),
            "torque_nm": f.torque.ravel(),
        }

    by_slip = solve(load, slip, 0.0)
    return {
        "drawbar_pull_vs_slip": by_slip,
        "side_force_vs_slip_angle": solve(load, 0.2, beta_deg),
        "sinkage_vs_load": solve(loads[None, :], np.array([0.0, 0.5])[:, None], 0.0),
        "torque_vs_slip": by_slip,
    }


_PLOTS = {
    "drawbar_pull_vs_slip": ("slip_ratio", "slip ratio s [-]", "drawbar pull F_x / W [-]"),
    "side_force_vs_slip_angle": ("slip_angle_deg", "|slip angle| [deg] (beta < 0)", "side force F_y / W [-]"),
    "sinkage_vs_load": ("load_n", "vertical load W [N]", "sinkage h [mm]"),
    "torque_vs_slip": ("slip_ratio", "slip ratio s [-]", "resistive torque T / (W r) [-]"),
}


def _y(curve: str, points: dict[str, Array], radius: float) -> Array:
    load = points["load_n"]
    if curve == "drawbar_pull_vs_slip":
        return points["fx_n"] / load
    if curve == "side_force_vs_slip_angle":
        return points["fy_n"] / load
    if curve == "sinkage_vs_load":
        return points["sinkage_m"] * 1e3
    return points["torque_nm"] / (load * radius)


def write_curves(
    out: Path, wheel: Wheel = PAPER_WHEEL, load: float = PAPER_WHEEL_LOAD, points: int = 31
) -> list[Path]:
    """Compute every curve for both soils and both models; write the CSV and PNG files.

    Returns the paths written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    results = {
        (soil, model): curve_points(soil, load_terrain_model(model), wheel, load, points)
        for soil in SOIL_PRESETS
        for model in MODELS
    }
    written = []
    colours = {"lunar-simulant": "tab:blue", "toyoura-sand": "tab:orange"}
    for curve, (x_key, x_label, y_label) in _PLOTS.items():
        csv_path = out / f"{curve}.csv"
        with csv_path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(COLUMNS)
            for (soil, model), curves in results.items():
                pts = curves[curve]
                for i in range(pts["load_n"].size):
                    writer.writerow([soil, model, *(f"{pts[c][i]:.9g}" for c in COLUMNS[2:])])
        written.append(csv_path)

        fig, ax = plt.subplots(figsize=(5.0, 3.4), dpi=100)
        for (soil, model), curves in results.items():
            pts = curves[curve]
            style = "-" if model == "ishigami-wheel" else "--"
            groups = np.unique(pts["slip_ratio"]) if curve == "sinkage_vs_load" else [None]
            for g in groups:
                sel = np.ones(pts["load_n"].size, bool) if g is None else pts["slip_ratio"] == g
                label = f"{soil}, {model}" + ("" if g is None else f", s = {g:g}")
                if g is not None and g > 0:
                    style = ":" if model == "ishigami-wheel" else "-."
                x, y = pts[x_key][sel], _y(curve, {k: v[sel] for k, v in pts.items()}, wheel.radius)
                ax.plot(x, y, style, color=colours[soil], label=label, lw=1.4)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        ax.grid(alpha=0.3)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.legend(fontsize=6.5, loc="best")
        ax.set_title(
            f"{curve.replace('_', ' ')}: W = {load:.1f} N, r = {wheel.radius} m, b = {wheel.width} m",
            fontsize=8,
        )
        fig.tight_layout()
        png_path = out / f"{curve}.png"
        fig.savefig(png_path)
        plt.close(fig)
        written.append(png_path)
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write the single-wheel curves to ``--out``."""
    parser = argparse.ArgumentParser(
        prog="python -m uqmob_terramechanics.curves", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", type=Path, required=True, help="directory for the CSV and PNG files")
    parser.add_argument("--load", type=float, default=PAPER_WHEEL_LOAD, help="vertical load per wheel [N]")
    parser.add_argument("--radius", type=float, default=PAPER_WHEEL.radius, help="wheel radius [m]")
    parser.add_argument("--width", type=float, default=PAPER_WHEEL.width, help="wheel width [m]")
    parser.add_argument("--points", type=int, default=31, help="points per curve")
    args = parser.parse_args(argv)
    try:
        if not (args.load > 0 and np.isfinite(args.load)):
            raise UserInputError(f"--load = {args.load}: must be a positive number of newtons")
        if args.points < 2:
            raise UserInputError(f"--points = {args.points}: must be at least 2")
        paths = write_curves(args.out, Wheel(args.radius, args.width), args.load, args.points)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
