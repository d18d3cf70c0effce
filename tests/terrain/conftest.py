"""Shared paths of the shipped terrain data."""

from __future__ import annotations

from pathlib import Path

import pytest

DATA = Path(__file__).parents[2] / "studies" / "data" / "terrain"


@pytest.fixture
def data_dir() -> Path:
    return DATA
