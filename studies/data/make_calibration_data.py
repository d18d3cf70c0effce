"""Make studies/data/calibration/case-a-observed.csv: SYNTHETIC observations for the calibration example.

The rover of studies/calibrate-case-a.toml is simulated (numpy-rover, default options) at known soil
values, cohesion 8600 Pa and friction angle 34.0 deg (inside the prior, away from its mean), and its
path x, y is sampled every 2 s from 2 s to 30 s with independent Gaussian noise of 1 cm added
(numpy seed 20261221). Run from the repository root:
``.venv/bin/python studies/data/make_calibration_data.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from uqmob.registry import load_backend
from uqmob.study import load_study

TRUTH = {"cohesion": 8600.0, "friction_angle": 34.0}
NOISE_M = 0.01
TIMES = np.arange(2.0, 30.0 + 1e-9, 2.0)
HERE = Path(__file__).parent


def observed() -> xr.Dataset:
    study = load_study(HERE.parent / "calibrate-case-a.toml")
    backend = load_backend(study.backend, dict(study.backend_options))
    inputs = xr.Dataset({name: ("sample", [value]) for name, value in TRUTH.items()})
    path = backend.simulate(inputs, dict(study.scenario)).isel(sample=0)
    rng = np.random.default_rng(20261221)
    return xr.Dataset(
        {
            n: ("time", path[n].interp(time=TIMES).values + NOISE_M * rng.standard_normal(TIMES.size))
            for n in ("x", "y")
        },
        coords={"time": TIMES},
    )


def main() -> None:
    data = observed()
    out = HERE / "calibration" / "case-a-observed.csv"
    out.parent.mkdir(exist_ok=True)
    lines = ["time,x [m],y [m]"] + [
        f"{t:.1f},{x:.4f},{y:.4f}" for t, x, y in zip(TIMES, data["x"].values, data["y"].values, strict=True)
    ]
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
