"""The result store in a study's output folder, and the run cache inside it.

Layout of ``DIR``::

    DIR/runs/<hash>.nc     one file per finished batch of runs (the run cache; classic netCDF)
    DIR/<method>.nc        per method: groups /design, /runs, /statistics; provenance in root attrs
    DIR/summary.json       the machine-readable result (:mod:`uqmob.summary`)
    DIR/report.md          the report (:mod:`uqmob.report`)

Every file is written atomically: to a temporary file in the same folder, then ``os.replace``,
so a study killed at any moment leaves only whole files behind. A run is identified by the hash
of the canonical JSON of (backend name, backend options, scenario, parameter values), so a study
run again reuses every run that finished, whatever method or batch it came from.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
import time
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import xarray as xr

from uqmob.contract import OK, SAMPLE, STATUS
from uqmob.errors import SimulationError, UserInputError

RUNS_DIR = "runs"
RUN_KEY = "run_key"
ENGINE: Literal["h5netcdf"] = "h5netcdf"
#: A ``.tmp-*`` file untouched for this long belongs to no live writer (a write takes seconds).
STALE_TMP_AGE_S = 600.0


class CacheWarning(UserWarning):
    """A run-cache file could not be read; its runs are redone."""


def canonical_json(value: Any) -> str:
    """JSON with sorted keys and no spaces: equal meaning gives equal text.

    Floats are written with Python's shortest round-trip repr, so equal floats hash equally and
    different ones never collide.

    Examples
    --------
    >>> canonical_json({"b": 1, "a": [0.1, "s"]})
    '{"a":[0.1,"s"],"b":1}'
    """
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True, default=str)


def run_context(
    backend: str,
    options: Mapping[str, Any],
    scenario: Mapping[str, Any],
    *,
    distribution: str | None = None,
) -> str:
    """Hash of everything but the parameter values that determines a run's outputs.

    ``distribution`` (e.g. ``"uqmob 0.3.0"``), when given, also enters the hash, so runs of one
    backend release are not reused by another. The runner passes the backend-resolved options
    and scenario (:func:`uqmob.runner.study_run_context`); this function hashes what it is given.

    Examples
    --------
    >>> run_context("ishigami", {}, {"a": 7.0}) == run_context("ishigami", {}, {"a": 7.0})
    True
    >>> run_context("ishigami", {}, {"a": 7.0}) == run_context("ishigami", {}, {"a": 7.5})
    False
    """
    payload: dict[str, Any] = {"backend": backend, "options": dict(options), "scenario": dict(scenario)}
    if distribution is not None:
        payload["distribution"] = distribution
    return hashlib.sha256(canonical_json(payload).encode()).hexdigest()


def run_keys(context: str, design: xr.Dataset) -> list[str]:
    """One key per sample of ``design``: hash of the context and that sample's parameter values.

    Examples
    --------
    >>> design = xr.Dataset({"x1": ("sample", [0.5, 0.5, 1.0])})
    >>> keys = run_keys("ctx", design)
    >>> keys[0] == keys[1], keys[0] == keys[2]
    (True, False)
    """
    names = sorted(str(n) for n in design.data_vars)
    columns = [np.asarray(design[n].values, dtype=float).tolist() for n in names]
    keys = []
    for values in zip(*columns, strict=True):
        text = context + canonical_json(dict(zip(names, values, strict=True)))
        keys.append(hashlib.sha256(text.encode()).hexdigest())
    return keys


def engine_of(path: Path) -> str | None:
    """The xarray engine of a netCDF file from its first bytes: ``"scipy"`` for classic netCDF,
    ``ENGINE`` for netCDF4 (HDF5); None (xarray guesses) for anything else.

    Naming the engine skips xarray's guess, which imports every installed backend (rioxarray and
    rasterio among them, ~0.35 s of a first run).

    Examples
    --------
    >>> import tempfile
    >>> f = Path(tempfile.mkdtemp()) / "a.nc"
    >>> xr.Dataset({"v": ("x", [1.0])}).to_netcdf(f, engine="scipy")
    >>> engine_of(f)
    'scipy'
    """
    try:
        with open(path, "rb") as handle:
            head = handle.read(8)
    except OSError:
        return None
    if head.startswith(b"CDF"):
        return "scipy"
    if head.startswith(b"\x89HDF"):
        return ENGINE
    return None


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then move it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=".tmp-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        # mkstemp makes the file 0600; give it the mode an ordinary open() would have
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def remove_stale_temporaries(folder: Path, max_age_s: float = STALE_TMP_AGE_S) -> int:
    """Delete the ``.tmp-*`` files a killed writer left in ``folder``; returns how many.

    Only files untouched for ``max_age_s`` go: a live writer touches its temporary file until it
    renames it a few seconds later, so another process writing to the same folder is safe.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / ".tmp-abc.nc").write_text("half")
    >>> remove_stale_temporaries(folder), remove_stale_temporaries(folder, max_age_s=0.0)
    (0, 1)
    """
    removed = 0
    now = time.time()
    for path in Path(folder).glob(".tmp-*"):
        with contextlib.suppress(OSError):
            if now - path.stat().st_mtime >= max_age_s:
                path.unlink()
                removed += 1
    return removed


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "a.txt"
    >>> atomic_write_text(p, "hello")
    >>> p.read_text()
    'hello'
    """
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _netcdf_safe(ds: xr.Dataset) -> xr.Dataset:
    """Object-dtype string variables as fixed str so h5netcdf writes them as strings."""
    ds = ds.copy()
    for name, var in ds.variables.items():
        if var.dtype == object:
            ds[name] = var.astype(str)
    return ds


