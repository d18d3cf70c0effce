"""The map figure: paths and ellipses on a hillshade, soil classes and a field realisation overlaid."""

from __future__ import annotations

import numpy as np
import xarray as xr

from uqmob.ellipses import confidence_ellipses
from uqmob.report.figures import write
from uqmob.report.map_figure import MAP_FILE, map_figures, read_layers
from uqmob.store import ENGINE


def layers() -> xr.Dataset:
    x, y = np.linspace(0.0, 10.0, 51), np.linspace(-3.0, 3.0, 31)
    z = 0.3 * np.exp(-((x[None, :] - 5.0) ** 2 + y[:, None] ** 2) / 4.0)  # a mound
    soil = np.where(x[None, :] + 0.0 * y[:, None] > 6.0, 2.0, 1.0)
    return xr.Dataset(
        {
            "elevation": (("y", "x"), z, {"units": "m"}),
            "soil_class": (("y", "x"), soil, {"class_names": "1: lunar-simulant; 2: toyoura-sand"}),
            "cohesion": (("y", "x"), 800.0 + 50.0 * np.sin(x)[None, :] + 0.0 * y[:, None], {"units": "Pa"}),
        },
        coords={"x": x, "y": y},
    )


def paths() -> dict[str, tuple[xr.Dataset, xr.Dataset]]:
    t = np.linspace(0.0, 20.0, 41)
    mean = xr.Dataset({"x": ("time", 1.0 + 0.4 * t), "y": ("time", -0.02 * t)}, coords={"time": t})
    var = xr.DataArray(1e-6 + (0.005 * t) ** 2, dims="time", coords={"time": t})
    e = confidence_ellipses(mean["x"], mean["y"], 4.0 * var, var, 0.0 * var, probabilities=[0.95])
    return {"mc": (mean, e.isel(probability=0)), "pce": (mean + 0.05, e.isel(probability=0))}


def test_the_map_has_a_hillshade_the_soil_classes_each_path_and_the_field(tmp_path):
    (fig,) = map_figures(layers(), paths())
    panels = {ax.get_title(): ax for ax in fig.axes if ax.get_title()}
    terrain = panels["Paths on the terrain map"]
    (field,) = [ax for title, ax in panels.items() if title.startswith("Random field cohesion")]
    labels = [t.get_text() for t in terrain.get_legend().get_texts()]
    assert labels == [
        "soil 1: lunar-simulant (elsewhere)",  # the most common class is the background
        "soil 2: toyoura-sand",
        "mc: mean path, 95 % ellipses",
        "pce: mean path, 95 % ellipses",
    ]
    assert len(terrain.images) == 1  # the shaded elevation
    assert any(ax.get_ylabel() == "elevation [m]" for ax in fig.axes)  # and its colour bar
    # 6 ellipses per path, both paths, on both panels
    assert len(terrain.patches) == 12 and len(field.patches) == 12
    # the ellipses follow the path: the last one is centred on the path's end
    last = terrain.patches[5].center
    assert np.allclose(last, (1.0 + 0.4 * 20.0, -0.4))
    # framed on the paths: the path's end is in view, and the frame stays on the map
    (x0, x1), (y0, y1) = terrain.get_xlim(), terrain.get_ylim()
    assert x0 <= 9.0 <= x1 and x0 >= 0.0 and x1 <= 10.0 and -3.0 <= y0 < -0.4 < y1 <= 3.0
    png = write([fig], tmp_path, "map")[0]
    assert png.is_file() and png.with_suffix(".pdf").is_file()


def test_layers_are_read_from_the_study_folder_when_there(tmp_path):
    assert read_layers(tmp_path) is None
    (tmp_path / MAP_FILE).parent.mkdir()
    layers().to_netcdf(tmp_path / MAP_FILE, engine=ENGINE)
    back = read_layers(tmp_path)
    assert back is not None and float(back["elevation"].max()) == float(layers()["elevation"].max())


def test_a_map_without_soil_classes_or_fields_has_one_panel():
    only = layers()[["elevation"]]
    (fig,) = map_figures(only, paths())
    assert [ax.get_title() for ax in fig.axes if ax.get_title()] == ["Paths on the terrain map"]


def test_a_rover_study_on_a_map_stores_its_layers_and_they_draw(tmp_path):
    """numpy-rover's crater study: the heightmap and soil map as layers on one grid, then the figure."""
    from pathlib import Path

    import uqmob
    from uqmob.registry import load_backend
    from uqmob.study_map import write_map_layers

    root = Path(__file__).resolve().parents[2]
    study = uqmob.load_study(root / "studies" / "crater-wall-traverse.toml")
    backend = load_backend(study.backend, dict(study.backend_options))
    path = write_map_layers(backend, study.scenario, tmp_path)
    assert path == tmp_path / MAP_FILE
    stored = read_layers(tmp_path)
    assert stored is not None and {"elevation", "soil_class"} <= set(stored.data_vars)
    source = xr.open_dataset(root / "studies" / "data" / "terrain" / "crater.nc")
    # the crater's lowest point is its floor, as in the file the study names
    assert float(stored["elevation"].min()) == float(source["elevation"].min())
    assert set(np.unique(stored["soil_class"].values)) == {1, 2}
    assert stored["soil_class"].attrs["class_names"] == "1: lunar-simulant; 2: toyoura-sand"
    (fig,) = map_figures(stored, paths())
    assert fig.axes[0].get_legend() is not None
    # a plane has no map: nothing is written
    assert write_map_layers(backend, {"slope_deg": 10.0}, tmp_path / "plane") is None


def test_a_study_run_on_a_map_has_the_map_in_its_report(tmp_path):
    """End to end: uqmob.run stores the backend's map, the report draws the paths on it."""
    from pathlib import Path

    import uqmob

    root = Path(__file__).resolve().parents[2]
    study = {
        "study": {"name": "flat-map", "backend": "numpy-rover", "seed": 2},
        "scenario": {
            "soil": "lunar-simulant", "duration_s": 2.0, "output_interval_s": 1.0, "dt_s": 0.02,
            "terrain": {"type": "heightmap", "file": str(root / "studies" / "data" / "terrain" / "flat.nc")},
        },
        "parameters": {"cohesion": {"distribution": "normal", "mean": 8000.0, "std": 500.0}},
        "methods": [{"name": "mc", "kind": "monte-carlo", "samples": 4}],
    }  # fmt: skip
    uqmob.run(study, tmp_path)
    assert (tmp_path / MAP_FILE).is_file()
    report = (tmp_path / "report.md").read_text()
    assert "## Paths on the map" in report and (tmp_path / "figures" / "map.png").is_file()
    # and the study folder still reads back (the map is not taken for a method's file)
    assert uqmob.open_results(tmp_path).methods == ("mc",)
