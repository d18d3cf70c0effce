"""A third party's backend, installed by pip into a site directory, is discovered like ours."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest

from uqmob.errors import BackendNotFound
from uqmob.registry import get_backend_class, list_backends, load_backend, refresh_backends
from uqmob.testing import check_backend

PLUGIN = "uqmob_thirdparty_demo"

PYPROJECT = f"""
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "{PLUGIN.replace("_", "-")}"
version = "1.2.3"

[project.entry-points."uqmob.backends"]
cubic = "{PLUGIN}.models:Cubic"
broken-model = "{PLUGIN}.broken:Broken"
ishigami = "{PLUGIN}.models:Cubic"
"""

MODELS = """
from uqmob.backend import OutputInfo, ParameterInfo, ScenarioKey, function_backend


@function_backend(
    "cubic",
    [ParameterInfo("a", "m", 1.0, "coefficient"), ParameterInfo("b", "m", 2.0, "offset")],
    {"y": OutputInfo("m"), "y_t": OutputInfo("m", dims=("time",))},
    description="a cubic in a plus b, with a short time series",
    scenario_keys=[ScenarioKey("gain", "multiplies y", 1.0)],
)
def Cubic(params, scenario):
    y = scenario["gain"] * params["a"] ** 3 + params["b"]
    return {"y": y, "y_t": [0.0, y, 2 * y]}
"""


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Build and install the plugin with pip into an isolated site directory (a real install)."""
    src = tmp_path_factory.mktemp("plugin_src")
    pkg = src / PLUGIN
    pkg.mkdir()
    (src / "pyproject.toml").write_text(PYPROJECT)
    (pkg / "__init__.py").write_text("")
    (pkg / "models.py").write_text(textwrap.dedent(MODELS))
    (pkg / "broken.py").write_text("raise ImportError('this plugin is deliberately broken')\n")
    site = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "--target", str(site), str(src)], check=True, capture_output=True)
    return site


@pytest.fixture
def with_plugin(plugin_site: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.syspath_prepend(str(plugin_site))
    refresh_backends()
    yield
    refresh_backends()
    for name in [m for m in sys.modules if m.startswith(PLUGIN)]:
        del sys.modules[name]


def _discover_quietly() -> tuple[dict, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = dict(list_backends())
    return found, [str(w.message) for w in caught]


def test_installed_plugin_is_discovered_and_conforms(with_plugin: None) -> None:
    found, _ = _discover_quietly()
    assert "cubic" in found
    assert found["cubic"].distribution == "uqmob-thirdparty-demo 1.2.3"
    assert found["cubic"].description.startswith("a cubic")
    check_backend(load_backend("cubic"))


def test_broken_plugin_is_reported_and_skipped(with_plugin: None) -> None:
    found, messages = _discover_quietly()
    assert "broken-model" not in found
    assert {"cubic", "ishigami"} <= set(found)  # the others still load
    broken = [m for m in messages if "broken-model" in m]
    assert len(broken) == 1 and "deliberately broken" in broken[0] and "skipped" in broken[0]


def test_duplicate_names_warn_and_name_every_provider(with_plugin: None) -> None:
    _, messages = _discover_quietly()
    dup = [m for m in messages if "'ishigami'" in m and "more than once" in m]
    assert len(dup) == 1
    assert "uqmob_analytic.ishigami:Ishigami" in dup[0] and f"{PLUGIN}.models:Cubic" in dup[0]


def test_discovery_is_cached_until_refreshed(plugin_site: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    refresh_backends()
    assert "cubic" not in list_backends()
    monkeypatch.syspath_prepend(str(plugin_site))
    assert "cubic" not in list_backends()  # cached
    refresh_backends()
    found, _ = _discover_quietly()
    assert "cubic" in found
    refresh_backends()


def test_unknown_backend_lists_installed_with_suggestion() -> None:
    with pytest.raises(BackendNotFound) as info:
        get_backend_class("numpy-rovr")
    message = str(info.value)
    assert "'numpy-rovr'" in message and "did you mean 'numpy-rover'" in message
    assert "ishigami" in message


def test_looking_up_one_backend_imports_no_other_plugin() -> None:
    code = (
        "import sys; from uqmob.registry import backend_names, load_backend; "
        "names = backend_names(); load_backend('ishigami'); "
        "print(sorted(names), 'uqmob_bullet_rover' in sys.modules, 'pybullet' in sys.modules, "
        "'uqmob_numpy_rover' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "'bullet-rover'" in out and "'numpy-rover'" in out
    assert out.strip().endswith("False False False")