class RunCache:
    """Finished runs on disk, one netCDF file per batch, looked up by run key.

    Examples
    --------
    >>> import tempfile
    >>> cache = RunCache(Path(tempfile.mkdtemp()))
    >>> out = xr.Dataset({"y": ("sample", [1.0, 2.0], {"units": "1"})})
    >>> cache.put(["k1", "k2"], out, compute_time_s=0.5)
    >>> cache.available(["k2", "k3"])
    {'k2'}
    >>> cache.gather(["k2", "k1"])["y"].values.tolist()
    [2.0, 1.0]
    """

    #: Most bytes of batch outputs kept loaded between calls (least recently used ones go first):
    #: a study of 100 000 runs of long traverses must not hold every batch in memory at once.
    MAX_LOADED_BYTES = 256 * 2**20

    def __init__(self, folder: Path, max_loaded_bytes: int | None = None) -> None:
        self.folder = Path(folder)
        self._index: dict[str, tuple[Path, int, bool]] | None = None
        self._loaded: OrderedDict[Path, xr.Dataset] = OrderedDict()
        self.max_loaded_bytes = self.MAX_LOADED_BYTES if max_loaded_bytes is None else max_loaded_bytes

    def ignore_stored(self) -> None:
        """Forget the runs stored before (``uqmob run --fresh``): only runs put from now on are found.

        A batch run again overwrites its old file; the other old files stay on disk.
        """
        self._index = {}
        self._loaded.clear()

    def _scan(self) -> dict[str, tuple[Path, int, bool]]:
        if self._index is None:
            self._index = {}
            for path in sorted(self.folder.glob("*.nc")):
                if path.name.startswith(".tmp-"):
                    continue
                try:
                    keys, ok = self._keys_and_status(path)
                except Exception as exc:  # junk, truncated, unreadable: redo its runs, never crash
                    self._set_aside(path, exc)
                    continue
                for position, key in enumerate(keys):
                    self._record(key, (path, position, bool(ok[position])))
        return self._index

    def _record(self, key: str, location: tuple[Path, int, bool]) -> None:
        """Index ``key`` at ``location``; a successful run wins over a failed one."""
        assert self._index is not None
        current = self._index.get(key)
        if current is None or (location[2] and not current[2]):
            self._index[key] = location

    def _set_aside(self, path: Path, exc: BaseException) -> None:
        """Rename an unreadable cache file to ``*.nc.bad`` (kept for inspection) and warn once."""
        self._loaded.pop(path, None)
        with contextlib.suppress(OSError):
            path.replace(path.with_name(path.name + ".bad"))
        warnings.warn(
            f"{self.folder.name}/{path.name} is unreadable ({type(exc).__name__}); its runs will be redone",
            CacheWarning,
            stacklevel=3,
        )

    def _keys_and_status(self, path: Path) -> tuple[list[str], np.ndarray]:
        """The run keys of a batch file and whether each run succeeded; its outputs stay on disk."""
        with xr.open_dataset(path, engine=engine_of(path), decode_times=False, decode_timedelta=False) as ds:
            keys = [str(k) for k in ds[RUN_KEY].values]
            ok = status_strings(ds[[STATUS]] if STATUS in ds else ds[[RUN_KEY]]) == OK
        return keys, ok

    def _load(self, path: Path) -> xr.Dataset:
        if path in self._loaded:
            self._loaded.move_to_end(path)
            return self._loaded[path]
        # classic or netCDF4, told by the file's first bytes; values exactly as stored
        with xr.open_dataset(path, engine=engine_of(path), decode_times=False, decode_timedelta=False) as ds:
            loaded = ds.load()
        self._loaded[path] = loaded
        # keep the most recently used batches within the budget (always the one just loaded)
        total = sum(d.nbytes for d in self._loaded.values())
        while total > self.max_loaded_bytes and len(self._loaded) > 1:
            _, dropped = self._loaded.popitem(last=False)
            total -= dropped.nbytes
        return loaded

    @property
    def loaded_bytes(self) -> int:
        """Bytes of batch outputs held in memory now (at most :attr:`max_loaded_bytes`, or one batch)."""
        return sum(d.nbytes for d in self._loaded.values())

    def available(self, keys: Iterable[str]) -> set[str]:
        """The keys among ``keys`` whose run finished successfully.

        A failed run is not available: it is simulated again on the next invocation, since its
        failure may have been the environment's (memory, a licence, a missing file), not the
        inputs'. Failed runs stay readable by :meth:`gather` for the invocation that made them.
        """
        index = self._scan()
        return {k for k in keys if k in index and index[k][2]}

    def failed(self, keys: Iterable[str]) -> set[str]:
        """The keys among ``keys`` stored only as failed runs (they are retried)."""
        index = self._scan()
        return {k for k in keys if k in index and not index[k][2]}

    def put(self, keys: Sequence[str], outputs: xr.Dataset, compute_time_s: float) -> None:
        """Store one finished batch (``outputs`` has one sample per key, in order)."""
        if outputs.sizes.get(SAMPLE) != len(keys):
            raise SimulationError(f"batch of {len(keys)} runs returned {outputs.sizes.get(SAMPLE)} samples")
        ds = outputs.drop_vars(SAMPLE, errors="ignore").assign(
            {RUN_KEY: (SAMPLE, np.asarray(keys, dtype=str))}
        )
        ds.attrs["compute_time_s"] = float(compute_time_s)
        ds.attrs["runs"] = len(keys)
        name = hashlib.sha256("".join(keys).encode()).hexdigest()[:32]
        path = self.folder / f"{name}.nc"
        atomic_write(path, lambda tmp: _write_batch(_netcdf_safe(ds), tmp))
        self._loaded.pop(path, None)  # a retried batch replaces the file of its failed attempt
        self._scan()
        ok = status_strings(outputs) == OK
        for position, key in enumerate(keys):
            self._record(key, (path, position, bool(ok[position])))

    def gather(self, keys: Sequence[str]) -> xr.Dataset:
        """The stored outputs of ``keys``, in that order, along a fresh ``sample`` dim 0..n-1.

        Each sample also carries ``compute_time_s``: its share of its batch's compute time.
        Batches in which every run failed may lack output variables; those samples get NaN.
        """
        index = self._scan()
        missing = [k for k in keys if k not in index]
        if missing:
            raise SimulationError(f"{len(missing)} runs are not in the run cache {self.folder}")
        pieces = []
        for path, group in _group_by_file([index[k][:2] for k in keys]):
            ds = self._load(path)
            piece = ds.isel({SAMPLE: [position for _, position in group]})
            share = float(ds.attrs.get("compute_time_s", 0.0)) / max(int(ds.sizes[SAMPLE]), 1)
            piece = piece.assign(compute_time_s=(SAMPLE, np.full(len(group), share), {"units": "s"}))
            pieces.append((piece, [order for order, _ in group]))
        template = next((p for p, _ in pieces if has_outputs(p)), pieces[0][0])
        pieces = [(fill_missing_outputs(p, template), order) for p, order in pieces]
        self._check_same_coordinates([p for p, _ in pieces])
        combined = xr.concat(
            [p for p, _ in pieces], dim=SAMPLE, join="outer", data_vars="all", coords="minimal"
        )
        order = np.concatenate([np.asarray(o) for _, o in pieces])
        combined = combined.isel({SAMPLE: np.argsort(order, kind="stable")})
        combined.attrs = {}
        return combined.assign_coords({SAMPLE: np.arange(len(keys))})

    def _check_same_coordinates(self, pieces: Sequence[xr.Dataset]) -> None:
        """Refuse runs whose non-sample coordinates (output times, wheels) differ.

        Combined, they would be put on the union of the grids with NaN holes, and every run would
        then look failed. Runs of one study differ so only when they were made by code whose
        outputs changed without a new version or ``revision`` (see :mod:`uqmob.backend`).
        """
        first = pieces[0]
        # coordinates along `sample` (a per-run label) differ by nature; the others must not
        shared = [c for c in first.coords if SAMPLE not in first[c].dims]
        for piece in pieces[1:]:
            for dim in (c for c in shared if c in piece.coords and SAMPLE not in piece[c].dims):
                a, b = first[dim].values, piece[dim].values
                if a.shape != b.shape or not np.array_equal(a, b):
                    raise SimulationError(
                        f"the runs cached in {self.folder} disagree on their {dim!r} coordinate "
                        f"({a.size} vs {b.size} values, first difference near "
                        f"{_first_difference(a, b)}): they were made by different versions of the "
                        f"backend; delete {self.folder} (or choose another --out) and run again"
                    )


