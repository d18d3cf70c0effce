"""A run cache that keeps finished batches in memory: :func:`uqmob.run` with ``out=None``.

It answers the same questions as the on-disk :class:`uqmob.store.RunCache` (``available``,
``failed``, ``put``, ``gather``) with the same rules -- a failed run is never available, so it is
simulated again; a successful run wins over a failed one of the same key; samples of batches in
which every run failed get NaN outputs -- but writes nothing, and lives as long as the study run.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import xarray as xr

from uqmob.contract import OK, SAMPLE
from uqmob.errors import SimulationError
from uqmob.store import RUN_KEY, fill_missing_outputs, has_outputs, status_strings


class MemoryRunCache:
    """Finished runs in memory, one Dataset per batch, looked up by run key.

    Examples
    --------
    >>> cache = MemoryRunCache()
    >>> out = xr.Dataset({"y": ("sample", [1.0, 2.0], {"units": "1"}), "status": ("sample", ["ok", "x"])})
    >>> cache.put(["k1", "k2"], out, compute_time_s=0.5)
    >>> cache.available(["k1", "k2", "k3"]), cache.failed(["k1", "k2"])
    ({'k1'}, {'k2'})
    >>> runs = cache.gather(["k2", "k1"])
    >>> runs["y"].values.tolist(), runs["compute_time_s"].values.tolist()
    ([2.0, 1.0], [0.25, 0.25])
    """

    def __init__(self) -> None:
        self._batches: list[tuple[xr.Dataset, float]] = []
        #: key -> (batch index, position in the batch, ran successfully)
        self._index: dict[str, tuple[int, int, bool]] = {}

    def available(self, keys: Iterable[str]) -> set[str]:
        """The keys among ``keys`` whose run finished successfully."""
        return {k for k in keys if k in self._index and self._index[k][2]}

    def failed(self, keys: Iterable[str]) -> set[str]:
        """The keys among ``keys`` held only as failed runs (they are retried)."""
        return {k for k in keys if k in self._index and not self._index[k][2]}

    def put(self, keys: Sequence[str], outputs: xr.Dataset, compute_time_s: float) -> None:
        """Keep one finished batch (``outputs`` has one sample per key, in order)."""
        if outputs.sizes.get(SAMPLE) != len(keys):
            raise SimulationError(f"batch of {len(keys)} runs returned {outputs.sizes.get(SAMPLE)} samples")
        batch = len(self._batches)
        ds = outputs.drop_vars(SAMPLE, errors="ignore").assign(
            {RUN_KEY: (SAMPLE, np.asarray(keys, dtype=str))}
        )
        self._batches.append((ds, float(compute_time_s)))
        ok = status_strings(outputs) == OK
        for position, key in enumerate(keys):
            current = self._index.get(key)
            if current is None or (ok[position] and not current[2]):
                self._index[key] = (batch, position, bool(ok[position]))

    def gather(self, keys: Sequence[str]) -> xr.Dataset:
        """The outputs of ``keys``, in that order, along a fresh ``sample`` dim 0..n-1, each with
        ``compute_time_s``: its share of its batch's compute time, and its ``run_key`` (as
        :meth:`uqmob.store.RunCache.gather`)."""
        missing = [k for k in keys if k not in self._index]
        if missing:
            raise SimulationError(f"{len(missing)} runs are not in the in-memory run cache")
        groups: dict[int, list[tuple[int, int]]] = {}
        for order, key in enumerate(keys):
            batch, position, _ = self._index[key]
            groups.setdefault(batch, []).append((order, position))
        pieces = []
        for batch, group in groups.items():
            ds, seconds = self._batches[batch]
            piece = ds.isel({SAMPLE: [position for _, position in group]})
            share = seconds / max(int(ds.sizes[SAMPLE]), 1)
            piece = piece.assign(compute_time_s=(SAMPLE, np.full(len(group), share), {"units": "s"}))
            pieces.append((piece, [order for order, _ in group]))
        template = next((p for p, _ in pieces if has_outputs(p)), pieces[0][0])
        filled = [fill_missing_outputs(p, template) for p, _ in pieces]
        combined = xr.concat(filled, dim=SAMPLE, join="outer", data_vars="all", coords="minimal")
        orders = np.concatenate([np.asarray(o) for _, o in pieces])
        combined = combined.isel({SAMPLE: np.argsort(orders, kind="stable")})
        combined.attrs = {}
        return combined.assign_coords({SAMPLE: np.arange(len(keys))})
