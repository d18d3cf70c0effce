"""The run cache holds a bounded amount of batch outputs in memory, whatever the study's size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from uqmob.store import RunCache


def _batch(first: int, n: int, n_time: int = 500) -> xr.Dataset:
    values = np.arange(first, first + n, dtype=float)[:, None] + np.zeros(n_time)[None, :]
    return xr.Dataset(
        {"y": (("sample", "time"), values, {"units": "m"}), "status": ("sample", ["ok"] * n)},
        coords={"time": np.arange(n_time, dtype=float)},
    )


def test_gathering_every_batch_keeps_only_a_budget_loaded(tmp_path: Path) -> None:
    batch_bytes = _batch(0, 10).nbytes  # about 40 kB of outputs each
    cache = RunCache(tmp_path, max_loaded_bytes=3 * batch_bytes)
    keys = [f"k{i}" for i in range(100)]
    for b in range(10):
        cache.put(keys[10 * b : 10 * b + 10], _batch(10 * b, 10), compute_time_s=1.0)
    reopened = RunCache(tmp_path, max_loaded_bytes=3 * batch_bytes)
    assert reopened.available(keys) == set(keys)  # the index reads keys and status only...
    assert reopened.loaded_bytes == 0  # ...not the outputs
    runs = reopened.gather(keys[::-1])  # every batch, in another order
    np.testing.assert_array_equal(runs["y"].isel(time=-1).values, np.arange(99, -1, -1, dtype=float))
    assert 0 < reopened.loaded_bytes <= 3.5 * batch_bytes  # at most the budget stays loaded
    assert np.asarray(runs["compute_time_s"].values).tolist() == [0.1] * 100


def test_a_budget_smaller_than_one_batch_still_serves_it(tmp_path: Path) -> None:
    cache = RunCache(tmp_path, max_loaded_bytes=1)
    cache.put(["a", "b"], _batch(0, 2), compute_time_s=0.5)
    cache.put(["c"], _batch(2, 1), compute_time_s=0.5)
    assert cache.gather(["c", "a", "b"])["y"].isel(time=0).values.tolist() == [2.0, 0.0, 1.0]
    assert len(cache._loaded) == 1  # the last batch read, nothing more
