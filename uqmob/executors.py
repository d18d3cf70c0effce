"""Where batches of runs execute: in this process, in local processes, or on Dask.

An executor maps a picklable function over batches and yields ``(index, result)`` as each batch
finishes, in whatever order. The function and batches are the same whatever the executor, and a
batch's result depends only on its inputs, so the same seed gives the same results on every
executor and any number of workers. :meth:`Executor.prepare` starts the workers ahead of the first
batch and runs a set-up in each (the runner's :class:`uqmob.design_runs.WorkerSetup`), in the
background while the main process warms the backend up.

Examples
--------
>>> with make_executor("serial") as ex:
...     sorted(ex.map(abs, [-1, -2]))
[(0, 1), (1, 2)]
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import os
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from types import TracebackType
from typing import Any

from uqmob.errors import SimulationError, UserInputError

EXECUTORS = ("serial", "process", "dask")
#: How long a Dask scheduler given by address may take to have at least one worker, in seconds.
WORKER_WAIT_S = 30.0


def default_workers() -> int:
    """The CPUs this process may use."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


class Executor(ABC):
    """Base class: a context manager with :meth:`map`."""

    kind = ""

    def __init__(self, workers: int = 1) -> None:
        self.workers = workers

    @abstractmethod
    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(item))`` for every item, in whatever order they finish."""

    def prepare(self, setup: Callable[[], Any]) -> Preparation:
        """Start ``setup()`` once in every worker, in the background; wait on the returned handle.

        The runner calls it before its own warm-up, so that the workers import and build the
        backend (:class:`uqmob.design_runs.WorkerSetup`) while it runs, and waits before the
        first batch. ``setup`` must be picklable; what it raises is listed by
        :meth:`Preparation.wait`, never raised. Without workers (serial) there is nothing to do.
        """
        return Preparation()

    def close(self) -> None:  # noqa: B027 (a no-op default: the serial executor holds nothing)
        """Release workers (idempotent)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def describe(self) -> str:
        return f"{self.kind} ({self.workers} worker{'s' if self.workers != 1 else ''})"


class Preparation:
    """What :meth:`Executor.prepare` started; :meth:`wait` until every worker has run it."""

    def wait(self, timeout: float | None = None) -> list[str]:
        """Block until every worker ran the set-up (or ``timeout`` seconds); what went wrong."""
        return []


def _run_setup(setup: Callable[[], Any]) -> None:
    setup()


class SerialExecutor(Executor):
    """Runs every batch in this process, in order."""

    kind = "serial"

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        for i, item in enumerate(items):
            yield i, fn(item)


#: Thread-pool sizes each worker process is limited to: the workers are the parallelism, and N
#: workers each starting N BLAS threads oversubscribe the cores many times over. numba is limited
#: by :func:`_limit_numba_threads` instead: its ``NUMBA_NUM_THREADS`` must not change once numba is
#: imported (its next compilation re-reads it and fails with "Cannot set NUMBA_NUM_THREADS to a
#: different value once the threads have been launched"), and a worker may import numba before
#: any environment of ours applies (the forkserver preloads uqmob.runner; a spawned Dask worker
#: re-imports the user's main module).
WORKER_THREAD_ENVIRON = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
}


def one_thread_per_worker() -> None:
    """Initializer of worker processes: one thread per numeric library (see above).

    A limit the user set in the environment (inherited by the workers) is kept.
    """
    for key, value in WORKER_THREAD_ENVIRON.items():
        os.environ.setdefault(key, value)
    _limit_numba_threads()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        return
    threadpool_limits(1)


