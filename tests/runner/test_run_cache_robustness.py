"""The run cache survives what goes wrong around it: failed runs, broken files, killed writers,
equivalent ways of writing a study, and one failing method."""

from __future__ import annotations

import os
import stat
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from runner_helpers import ishigami_study, read_summary

from uqmob.errors import SimulationError
from uqmob.runner import run_study, study_run_context
from uqmob.store import CacheWarning, RunCache
from uqmob.study import parse_study
from uqmob_analytic.ishigami import Ishigami

MC8 = '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n'


class Notes:
    """A progress listener that keeps the runner's one-line notes."""

    def __init__(self) -> None:
        self.notes: list[str] = []

    def start_method(self, name: str, total: int, reused: int) -> None: ...

    def advance(self, runs: int) -> None: ...

    def end_method(self, name: str) -> None: ...

    def note(self, text: str) -> None:
        self.notes.append(text)


def _study(text_extra: str = "", backend: str = "ishigami", methods: tuple[str, ...] = (MC8,)):
    return parse_study(ishigami_study(backend=backend, methods=methods, extra=text_extra), "s.toml")


def test_failed_runs_are_retried_once_the_environment_is_fixed(plugins, tmp_path, monkeypatch):
    study = _study(backend="test-environment")
    monkeypatch.setenv("UQMOB_TEST_OUT_OF_MEMORY", "1")
    with pytest.raises(SimulationError, match="MemoryError: out of memory"):
        run_study(study, tmp_path, report=False)
    assert list((tmp_path / "runs").glob("*.nc"))  # the failures were stored for that report

    monkeypatch.delenv("UQMOB_TEST_OUT_OF_MEMORY")
    notes = Notes()
    run = run_study(study, tmp_path, report=False, progress=notes).methods["mc"]
    assert (run.failed_runs, run.reused_runs) == (0, 0)
    assert notes.notes == ["mc: 8 failed runs retried"]
    again = run_study(study, tmp_path, report=False, progress=notes).methods["mc"]
    assert again.reused_runs == 8 and notes.notes == ["mc: 8 failed runs retried"]


