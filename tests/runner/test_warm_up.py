"""A backend's optional ``warm_up`` runs once, before the first batch, outside the method times."""

from __future__ import annotations

import threading

import pytest
from runner_helpers import ishigami_study

from uqmob.runner import run_study, warm_up_backend
from uqmob.study import parse_study


def _warming_class():
    from uqmob_runner_testplugins.models import WarmingIshigami

    return WarmingIshigami


class FakeClock:
    """A clock only the warm-up's sleep advances: the runner's timings read it, no wall clock."""

    def __init__(self) -> None:
        self.now = 0.0

    def perf_counter(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        if seconds < 0:
            raise ValueError("sleep length must be non-negative")
        self.now += seconds


def test_warm_up_runs_once_before_the_first_batch_and_is_not_timed(plugins, tmp_path, monkeypatch):
    methods = (
        '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 40\n',
        '\n[[methods]]\nname = "lhs"\nkind = "latin-hypercube"\nsamples = 20\n',
    )
    text = ishigami_study(backend="test-warm", methods=methods, extra="[backend]\nwarm_up_s = 3.0\n")
    study = parse_study(text, "w.toml")
    calls = _warming_class().calls
    calls.clear()
    clock = FakeClock()
    from uqmob_runner_testplugins import models

    from uqmob import runner

    monkeypatch.setattr(runner.time, "perf_counter", clock.perf_counter)  # the runner's timings
    monkeypatch.setattr(models.time, "sleep", clock.sleep)  # the warm-up's 3 s, on that clock
    run = run_study(study, tmp_path / "out", report=False)
    assert len(calls) == 1  # once for the whole study, not per method or batch
    assert calls[0] == dict(study.scenario)
    assert clock.now == 3.0  # the warm-up ran (and only it moved the clock)...
    assert run.methods["mc"].wall_time_s == 0.0  # ...outside the first method's time
    monkeypatch.undo()
    run_study(study, tmp_path / "out", report=False)  # every run reused: nothing to warm up for
    assert len(calls) == 1


def test_a_slow_warm_up_says_what_it_does(plugins, monkeypatch):
    notes: list[str] = []

    class Progress:
        def note(self, text: str) -> None:
            notes.append(text)

    quick = _warming_class()(warm_up_s=0.0)
    assert warm_up_backend(quick, {}, Progress()) >= 0.0 and notes == []  # done before it speaks
    from uqmob import design_runs

    class Slow:
        """A warm-up that lasts until the note is out: no race between a sleep and the timer."""

        name = "test-warm"

        def warm_up(self, scenario: dict) -> None:
            assert spoken.wait(timeout=60), "the note never came"

    spoken = threading.Event()

    class Listening(Progress):
        def note(self, text: str) -> None:
            super().note(text)
            spoken.set()

    monkeypatch.setattr(design_runs, "WARM_UP_NOTE_AFTER_S", 0.01)
    warm_up_backend(Slow(), {}, Listening())
    assert notes == [
        "preparing test-warm (compiling its kernels on first use; not counted in the method times)"
    ]
    assert warm_up_backend(object(), {}, Progress()) == 0.0  # no warm_up: nothing to do


def test_a_failing_warm_up_is_noted_and_the_study_runs(plugins, tmp_path):
    notes: list[str] = []

    class Progress:
        def note(self, text: str) -> None:
            notes.append(text)

        def start_method(self, name: str, total: int, reused: int) -> None: ...

        def advance(self, runs: int) -> None: ...

        def end_method(self, name: str) -> None: ...

    text = ishigami_study(backend="test-warm", extra="[backend]\nwarm_up_s = -1.0\n")  # sleep(-1) raises
    run = run_study(parse_study(text, "w.toml"), tmp_path / "out", progress=Progress(), report=False)
    assert run.methods["mc"].result.n_failed == 0
    assert notes == [
        "test-warm: warm-up failed (ValueError: sleep length must be non-negative); running without it"
    ]


def test_what_the_warm_up_chose_is_sent_with_every_batch(tmp_path):
    """A warm-up that chooses a scenario value (a rover's dt_s = "auto" step) hands it to the batches,
    so worker processes run with it instead of each choosing again."""
    import numpy as np

    from uqmob.backend import OutputInfo, ParameterInfo, ScenarioKey, function_backend
    from uqmob.registry import register_backend, unregister_backend

    @function_backend(
        "test-chooser",
        [ParameterInfo("a", "1", 0.0, "input")],
        {"y": OutputInfo("1")},
        scenario_keys=[ScenarioKey("step", "a step, or 'auto'", "auto")],
    )
    def Chooser(params, scenario):
        if scenario["step"] == "auto":
            raise ValueError("the step was chosen again")  # what a worker without the choice does
        return {"y": params["a"] * scenario["step"]}

    Chooser.warm_up = lambda self, scenario: {"step": 0.5, "not_a_scenario_key": 1}
    register_backend(Chooser)
    try:
        study = parse_study(
            '[study]\nname = "c"\nbackend = "test-chooser"\nseed = 1\n'
            '[parameters.a]\ndistribution = "uniform"\nlower = 0.0\nupper = 1.0\n'
            '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 4\n',
            "c.toml",
        )
        run = run_study(study, tmp_path, report=False)
    finally:
        unregister_backend("test-chooser")
    mc = run.methods["mc"]
    assert mc.failed_runs == 0
    np.testing.assert_array_equal(mc.runs["y"].values, 0.5 * mc.design["a"].values)


def test_a_warm_up_that_finds_the_study_cannot_run_stops_it(tmp_path):
    """A UserInputError from the warm-up (a rover whose step search found no converged step) is
    the study's error, not a note: nothing runs."""
    from uqmob.backend import OutputInfo, ParameterInfo, function_backend
    from uqmob.errors import ScenarioError
    from uqmob.registry import register_backend, unregister_backend

    @function_backend("test-unrunnable", [ParameterInfo("a", "1", 0.0, "input")], {"y": OutputInfo("1")})
    def Unrunnable(params, scenario):
        raise AssertionError("no batch may run")

    def refuse(self, scenario):
        raise ScenarioError("scenario dt_s = 'auto': no step converged down to 0.0001 s")

    Unrunnable.warm_up = refuse
    register_backend(Unrunnable)
    try:
        study = parse_study(
            '[study]\nname = "u"\nbackend = "test-unrunnable"\nseed = 1\n'
            '[parameters.a]\ndistribution = "uniform"\nlower = 0.0\nupper = 1.0\n'
            '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 4\n',
            "u.toml",
        )
        with pytest.raises(ScenarioError, match="no step converged"):
            run_study(study, tmp_path, report=False)
    finally:
        unregister_backend("test-unrunnable")
