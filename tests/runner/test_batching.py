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
