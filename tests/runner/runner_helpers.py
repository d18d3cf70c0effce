"""Helpers of the runner tests: running the real CLI, writing studies, comparing summaries."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: Keys of summary.json that measure time or history, not results.
TIMING_KEYS = ("wall_time_s", "simulation_time_s", "reused_runs")

ISHIGAMI_PARAMETERS = "".join(
    f"""
[parameters.{name}]
distribution = "uniform"
lower = -3.141592653589793
upper = 3.141592653589793
"""
    for name in ("x1", "x2", "x3")
)


def cli_command(*args: str | Path) -> list[str]:
    return [sys.executable, "-m", "uqmob", *map(str, args)]


def cli_env(site: Path | None = None) -> dict[str, str]:
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(site), env.get("PYTHONPATH")]))
    # A plugin of another test suite that fails to import is skipped with a RuntimeWarning by the
    # registries (uqmob.registry, the terrain models'): not what these tests are about. Every
    # other RuntimeWarning (numpy's overflow or invalid value, say) stays visible in stderr.
    env["PYTHONWARNINGS"] = ",".join(
        f"ignore::RuntimeWarning:{module}" for module in ("uqmob.registry", "uqmob_terramechanics.registry")
    )
    return env


def run_cli(
    *args: str | Path, site: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    """Run the real ``uqmob`` command in a subprocess."""
    return subprocess.run(
        cli_command(*args), capture_output=True, text=True, env=cli_env(site), timeout=timeout, check=False
    )


def write_study(folder: Path, text: str, name: str = "study.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def results_only(summary: dict[str, Any]) -> dict[str, Any]:
    """summary.json without the keys that measure time or how much was cached."""
    summary = json.loads(json.dumps(summary))
    for method in summary["methods"].values():
        for key in TIMING_KEYS:
            method.pop(key)
    return summary


def read_summary(out: Path) -> dict[str, Any]:
    return json.loads((out / "summary.json").read_text())


def ishigami_study(
    name: str = "ish", backend: str = "ishigami", methods: Sequence[str] = (), extra: str = ""
) -> str:
    """A study of the Ishigami inputs on ``backend`` with the given ``[[methods]]`` blocks."""
    blocks = "".join(methods) or '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 40\n'
    return (
        f'[study]\nname = "{name}"\nbackend = "{backend}"\nseed = 11\n{extra}\n{ISHIGAMI_PARAMETERS}{blocks}'
    )
