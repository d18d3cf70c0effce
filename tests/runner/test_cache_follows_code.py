"""The run cache follows the code: an edited plugin reruns everything, an unchanged one reuses all.

The plugin is a real package, built and installed by pip from a local directory (as a user's own
backend would be), and the study runs through the real ``uqmob`` command, once per edit, as a
user would run it.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from runner_helpers import ISHIGAMI_PARAMETERS, read_summary, run_cli, write_study

from uqmob.identity import clear_source_hashes, code_identity, source_hash

PYPROJECT = """
[build-system]
requires = ["setuptools>=77"]
build-backend = "setuptools.build_meta"

[project]
name = "uqmob-edit-probe"
version = "1.0.0"

[project.entry-points."uqmob.backends"]
edit-probe = "uqmob_edit_probe:Probe"
"""

MODEL = '''
from uqmob_analytic.ishigami import Ishigami

OFFSET = {offset}


class Probe(Ishigami):
    """Ishigami plus a constant: the constant stands for a changed equation."""

    name = "edit-probe"
    description = "Ishigami plus OFFSET (tests only)"

    def simulate(self, inputs, scenario):
        out = super().simulate(inputs, scenario)
        return out.assign(y=out["y"] + OFFSET)
'''

STUDY = (
    '[study]\nname = "probe"\nbackend = "edit-probe"\nseed = 2\n'
    + ISHIGAMI_PARAMETERS
    + '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 6\n'
    + '\n[[methods]]\nname = "pce"\nkind = "pce"\norder = 1\n'
)


def install(src: Path, site: Path, offset: float) -> None:
    """Write the plugin's source with ``offset`` and (re)install it from its directory with pip."""
    package = src / "uqmob_edit_probe"
    package.mkdir(parents=True, exist_ok=True)
    (src / "pyproject.toml").write_text(PYPROJECT)
    (package / "__init__.py").write_text(MODEL.format(offset=offset))
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation"]
    subprocess.run([*cmd, "--upgrade", "--target", str(site), str(src)], check=True, capture_output=True)


def run(study: Path, out: Path, site: Path, *flags: str) -> dict[str, int]:
    done = run_cli("run", study, "--out", out, "--no-report", "--quiet", *flags, site=site)
    assert done.returncode == 0, done.stderr
    summary = read_summary(out)
    return {name: m["reused_runs"] for name, m in summary["methods"].items()}


@pytest.mark.slow
def test_an_edited_plugin_reruns_everything_and_an_unchanged_one_reuses_everything(tmp_path: Path) -> None:
    src, site, out = tmp_path / "src", tmp_path / "site", tmp_path / "out"
    study = write_study(tmp_path, STUDY)
    install(src, site, offset=0.0)
    assert run(study, out, site) == {"mc": 0, "pce": 0}
    first = read_summary(out)["methods"]["mc"]["final"]["y"]["mean"]
    assert run(study, out, site) == {"mc": 6, "pce": 8}  # unchanged: every run reused
    assert run(study, out, site, "--fresh") == {"mc": 0, "pce": 0}  # --fresh ignores the cache

    install(src, site, offset=10.0)  # same name, same version, other equations
    assert run(study, out, site) == {"mc": 0, "pce": 0}
    # and the new numbers are the edited model's: the same design, every output 10 higher
    assert read_summary(out)["methods"]["mc"]["final"]["y"]["mean"] == pytest.approx(first + 10.0)


def test_a_module_on_the_path_is_identified_by_its_source(tmp_path: Path, monkeypatch) -> None:
    """Code no distribution installed (a module dropped on ``sys.path``) is keyed on its files."""
    (tmp_path / "loose_probe_model.py").write_text("REVISION = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    clear_source_hashes()
    import loose_probe_model

    before = code_identity(loose_probe_model)
    assert before.startswith("module loose_probe_model source ")
    assert code_identity(loose_probe_model) == before  # the same code, the same identity
    (tmp_path / "loose_probe_model.py").write_text("REVISION = 2\n")
    clear_source_hashes()  # a new process would hash the edited file anew
    assert code_identity(loose_probe_model) != before
    assert source_hash(["loose_probe_model"]) in code_identity(loose_probe_model)
    del sys.modules["loose_probe_model"]


def test_a_terrain_model_revision_and_code_key_the_rover_runs(monkeypatch) -> None:
    """The rover's terrain model enters its run context: its code identity and its ``revision``."""
    from uqmob.runner import study_run_context
    from uqmob.study import parse_study
    from uqmob_numpy_rover.backend import NumpyRover

    study = parse_study(
        textwrap.dedent(
            """
            [study]
            name = "tm"
            backend = "numpy-rover"
            seed = 1
            [parameters.cohesion]
            distribution = "uniform"
            lower = 70.0
            upper = 90.0
            [[methods]]
            name = "mc"
            kind = "monte-carlo"
            samples = 2
            """
        ),
        check_backend=False,
    )
    rover = NumpyRover()
    assert any(part.startswith("terrain model ishigami-wheel: uqmob ") for part in rover.code_identity())
    before = study_run_context(study, rover)
    monkeypatch.setattr(type(rover.model), "revision", "edited", raising=False)
    assert study_run_context(study, rover) != before
