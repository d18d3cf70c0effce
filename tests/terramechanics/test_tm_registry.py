"""Terrain models are found through the uqmob.terrain_models entry points."""

from __future__ import annotations

import pytest

from uqmob.errors import UserInputError
from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import TerrainModel, WheelState
from uqmob_terramechanics.registry import (
    TerrainModelNotFound,
    list_terrain_models,
    load_terrain_model,
    refresh_terrain_models,
)
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL


def test_both_shipped_models_are_registered_and_conform():
    refresh_terrain_models()
    models = list_terrain_models()
    assert models["ishigami-wheel"].cls is IshigamiWheelModel
    assert models["bekker-wong"].cls is BekkerWongWheelModel
    for name in ("ishigami-wheel", "bekker-wong"):
        model = load_terrain_model(name)
        assert isinstance(model, TerrainModel) and models[name].description
        f = model.forces(WheelState([0.0, 2e-3], 0.3, -0.1), get_soil("lunar-simulant"), PAPER_WHEEL)
        assert f.shape == (2,) and f.fz[0] == 0.0 and f.fz[1] > 0.0 and f.fy[1] > 0.0


def test_default_and_options():
    assert isinstance(load_terrain_model(), IshigamiWheelModel)
    assert load_terrain_model("ishigami-wheel", engine="numpy", nodes=4).nodes == 4


def test_unknown_name_and_bad_options():
    with pytest.raises(TerrainModelNotFound, match="did you mean 'bekker-wong'"):
        load_terrain_model("bekker-wang")
    with pytest.raises(UserInputError, match="unknown bekker-wong option 'nodes'"):
        load_terrain_model("bekker-wong", nodes=3)