def test_unreadable_cache_files_are_set_aside_and_their_runs_redone(tmp_path):
    study = _study()
    first = read_summary_after(run_study(study, tmp_path, report=False, batch_size=4))
    files = sorted((tmp_path / "runs").glob("*.nc"))
    assert len(files) == 2
    data = files[0].read_bytes()
    files[0].write_bytes(data[: len(data) // 2])  # truncated by a full disk
    (tmp_path / "runs" / "junk.nc").write_text("not netCDF at all")
    with pytest.warns(CacheWarning) as caught:
        again = run_study(study, tmp_path, report=False, batch_size=4)
    messages = sorted(str(w.message) for w in caught)
    assert len(messages) == 2 and all("will be redone" in m for m in messages)
    assert any(m.startswith(f"runs/{files[0].name} is unreadable") for m in messages)
    assert (tmp_path / "runs" / "junk.nc.bad").exists() and (
        tmp_path / "runs" / f"{files[0].name}.bad"
    ).exists()
    assert again.methods["mc"].reused_runs == 4
    assert read_summary_after(again) == first


def read_summary_after(study_run) -> dict:
    summary = read_summary(study_run.out_dir)
    for method in summary["methods"].values():
        for key in ("wall_time_s", "simulation_time_s", "reused_runs"):
            method.pop(key)
    return summary


def test_a_batch_with_a_zero_length_dim_reads_back(tmp_path):
    outputs = xr.Dataset(
        {
            "y": ("sample", [1.0, 2.0], {"units": "1"}),
            "y_t": (("sample", "time"), np.zeros((2, 0)), {"units": "1"}),
        },
        coords={"time": ("time", np.zeros(0))},
    )
    RunCache(tmp_path).put(["k1", "k2"], outputs, compute_time_s=0.1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = RunCache(tmp_path).gather(["k2", "k1"])
    assert back["y"].values.tolist() == [2.0, 1.0] and back.sizes["time"] == 0


def test_stale_temporary_files_are_removed_and_fresh_ones_kept(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    stale, fresh = runs / ".tmp-killed.nc", runs / ".tmp-live.nc"
    stale.write_text("half a file")
    fresh.write_text("being written")
    hour_ago = time.time() - 3600
    os.utime(stale, (hour_ago, hour_ago))
    run_study(_study(), tmp_path, report=False)
    assert not stale.exists() and fresh.exists()


@pytest.mark.parametrize(
    "scenario",
    ["[scenario]\na = 7", "[scenario]\na = 7.0", "", "[scenario]\na = 7.0\nb = 0.1\nn_time = 5"],
    ids=["int", "float", "omitted", "all-defaults"],
)
def test_equivalent_scenarios_share_runs(tmp_path_factory, scenario):
    out = tmp_path_factory.getbasetemp() / "equivalent-scenarios"
    run = run_study(_study(scenario), out, report=False)
    # whichever variant runs first computes; every later one reuses all 8 runs
    reused = run.methods["mc"].reused_runs
    assert reused in (0, 8)
    from uqmob.runner import default_batch_size

    # only the first variant's batches exist: the later ones wrote nothing
    assert len(list((out / "runs").glob("*.nc"))) == -(-8 // default_batch_size(8))


def test_backend_options_are_keyed_with_their_defaults(plugins, tmp_path):
    given = parse_study(ishigami_study(backend="test-slow", methods=(MC8,)) + "\n", "s.toml")
    explicit = parse_study(
        ishigami_study(backend="test-slow", methods=(MC8,), extra="[backend]\nsleep_s = 0"), "s.toml"
    )
    assert study_run_context(given) == study_run_context(explicit)
    run_study(given, tmp_path, report=False)
    assert run_study(explicit, tmp_path, report=False).methods["mc"].reused_runs == 8


def test_a_changed_backend_default_does_not_reuse_old_runs():
    class NewDefault(Ishigami):
        SCENARIO_KEYS = tuple(
            type(k)(k.name, k.description, 0.2 if k.name == "b" else k.default)
            for k in Ishigami.SCENARIO_KEYS
        )

    study = _study()
    assert study_run_context(study, Ishigami()) != study_run_context(study, NewDefault())


def test_stored_files_get_the_ordinary_file_mode(tmp_path):
    run_study(_study(), tmp_path, report=False)
    mask = os.umask(0)
    os.umask(mask)
    for path in [tmp_path / "summary.json", tmp_path / "mc.nc", *(tmp_path / "runs").glob("*.nc")]:
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask, path


def _all_failing_seed(study_text: str) -> int:
    """A method seed whose 3-sample design lies entirely in test-flaky's failure regions."""
    study = parse_study(study_text, "s.toml")
    method = study.make_methods()["doomed"]
    for seed in range(2000):
        d = method.design(seed)
        if np.all(d["x1"].values > 2.0):  # the whole batch raises: no outputs at all
            return seed
    raise AssertionError("no seed found")


def test_one_failing_method_leaves_the_others_and_a_summary(plugins, tmp_path):
    doomed = '\n[[methods]]\nname = "doomed"\nkind = "monte-carlo"\nsamples = 3\n'
    base = ishigami_study(backend="test-flaky", methods=(doomed, MC8.replace("8", "40")))
    seed = _all_failing_seed(base)
    study = parse_study(base.replace("samples = 3\n", f"samples = 3\nseed = {seed}\n"), "s.toml")
    (tmp_path / "summary.json").write_text('{"stale": true}')
    with pytest.raises(SimulationError, match="doomed: method 'doomed': all 3 runs failed"):
        run_study(study, tmp_path, report=False)
    summary = read_summary(tmp_path)
    assert summary["methods"]["doomed"]["kind"] == "monte-carlo"
    assert "all 3 runs failed" in summary["methods"]["doomed"]["error"]
    assert summary["methods"]["mc"]["runs"] == 40 and "final" in summary["methods"]["mc"]
    assert (tmp_path / "mc.nc").exists() and not (tmp_path / "doomed.nc").exists()


def test_a_changed_internal_default_does_not_reuse_old_runs(monkeypatch):
    """numpy-rover's terrain options merge internal defaults that the constructor signature hides."""
    from uqmob_numpy_rover import rover_backend
    from uqmob_numpy_rover.backend import NumpyRover

    path = Path(__file__).parents[2] / "studies" / "demo-lunar-quick.toml"
    study = parse_study(path.read_text(), path.name)
    explicit = NumpyRover(terrain_options={"nodes": 6})
    assert study_run_context(study, NumpyRover()) == study_run_context(study, explicit)  # the same model
    before = study_run_context(study, NumpyRover())
    changed = {"ishigami-wheel": {**rover_backend.DEFAULT_TERRAIN_OPTIONS["ishigami-wheel"], "nodes": 8}}
    monkeypatch.setattr(rover_backend, "DEFAULT_TERRAIN_OPTIONS", changed)
    assert study_run_context(study, NumpyRover()) != before


def test_runs_on_different_output_grids_are_refused_with_a_clear_message(tmp_path):
    """Combined, they would sit on the union of the grids with NaN holes: every run would look failed."""

    def batch(times: list[float]) -> xr.Dataset:
        return xr.Dataset(
            {"y_t": (("sample", "time"), np.ones((1, len(times))), {"units": "1"})}, coords={"time": times}
        )

    cache = RunCache(tmp_path)
    cache.put(["old"], batch([0.0, 0.1, 0.30000000000000004]), compute_time_s=0.1)  # unrounded times
    cache.put(["new"], batch([0.0, 0.1, 0.3]), compute_time_s=0.1)
    with pytest.raises(
        SimulationError, match=r"disagree on their 'time' coordinate .*delete .*and run again"
    ):
        cache.gather(["old", "new"])
    assert cache.gather(["new"])["y_t"].values.tolist() == [[1.0, 1.0, 1.0]]  # each alone is fine


def test_a_backend_revision_keys_its_runs(plugins, tmp_path, monkeypatch):
    """A backend that changes its model without a new version bumps ``revision``: old runs are not reused."""
    study = _study("")
    before = study_run_context(study)
    monkeypatch.setattr(Ishigami, "revision", 2, raising=False)
    assert study_run_context(study) != before
    monkeypatch.setattr(Ishigami, "revision", print, raising=False)  # not a revision: ignored
    assert study_run_context(study) == before
    # The rover backends declare theirs, so runs of an older rover model are never reused.
    from uqmob.study import load_study
    from uqmob_numpy_rover.rover_backend import RoverBackend

    rover_study = load_study(Path(__file__).parents[2] / "studies" / "demo-lunar-quick.toml")
    now = study_run_context(rover_study)
    monkeypatch.setattr(RoverBackend, "revision", RoverBackend.revision - 1)
    assert study_run_context(rover_study) != now


def test_coordinates_along_sample_may_differ_between_batches(tmp_path):
    """A per-run label is not an output grid: batches with different labels combine."""

    def batch(label: str) -> xr.Dataset:
        return xr.Dataset(
            {"y": ("sample", [1.0], {"units": "1"})}, coords={"label": ("sample", [label]), "time": [0.0]}
        )

    cache = RunCache(tmp_path)
    cache.put(["a"], batch("first"), compute_time_s=0.1)
    cache.put(["b"], batch("second"), compute_time_s=0.1)
    assert cache.gather(["a", "b"])["label"].values.tolist() == ["first", "second"]
