"""A backend's optional ``warm_up`` runs once, before the first batch, outside the method times."""

from __future__ import annotations

from runner_helpers import ishigami_study

from uqmob.runner import run_study, warm_up_backend
from uqmob.study import parse_study


def _warming_class():
    from uqmob_runner_testplugins.models import WarmingIshigami

    return WarmingIshigami


def test_warm_up_runs_once_before_the_first_batch_and_is_not_timed(plugins, tmp_path):
    methods = (
        '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 40\n',
        '\n[[methods]]\nname = "lhs"\nkind = "latin-hypercube"\nsamples = 20\n',
    )
    text = ishigami_study(backend="test-warm", methods=methods, extra="[backend]\nwarm_up_s = 3.0\n")
    study = parse_study(text, "w.toml")
    calls = _warming_class().calls
    calls.clear()
    run = run_study(study, tmp_path / "out", report=False)
    assert len(calls) == 1  # once for the whole study, not per method or batch
    assert calls[0] == dict(study.scenario)
    assert run.methods["mc"].wall_time_s < 3.0  # its 3 s are not the first method's
    run_study(study, tmp_path / "out", report=False)  # every run reused: nothing to warm up for
    assert len(calls) == 1


def test_a_slow_warm_up_says_what_it_does(plugins):
    notes: list[str] = []

    class Progress:
        def note(self, text: str) -> None:
            notes.append(text)

    seconds = warm_up_backend(_warming_class()(), {}, Progress())
    assert seconds >= 0.5 and notes == []  # quicker than the 2 s after which it speaks
    from uqmob import runner

    original = runner.WARM_UP_NOTE_AFTER_S
    runner.WARM_UP_NOTE_AFTER_S = 0.1
    try:
        warm_up_backend(_warming_class()(), {}, Progress())
    finally:
        runner.WARM_UP_NOTE_AFTER_S = original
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