def _limit_numba_threads() -> None:
    """One numba thread for the calling thread (or the user's ``NUMBA_NUM_THREADS``, if fewer).

    ``set_num_threads`` limits how many of numba's launched threads a parallel kernel uses, without
    touching its configuration (see :data:`WORKER_THREAD_ENVIRON`). It applies to the calling
    thread only: process-pool tasks run in the thread that ran the initializer, Dask tasks in a
    worker thread, so :class:`DaskExecutor` calls this in every task (:class:`_OneNumbaThread`).
    """
    import numba

    wanted = int(os.environ.get("NUMBA_NUM_THREADS", "1") or 1)
    numba.set_num_threads(max(1, min(wanted, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]


class _OneNumbaThread:
    """``fn`` with :func:`_limit_numba_threads` first (picklable, for Dask workers)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def __call__(self, item: Any) -> Any:
        _limit_numba_threads()
        return self.fn(item)


class ProcessExecutor(Executor):
    """Local worker processes (:class:`concurrent.futures.ProcessPoolExecutor`).

    Workers start with ``forkserver`` where available (else ``spawn``), never plain ``fork``:
    forking a process that holds threads (Dask, BLAS, rich's refresh thread) can deadlock.
    Each call goes to its worker pickled by ``cloudpickle``, as Dask sends its tasks: a class or
    function defined in ``__main__`` (a notebook, or a script the workers do not run) or inside a
    function travels by value, while one in an importable module is pickled by reference (module
    and qualified name) and imported by the worker.
    """

    kind = "process"

    def __init__(self, workers: int | None = None) -> None:
        super().__init__(workers or default_workers())
        methods = multiprocessing.get_all_start_methods()
        method = "forkserver" if "forkserver" in methods else "spawn"
        context = multiprocessing.get_context(method)
        if method == "forkserver":
            context.set_forkserver_preload(["uqmob.runner"])
        self._context = context
        #: Made on first use (processes start with the first task): :meth:`prepare` gives it an
        #: initializer that sets every worker up before it takes a task.
        self._pool: ProcessPoolExecutor | None = None

    def _started_pool(self, setup: bytes | None = None, ready: Any = None) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=self._context,
                initializer=_start_worker,
                initargs=(setup, ready),
            )
        return self._pool

    def prepare(self, setup: Callable[[], Any]) -> Preparation:
        """Start the workers now, each running ``setup()`` before its first task (see the base class).

        Workers already started (by an earlier study on this executor) run it as a task each.
        """
        import cloudpickle  # comes with Dask

        try:
            payload = cloudpickle.dumps(setup)
        except Exception:  # the batches say what cannot be pickled
            return Preparation()
        if self._pool is not None:
            pool = self._pool
            futures = [
                pool.submit(_call_pickled, _pickled(cloudpickle, _run_setup, setup))
                for _ in range(self.workers)
            ]
            return _FuturesPreparation(futures)
        ready = self._context.Queue()
        pool = self._started_pool(payload, ready)
        spawned: list[Future[Any]] = []

        def spawn() -> None:  # a task per worker starts them all (the first waits for the forkserver)
            spawned.extend(pool.submit(_no_op) for _ in range(self.workers))

        thread = threading.Thread(target=spawn, name="uqmob-start-workers", daemon=True)
        thread.start()
        return _WorkersReady(ready, self.workers, thread, spawned)

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        import cloudpickle  # comes with Dask

        pool = self._started_pool()
        futures: dict[Future[Any], int] = {}
        for i, item in enumerate(items):
            futures[pool.submit(_call_pickled, _pickled(cloudpickle, fn, item))] = i
        yield from _as_completed(futures)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


def _start_worker(setup: bytes | None, ready: Any) -> None:
    """Initializer of a worker process: one thread per numeric library, then the set-up, if any.

    The set-up's failure is put on ``ready`` as a message, never raised: an initializer that
    raises breaks the whole pool, and the batches report a real fault better.
    """
    one_thread_per_worker()
    if setup is None:
        return
    problem = ""
    try:
        import pickle

        pickle.loads(setup)()
    except Exception as exc:
        problem = f"a worker's set-up failed: {type(exc).__name__}: {exc}"
    finally:
        ready.put(problem)


def _no_op() -> None:
    """A task that only makes the pool start a worker."""


class _WorkersReady(Preparation):
    """Waits for every worker's initializer to report on ``ready``."""

    def __init__(
        self, ready: Any, workers: int, thread: threading.Thread, spawned: list[Future[Any]]
    ) -> None:
        self.ready, self.workers, self.thread, self.spawned = ready, workers, thread, spawned

    def wait(self, timeout: float | None = None) -> list[str]:
        import queue

        deadline = math.inf if timeout is None else time.monotonic() + timeout
        self.thread.join(None if timeout is None else timeout)
        problems: list[str] = []
        reported = 0
        while reported < self.workers:
            try:
                message = self.ready.get(timeout=max(0.0, min(0.5, deadline - time.monotonic())))
            except queue.Empty:
                broken = [f for f in self.spawned if f.done() and f.exception() is not None]
                if broken:  # the pool broke (a worker died): the batches will say so
                    problems.append(f"the worker processes failed to start: {broken[0].exception()}")
                    break
                if time.monotonic() >= deadline:
                    problems.append(
                        f"{self.workers - reported} of {self.workers} workers not ready after {timeout:g} s"
                    )
                    break
                continue
            reported += 1
            if message:
                problems.append(str(message))
        return problems


class _FuturesPreparation(Preparation):
    """Waits for set-up tasks (workers started before, or Dask's)."""

    def __init__(self, futures: list[Any]) -> None:
        self.futures = futures

    def wait(self, timeout: float | None = None) -> list[str]:
        from concurrent.futures import wait as wait_all

        done, pending = wait_all(self.futures, timeout=timeout)
        problems = [
            f"a worker's set-up failed: {type(e).__name__}: {e}" for f in done if (e := f.exception())
        ]
        if pending:
            problems.append(f"{len(pending)} of {len(self.futures)} workers not ready after {timeout:g} s")
        return problems


def _pickled(cloudpickle: Any, fn: Callable[[Any], Any], item: Any) -> bytes:
    """``cloudpickle.dumps((fn, item))``; what cannot be pickled is named in a :class:`SimulationError`."""
    try:
        return cloudpickle.dumps((fn, item))  # type: ignore[no-any-return]
    except Exception as exc:  # pickle raises TypeError, PicklingError, AttributeError, ... by object
        raise SimulationError(
            f"a task cannot be sent to the worker processes: {type(exc).__name__}: {exc} (everything a "
            "backend class holds must pickle; see docs/python.md, 'Backends without a package')"
        ) from exc


def _call_pickled(payload: bytes) -> Any:
    """``fn(item)`` for a ``cloudpickle``-d ``(fn, item)`` (in a worker process)."""
    import pickle

    try:
        fn, item = pickle.loads(payload)  # cloudpickle's output is ordinary pickle data
    except (ImportError, AttributeError) as exc:
        raise SimulationError(
            f"a worker process cannot rebuild its task ({type(exc).__name__}: {exc}): a class or "
            "function pickled by reference must be importable by its module and qualified name in "
            "the workers (see docs/python.md, 'Backends without a package')"
        ) from exc
    return fn(item)


def _as_completed(futures: dict[Any, int]) -> Iterator[tuple[int, Any]]:
    pending = set(futures)
    try:
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield futures[future], _result(future)
    finally:
        for future in pending:
            future.cancel()


def _result(future: Future[Any]) -> Any:
    try:
        return future.result()
    except Exception as exc:
        if isinstance(exc, SimulationError | UserInputError):
            raise
        raise SimulationError(f"a worker failed: {type(exc).__name__}: {exc}") from exc


class DaskExecutor(Executor):
    """Dask distributed: a :class:`~distributed.LocalCluster`, or an existing scheduler.

    Parameters
    ----------
    workers
        Worker processes of the local cluster (ignored with ``scheduler``).
    scheduler
        Address of a running scheduler, e.g. ``tcp://10.0.0.5:8786``; its workers must have
        uqmob and the study's backend installed.
    """

    kind = "dask"

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        from distributed import Client, LocalCluster

        self._cluster = None
        try:
            if scheduler:
                self._client = Client(scheduler, timeout="20s")
                self._wait_for_workers(scheduler)
                n = len(self._client.scheduler_info().get("workers", {}))
            else:
                n = workers or default_workers()
                self._cluster = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                    env=WORKER_THREAD_ENVIRON,
                )
                self._client = Client(self._cluster)
        except (OSError, TimeoutError, ValueError) as exc:
            if isinstance(exc, UserInputError):
                raise
            raise UserInputError(
                f"--scheduler {scheduler!r}: cannot connect: {exc}"
                + (" (an address looks like tcp://HOST:8786)" if isinstance(exc, ValueError) else "")
            ) from exc
        super().__init__(n)
        self.scheduler = scheduler

    def _wait_for_workers(self, scheduler: str) -> None:
        """A scheduler without workers would take batches and never run them: fail instead."""
        try:
            self._client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except TimeoutError as exc:
            self._client.close()
            raise UserInputError(
                f"--scheduler {scheduler!r}: no workers connected to {scheduler} within {WORKER_WAIT_S:g} s; "
                "start some with `dask worker ADDRESS`"
            ) from exc

    def prepare(self, setup: Callable[[], Any]) -> Preparation:
        """Run ``setup()`` on every worker connected now, one task pinned to each (see the base class)."""
        try:
            addresses = list(self._client.scheduler_info().get("workers", {}))
        except Exception:  # pragma: no cover - the scheduler went away: the batches will say so
            return Preparation()
        run = _OneNumbaThread(_run_setup) if self._cluster is not None else _run_setup
        futures = [
            self._client.submit(run, setup, workers=[address], allow_other_workers=False, pure=False)
            for address in addresses
        ]
        return _DaskPreparation(futures)

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        if self._cluster is not None:  # our own workers, started with WORKER_THREAD_ENVIRON
            fn = _OneNumbaThread(fn)
        futures = {self._client.submit(fn, item, pure=False): i for i, item in enumerate(items)}
        try:
            for future in as_completed(futures):
                try:
                    result = future.result()
                except Exception as exc:
                    if isinstance(exc, SimulationError | UserInputError):
                        raise
                    raise SimulationError(f"a Dask worker failed: {type(exc).__name__}: {exc}") from exc
                yield futures[future], result
        finally:
            self._client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def describe(self) -> str:
        where = self.scheduler or "local cluster"
        return f"dask ({where}, {self.workers} worker{'s' if self.workers != 1 else ''})"


class _DaskPreparation(Preparation):
    """Waits for the set-up tasks pinned to each Dask worker."""

    def __init__(self, futures: list[Any]) -> None:
        self.futures = futures

    def wait(self, timeout: float | None = None) -> list[str]:
        from distributed import wait as wait_all

        problems = []
        try:
            wait_all(self.futures, timeout=timeout)
        except TimeoutError:
            waiting = sum(1 for f in self.futures if not f.done())
            problems.append(f"{waiting} of {len(self.futures)} Dask workers not ready after {timeout:g} s")
        for future in self.futures:
            if future.status == "error":
                exc = future.exception()
                problems.append(f"a Dask worker's set-up failed: {type(exc).__name__}: {exc}")
        self.futures = []  # the scheduler may forget them
        return problems


def make_executor(kind: str = "serial", workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor named ``kind`` (one of :data:`EXECUTORS`).

    Examples
    --------
    >>> make_executor("threads")
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: unknown executor 'threads'; allowed: dask, process, serial
    """
    if workers is not None and workers < 1:
        raise UserInputError(f"--workers {workers}: must be at least 1")
    if scheduler and kind != "dask":
        raise UserInputError(f"--scheduler needs --executor dask (got --executor {kind})")
    if kind == "serial":
        return SerialExecutor(1)
    if kind == "process":
        return ProcessExecutor(workers)
    if kind == "dask":
        return DaskExecutor(workers, scheduler)
    from uqmob.errors import unknown_name_message

    raise UserInputError(unknown_name_message("executor", kind, EXECUTORS))
