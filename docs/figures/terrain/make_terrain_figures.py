"""Figures of docs/terrain.md: each shipped map with a study's mean paths and 95 % ellipses on it.

Runs studies/crater-wall-traverse.toml and studies/dune-field-traverse.toml (numpy-rover; a few
minutes on two cores) into a scratch folder, stores each backend's map layers as the runner does
(``uqmob.study_map``) and draws them with the report's map figure (``uqmob.report.map_figure``).

    python docs/figures/terrain/make_terrain_figures.py [SCRATCH_DIR]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import uqmob
from uqmob.registry import load_backend
from uqmob.report.figures import write
from uqmob.report.map_figure import map_figures, read_layers
from uqmob.study_map import write_map_layers

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
STUDIES = ("crater-wall-traverse", "dune-field-traverse")


def main(scratch: Path) -> None:
    for name in STUDIES:
        study = uqmob.load_study(ROOT / "studies" / f"{name}.toml")
        out = scratch / name
        # a folder of an earlier run of this script is reused through the run cache
        results = uqmob.run(study, out, executor="serial", report=False)
        backend = load_backend(study.backend, dict(study.backend_options))
        write_map_layers(backend, study.scenario, out)
        layers = read_layers(out)
        assert layers is not None, name
        paths = {}
        for method in results.methods:
            result = results.result(method)
            paths[method] = (result.mean(), result.ellipses("x", "y", [0.95]).isel(probability=0))
        print(name, write(map_figures(layers, paths), HERE, name))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="terrain-figures-")))
