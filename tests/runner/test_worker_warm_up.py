"""Workers get ready while the runner warms the backend up, and the method's runs find them ready.

``test-recording`` (tests/runner/plugin) writes a file for every ``simulate`` call: the process,
its start and end, and its kind (a worker set-up's example run, a warm-up probe, a batch). Its
``warm_up`` in the runner's process waits until the workers have made their example runs, so
a warm-up that only ended once the workers were started afterwards would wait in vain; no test
reads a wall clock against a limit.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
from runner_helpers import ishigami_study

from uqmob.design_runs import DesignRuns, SimulateOnExecutor
from uqmob.executors import make_executor
from uqmob.memory_cache import MemoryRunCache
from uqmob.runner import run_study
from uqmob.study import parse_study

METHODS = ('\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 12\n',)


def recording_study(record_dir: Path, wait_for_workers: int) -> Any:
    extra = (
        f'[backend]\nrecord_dir = "{record_dir}"\nwait_for_workers = {wait_for_workers}\n'
        "[scenario]\nn_time = 3\n"
    )
    return parse_study(ishigami_study(backend="test-recording", methods=METHODS, extra=extra), "rec.toml")


def records(folder: Path) -> dict[str, list[dict[str, Any]]]:
    from uqmob_runner_testplugins.models import Recording

    backend = Recording(str(folder))
    return {kind: backend.records(kind) for kind in ("example", "probe", "batch", "main")}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["process", "dask"])
def test_every_worker_is_ready_before_the_first_batch(plugins, tmp_path, kind) -> None:
    serial_dir, parallel_dir = tmp_path / "serial", tmp_path / "parallel"
    serial_dir.mkdir()
    parallel_dir.mkdir()
    serial = run_study(recording_study(serial_dir, 0), None)
    with make_executor(kind, 2) as executor:
        parallel = run_study(recording_study(parallel_dir, 2), None, executor)
    seen = records(parallel_dir)
    (main,) = seen["main"]
    assert main["workers_ready"] == 2  # both workers made their example run during the warm-up
    example_pids = {r["pid"] for r in seen["example"]}
    batch_pids = {r["pid"] for r in seen["batch"]}
    assert len(example_pids) == 2 and main["main_pid"] not in example_pids | batch_pids
    assert batch_pids <= example_pids  # every batch ran in a worker that was set up
    assert max(r["end"] for r in seen["example"]) <= min(r["start"] for r in seen["batch"])
    assert sum(r["samples"] for r in seen["batch"]) == 12
    # and the results are the serial ones
    assert parallel.methods["mc"].runs["y"].equals(serial.methods["mc"].runs["y"])
    assert records(serial_dir)["example"] == []  # nothing to set up without workers


@pytest.mark.slow
def test_a_warm_up_runs_its_probes_on_the_workers(plugins, tmp_path) -> None:
    """A warm-up whose signature names ``simulate_many`` gets the executor's runs: the same
    outputs as its own ``simulate``, made in the worker processes."""
    with make_executor("process", 2) as executor:
        run_study(recording_study(tmp_path, 0), None, executor)
    seen = records(tmp_path)
    (main,) = seen["main"]
    assert main["probes_equal"] is True
    probe_pids = {r["pid"] for r in seen["probe"]}
    assert probe_pids and main["main_pid"] not in probe_pids
    # the probes of a backend without a preferred batch size: as a method's batches (7 probes: 7 of 1)
    assert sorted(r["samples"] for r in seen["probe"]) == [1] * 14


def test_simulate_many_gives_what_simulate_gives_in_order(plugins, tmp_path) -> None:
    study = recording_study(tmp_path, 0)
    runs = DesignRuns(study, cache=MemoryRunCache())
    many = SimulateOnExecutor(runs.executor, study.backend, runs.options_json, runs.backend_class, None)
    design = study.make_methods()["mc"].design(3)
    backend = study.make_backend()
    requests = [(design, {"n_time": 3}), (design.isel(sample=[4, 1]), {"n_time": 3, "a": 1.0})]
    got = many(requests)
    for out, (inputs, scenario) in zip(got, requests, strict=True):
        expected = backend.simulate(inputs, scenario)
        assert out["y"].equals(expected["y"]) and out["y_t"].equals(expected["y_t"])
    assert {r["pid"] for r in records(tmp_path)["batch"]} == {os.getpid()}  # serial: in this process


def test_the_warm_up_once_per_study_and_only_when_something_runs(plugins, tmp_path) -> None:
    study = recording_study(tmp_path, 0)
    runs = DesignRuns(study, cache=MemoryRunCache())
    design = study.make_methods()["mc"].design(3)
    first = runs.run(design)
    again = runs.run(design)
    assert len(records(tmp_path)["main"]) == 1
    assert first.reused == 0 and again.reused == 12 and again.warm_up_s == 0.0
    fresh = DesignRuns(study, cache=runs.cache)
    assert fresh.run(design).reused == 12 and not fresh.warmed_up  # all reused: no warm-up at all


def failing_setup() -> Any:
    """A worker set-up that raises (a backend a worker cannot build); a local class travels by value."""

    class FailingSetup:
        def __call__(self) -> None:
            raise RuntimeError("no such backend here")

    return FailingSetup()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["process", "dask"])
def test_a_failing_set_up_is_listed_and_the_workers_still_run(kind) -> None:
    with make_executor(kind, 2) as executor:
        problems = executor.prepare(failing_setup()).wait(120)
        assert len(problems) == 2 and all("RuntimeError: no such backend here" in p for p in problems)
        assert sorted(result for _, result in executor.map(abs, [-1, -2, -3])) == [1, 2, 3]


def test_a_serial_executor_has_nothing_to_prepare() -> None:
    with make_executor("serial") as executor:
        assert executor.prepare(failing_setup()).wait(1) == []  # never called: there are no workers
