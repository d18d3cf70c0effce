"""Serial, local processes and Dask give identical results for the same seed."""

from __future__ import annotations

import operator
import os
import subprocess
import sys

import numba
import pytest
from runner_helpers import ishigami_study, read_summary, results_only

from uqmob.executors import make_executor
from uqmob.runner import run_study
from uqmob.study import parse_study

METHODS = (
    '\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 64\n',
    '\n[[methods]]\nname = "lhs"\nkind = "latin-hypercube"\nsamples = 32\n',
    '\n[[methods]]\nname = "pce"\nkind = "pce"\norder = 3\n',
)


@pytest.fixture(scope="module")
def study():
    return parse_study(ishigami_study(methods=METHODS, extra="[scenario]\nn_time = 3\n"), "executors.toml")


@pytest.fixture(scope="module")
def serial_summary(study, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    run_study(study, out, make_executor("serial"), report=False)
    return read_summary(out)


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "workers"), [("process", 2), ("dask", 2)])
def test_executor_gives_the_serial_results(kind, workers, study, serial_summary, tmp_path):
    with make_executor(kind, workers) as executor:
        assert executor.workers == workers
        run = run_study(study, tmp_path, executor, report=False)
    assert run.executor.startswith(kind)
    summary = read_summary(tmp_path)
    assert results_only(summary) == results_only(serial_summary)
    assert summary["methods"]["mc"]["runs"] == 64 and summary["methods"]["pce"]["runs"] == 40


def test_batch_size_does_not_change_the_results(study, serial_summary, tmp_path):
    """Ishigami computes each sample alone, so even the batch size leaves the results bit-identical."""
    run_study(study, tmp_path, batch_size=5, report=False)
    assert results_only(read_summary(tmp_path)) == results_only(serial_summary)


def test_a_different_seed_gives_different_results(study, serial_summary, tmp_path):
    other = parse_study(study.text.replace("seed = 11", "seed = 12"), "executors.toml")
    run_study(other, tmp_path, report=False)
    assert read_summary(tmp_path)["methods"]["mc"]["final"] != serial_summary["methods"]["mc"]["final"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["process", "dask"])
def test_workers_run_numba_kernels_on_one_thread(kind) -> None:
    """The workers are the parallelism: a batched kernel in each must not start a thread pool too."""
    with make_executor(kind, 2) as executor:
        threads = [t for _, t in executor.map(operator.call, [numba.get_num_threads] * 4)]
    assert threads == [1, 1, 1, 1]


SCRIPT_IMPORTING_NUMBA_FIRST = """
import numba  # before uqmob: the spawned Dask workers import this module again before their env is set
import numpy as np

from uqmob.executors import make_executor


def compile_a_kernel_and_count_threads(x):
    # A fresh compilation re-reads numba's configuration: it failed ("Cannot set NUMBA_NUM_THREADS
    # to a different value once the threads have been launched") when the workers' environment
    # changed NUMBA_NUM_THREADS after numba was imported, i.e. for any kernel not yet in the cache.
    @numba.njit(parallel=True, cache=False)
    def total(a):
        s = 0.0
        for i in numba.prange(a.shape[0]):
            s += a[i]
        return s

    assert total(np.full(10, float(x))) == 10.0 * x
    return numba.get_num_threads()


if __name__ == "__main__":
    with make_executor("{kind}", 2) as executor:
        print([t for _, t in executor.map(compile_a_kernel_and_count_threads, [1, 2, 3, 4])])
"""


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["process", "dask"])
def test_workers_compile_and_run_numba_on_one_thread_even_when_the_script_imported_it_first(
    kind, tmp_path
) -> None:
    script = tmp_path / "user_script.py"
    script.write_text(SCRIPT_IMPORTING_NUMBA_FIRST.format(kind=kind))
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "[1, 1, 1, 1]"