def _first_difference(a: np.ndarray, b: np.ndarray) -> str:
    for x, y in zip(a.tolist(), b.tolist(), strict=False):
        if x != y:
            return f"{x!r} vs {y!r}"
    return "the end"


def _write_batch(ds: xr.Dataset, path: Path) -> None:
    """A batch as classic netCDF (scipy: >10x faster to write and read than HDF5 for small
    files), or netCDF4 when the outputs hold what classic netCDF cannot (e.g. 64-bit integers)
    or what scipy cannot read back (a zero-length dim)."""
    if any(size == 0 for size in ds.sizes.values()):
        ds.to_netcdf(path, engine=ENGINE)
        return
    try:
        ds.to_netcdf(path, engine="scipy")
    except (ValueError, TypeError, OverflowError):
        ds.to_netcdf(path, engine=ENGINE)


def _group_by_file(locations: Sequence[tuple[Path, int]]) -> list[tuple[Path, list[tuple[int, int]]]]:
    groups: dict[Path, list[tuple[int, int]]] = {}
    for order, (path, position) in enumerate(locations):
        groups.setdefault(path, []).append((order, position))
    return list(groups.items())


def has_outputs(ds: xr.Dataset) -> bool:
    return any(name not in (STATUS, RUN_KEY, "compute_time_s") for name in ds.data_vars)


