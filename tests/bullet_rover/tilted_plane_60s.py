"""The must-show check of issue 16 at its full length, run by hand (4 x 60 s of Bullet, ~1 minute).

The 10 deg tilted-plane heightmap against the planar slope it samples, 60 s on both paper soils:
the final positions must agree within 1 mm. The suite runs the same comparison over 10 s
(``test_bullet_terrain.py``); this script is the 60 s one, whose numbers docs/rover.md quotes::

    .venv/bin/python tests/bullet_rover/tilted_plane_60s.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

from uqmob_bullet_rover.backend import BulletRover

TILTED = Path(__file__).parents[2] / "studies" / "data" / "terrain" / "tilted-plane-10deg.nc"


def main() -> int:
    rover = BulletRover()
    inputs = xr.Dataset({"cohesion": ("sample", [8000.0])})
    worst = 0.0
    for soil in ("lunar-simulant", "toyoura-sand"):
        scenario = {"soil": soil, "duration_s": 60.0, "dt_s": 0.02}
        begin = time.perf_counter()
        plane = rover.simulate(inputs, scenario)
        middle = time.perf_counter()
        tilted = rover.simulate(inputs, {**scenario, "terrain": {"type": "heightmap", "file": str(TILTED)}})
        end = time.perf_counter()
        final = np.array([float(tilted[v][0, -1] - plane[v][0, -1]) for v in ("x", "y", "z")])
        path = float(np.hypot(tilted["x"] - plane["x"], tilted["y"] - plane["y"]).max())
        worst = max(worst, float(np.linalg.norm(final)))
        print(
            f"{soil}: status {plane['status'].values[0]} / {tilted['status'].values[0]}; final position "
            f"({float(plane['x'][0, -1]):.4f}, {float(plane['y'][0, -1]):.4f}) m, heightmap - plane "
            f"{np.linalg.norm(final):.3g} m (path max {path:.3g} m); wall time plane {middle - begin:.1f} s, "
            f"heightmap {end - middle:.1f} s"
        )
    print(f"largest final-position difference {worst:.3g} m (must be < 1e-3)")
    return 0 if worst < 1e-3 else 1


if __name__ == "__main__":
    sys.exit(main())
