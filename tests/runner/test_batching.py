"""How the runner cuts a method's runs into batches: by default, or as the backend prefers."""

from __future__ import annotations

from pathlib import Path

import pytest

from uqmob.runner import default_batch_size, run_study
from uqmob.study import parse_study

DEMO = Path(__file__).parents[2] / "studies" / "demo-lunar-quick.toml"


@pytest.mark.parametrize("n_runs", [1, 7, 64, 255, 256, 257, 500, 2049])
@pytest.mark.parametrize("preferred", [None, 1, 100, 256])
def test_batches_cover_the_runs_and_respect_the_preference(n_runs, preferred) -> None:
    size = default_batch_size(n_runs, preferred)
    batches = -(-n_runs // size)
    assert 1 <= size <= n_runs
    if preferred is not None:
        assert size <= preferred and batches == -(-n_runs // preferred)  # as few batches as allowed
        assert batches * size - n_runs < batches  # and as equal as possible


def test_a_vectorised_backend_gets_its_preferred_large_batches(tmp_path) -> None:
    """numpy-rover prefers 256 runs per batch: the demo's three methods run as one batch each."""
    study = parse_study(DEMO.read_text().replace("duration_s = 20.0", "duration_s = 0.5"), DEMO.name)
    run_study(study, tmp_path, report=False)
    assert len(list((tmp_path / "runs").glob("*.nc"))) == len(study.methods) == 3


@pytest.mark.parametrize("n_runs", [1, 2, 7, 12, 24, 100, 511, 512, 2000])
def test_without_a_preference_every_worker_of_a_small_pool_gets_work(n_runs) -> None:
    """About 8 batches of at most 64 runs, whatever the executor: a 12-run PCE is 6 batches of 2."""
    size = default_batch_size(n_runs)
    batches = -(-n_runs // size)
    assert size <= 64
    assert batches >= min(5, n_runs)  # about 8 (one size for all: 9 runs are 5 batches of 2), >= 4 workers
    assert batches * size - n_runs < batches  # as equal as possible
    assert default_batch_size(12) == 2 and default_batch_size(12, preferred=1) == 1


def test_a_one_sample_backend_runs_one_batch_per_run(tmp_path) -> None:
    """A backend declaring preferred_batch_size = 1 gets one run per batch (one cache file each)."""
    from uqmob.backend import OutputInfo, ParameterInfo, function_backend
    from uqmob.registry import register_backend, unregister_backend

    @function_backend("test-one-at-a-time", [ParameterInfo("a", "1", 0.0, "input")], {"y": OutputInfo("1")})
    def OneAtATime(params, scenario):
        return {"y": 2.0 * params["a"]}

    OneAtATime.preferred_batch_size = 1
    register_backend(OneAtATime)
    try:
        study = parse_study(
            '[study]\nname = "one"\nbackend = "test-one-at-a-time"\nseed = 1\n'
            '[parameters.a]\ndistribution = "uniform"\nlower = 0.0\nupper = 1.0\n'
            '[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 5\n',
            "one.toml",
        )
        run = run_study(study, tmp_path, report=False)
    finally:
        unregister_backend("test-one-at-a-time")
    assert len(list((tmp_path / "runs").glob("*.nc"))) == 5
    assert run.methods["mc"].runs["y"].values.tolist() == (2 * run.methods["mc"].design["a"]).values.tolist()