def fill_missing_outputs(piece: xr.Dataset, template: xr.Dataset) -> xr.Dataset:
    """Give ``piece`` every output variable of ``template`` (NaN where it has none)."""
    n = piece.sizes[SAMPLE]
    for name, var in template.data_vars.items():
        if name in piece:
            continue
        shape = [n if d == SAMPLE else template.sizes[d] for d in var.dims]
        piece[name] = (var.dims, np.full(shape, np.nan), var.attrs)
    for name, coord in template.coords.items():
        if name not in piece.coords and SAMPLE not in coord.dims:
            piece = piece.assign_coords({name: coord})
    return piece


# -- per-method result files ----------------------------------------------------------------------
def method_path(folder: Path, method_name: str) -> Path:
    """``DIR/<method>.nc``."""
    return Path(folder) / f"{method_name}.nc"


def write_method_file(
    path: Path,
    design: xr.Dataset,
    runs: xr.Dataset,
    statistics: xr.Dataset,
    attrs: Mapping[str, Any],
) -> None:
    """Write one method's design, runs and statistics as groups of one netCDF file, atomically."""
    tree = xr.DataTree.from_dict(
        {
            "/": xr.Dataset(attrs={k: _attr(v) for k, v in attrs.items()}),
            "/design": _netcdf_safe(design),
            "/runs": _netcdf_safe(runs),
            "/statistics": _netcdf_safe(statistics),
        }
    )
    atomic_write(path, lambda tmp: tree.to_netcdf(tmp, engine=ENGINE))


def read_method_file(path: Path) -> tuple[xr.Dataset, xr.Dataset, xr.Dataset, dict[str, Any]]:
    """``(design, runs, statistics, attrs)`` of a file written by :func:`write_method_file`."""
    try:
        with xr.open_datatree(path, engine=ENGINE, decode_times=False, decode_timedelta=False) as tree:
            tree = tree.load()
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{path}: not a uqmob method file: {exc}") from exc
    attrs = {str(k): v for k, v in tree.attrs.items()}
    for key in ("versions", "settings", "backend_options", "scenario", "chosen_scenario"):
        if isinstance(attrs.get(key), str):
            attrs[key] = json.loads(attrs[key])
    return (
        tree["design"].to_dataset(),
        tree["runs"].to_dataset(),
        tree["statistics"].to_dataset(),
        attrs,
    )


def _attr(value: Any) -> Any:
    if isinstance(value, str | int | float | np.integer | np.floating):
        return value
    return canonical_json(value)


def finite_or_none(value: float) -> float | None:
    """``value`` as a float, or None when it is NaN or infinite (JSON has no NaN).

    Examples
    --------
    >>> finite_or_none(1.5), finite_or_none(float("nan"))
    (1.5, None)
    """
    value = float(value)
    return value if math.isfinite(value) else None


def status_strings(ds: xr.Dataset) -> np.ndarray:
    """The ``status`` of every sample as str (``"ok"`` when the backend gives none)."""
    if STATUS in ds:
        return np.asarray(ds[STATUS].values, dtype=str)
    return np.full(ds.sizes[SAMPLE], OK)
