"""Fixtures of the runner tests: the test backends, installed by pip into a site directory."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from uqmob.registry import refresh_backends

PLUGIN_SRC = Path(__file__).parent / "plugin"
PLUGIN = "uqmob_runner_testplugins"


@pytest.fixture(scope="session")
def plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The test backends, built and installed with pip into a site directory of their own.

    A site directory (on ``PYTHONPATH`` for subprocesses and workers) rather than the shared
    virtualenv, so other test suites never discover these deliberately odd backends.
    """
    src = tmp_path_factory.mktemp("plugin_src")
    shutil.copytree(
        PLUGIN_SRC, src, dirs_exist_ok=True, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info")
    )
    site = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "--target", str(site), str(src)], check=True, capture_output=True)
    return site


@pytest.fixture
def plugins(plugin_site: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """The test backends discoverable in this process and in the workers it starts."""
    monkeypatch.syspath_prepend(str(plugin_site))
    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join(filter(None, [str(plugin_site), os.environ.get("PYTHONPATH")]))
    )
    refresh_backends()
    yield plugin_site
    refresh_backends()
    for name in [m for m in sys.modules if m.startswith(PLUGIN)]:
        del sys.modules[name]
