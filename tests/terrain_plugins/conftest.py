"""Fixtures of the terrain-plugin tests: two terrain models installed by pip, as a third party's are."""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from uqmob_terramechanics.registry import refresh_terrain_models

PLUGIN_SRC = Path(__file__).parent / "plugin"
PLUGIN = "uqmob_terrain_testplugins"


@pytest.fixture(scope="session")
def terrain_plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The test terrain models, built and installed with pip into a site directory of their own.

    A site directory rather than the shared virtualenv, so no other test suite discovers them.
    """
    src = tmp_path_factory.mktemp("terrain_plugin_src")
    shutil.copytree(
        PLUGIN_SRC, src, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
    )
    site = tmp_path_factory.mktemp("terrain_site")
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "--target", str(site), str(src)], check=True, capture_output=True)
    return site


@pytest.fixture(scope="module")
def terrain_plugins(terrain_plugin_site: Path) -> Iterator[Path]:
    """The test terrain models discoverable in this process (for the tests of one module)."""
    sys.path.insert(0, str(terrain_plugin_site))
    refresh_terrain_models()
    yield terrain_plugin_site
    sys.path.remove(str(terrain_plugin_site))
    refresh_terrain_models()
    for name in [m for m in sys.modules if m.startswith(PLUGIN)]:
        del sys.modules[name]
