"""A study killed by SIGKILL mid-run and run again reuses its finished runs and ends the same."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest
from runner_helpers import (
    cli_command,
    cli_env,
    ishigami_study,
    read_summary,
    results_only,
    run_cli,
    write_study,
)

from uqmob.runner import run_study
from uqmob.study import load_study

METHODS = (
    '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 16\n',
    '\n[[methods]]\nname = "pce"\nkind = "pce"\norder = 2\n',
)
BATCH = 2


def _finished_batches(out):
    runs = out / "runs"
    return [p for p in runs.glob("*.nc") if not p.name.startswith(".tmp-")] if runs.is_dir() else []


@pytest.mark.slow
def test_killed_study_resumes_without_redoing_runs(plugins, tmp_path):
    study = write_study(
        tmp_path, ishigami_study(backend="test-slow", methods=METHODS, extra="[backend]\nsleep_s = 0.15\n")
    )
    out = tmp_path / "out"
    args = ("run", study, "--out", out, "--batch-size", BATCH, "--quiet", "--no-report")
    proc = subprocess.Popen(
        cli_command(*args), env=cli_env(plugins), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    deadline = time.monotonic() + 120
    while len(_finished_batches(out)) < 4 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "the study finished before it could be killed"
    finished = len(_finished_batches(out))
    assert 4 <= finished < (16 + 12) // BATCH  # killed mid-way: some batches done, not all
    assert not (out / "summary.json").exists()

    again = run_cli(*args, site=plugins)
    assert again.returncode == 0, again.stderr
    resumed = read_summary(out)
    reused = sum(m["reused_runs"] for m in resumed["methods"].values())
    assert reused >= BATCH * finished - BATCH  # at most the batch being written when killed is redone
    assert reused < 16 + 12
    assert f"{resumed['methods']['mc']['reused_runs']} reused" in again.stdout

    # the same study, never interrupted (in this process: the same code path as the CLI)
    fresh = tmp_path / "fresh"
    run_study(load_study(study), fresh, batch_size=BATCH, report=False)
    assert results_only(resumed) == results_only(read_summary(fresh))
    assert sum(m["reused_runs"] for m in read_summary(fresh)["methods"].values()) == 0
