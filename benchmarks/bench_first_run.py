"""Benchmark of a new user's first steps: a fresh clone's ``make install`` and first ``make demo``.

No caches: the clone is made from this repository's committed HEAD into a temporary folder, pip runs
with ``PIP_NO_CACHE_DIR=1`` (every package comes from the registry), numba compiles into a fresh
``NUMBA_CACHE_DIR`` and matplotlib builds its font list in a fresh ``MPLCONFIGDIR``. The first
``make demo`` is timed as a whole and split by a ``sitecustomize`` module put on ``PYTHONPATH`` for
that command only (the command itself is unchanged):

- import: top-level ``import`` statements (nested ones count in their parent), numba compiling
  inside an import taken out;
- compile: numba's compile events at the top of the call stack (each includes its callees);
- warm-up: the runner's call of the backend's ``warm_up`` (the numba compiling and numpy-rover's
  automatic time step), compiling taken out;
- study: the method times the CLI prints (``summary.json``'s ``wall_time_s``);
- report: the runner's ``finish`` (``summary.json``, ``report.md``, its tables and figures);
- rest: the remainder (result files, start-up).

A second ``make demo`` (caches warm, a fresh output folder) gives the warm time beside it.

Run: ``.venv/bin/python benchmarks/bench_first_run.py`` (a few minutes: it downloads every
dependency). ``--repo DIR --skip-install`` times the first run of an existing checkout instead (its
``.venv`` as it is; no clone, no install), to try the measurement itself.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))

from _common import row, write_results

ROOT = Path(__file__).resolve().parent.parent
DEMO_STUDY = "studies/demo-lunar-quick.toml"
DEMO_OUT = "out/demo"
FIRST_RUN_TARGET_S = 40.0
COMPILE_TARGET_S = 30.0

# Imported by the interpreter of the timed `make demo` (PYTHONPATH); writes $UQMOB_BENCH_TIMINGS at exit.
SITECUSTOMIZE = textwrap.dedent(
    """
    import atexit, builtins, json, os, sys, time

    _start = time.perf_counter()
    _t = dict.fromkeys(
        ("import_s", "compile_s", "compile_cpu_s", "warm_up_s", "compile_in_warm_up_s", "finish_s"), 0.0
    )
    _compiles = {}
    _stack = []
    _depth = [0]
    _hooked = {"numba": False, "runner": False}
    _real_import = builtins.__import__


    def _listen_to_numba():
        from numba.core import event

        class Listener(event.Listener):
            def on_start(self, ev):
                _stack.append((time.perf_counter(), time.thread_time()))

            def on_end(self, ev):
                wall, cpu = _stack.pop()
                elapsed = time.perf_counter() - wall
                if not _stack:
                    _t["compile_s"] += elapsed
                    _t["compile_cpu_s"] += time.thread_time() - cpu
                    f = ev.data["dispatcher"].py_func
                    name = f"{f.__module__}.{f.__qualname__}"
                    _compiles[name] = _compiles.get(name, 0.0) + elapsed

        event.register("numba:compile", Listener())


    def _time_warm_up():
        runner = sys.modules["uqmob.runner"]
        inner = runner.warm_up_backend

        def warm_up_backend(*args, **kwargs):
            t0, c0 = time.perf_counter(), _t["compile_s"]
            try:
                return inner(*args, **kwargs)
            finally:
                _t["warm_up_s"] += time.perf_counter() - t0
                _t["compile_in_warm_up_s"] += _t["compile_s"] - c0

        # called where it is defined (uqmob.design_runs, re-exported by the runner) or by the runner
        for name in ("uqmob.design_runs", "uqmob.runner"):
            module = sys.modules.get(name)
            if module is not None and getattr(module, "warm_up_backend", None) is inner:
                module.warm_up_backend = warm_up_backend
        finish = runner.finish

        def timed_finish(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return finish(*args, **kwargs)
            finally:
                _t["finish_s"] += time.perf_counter() - t0

        runner.finish = timed_finish


    def _import(*args, **kwargs):
        top = _depth[0] == 0
        if top:
            t0, c0 = time.perf_counter(), _t["compile_s"]
        _depth[0] += 1
        try:
            return _real_import(*args, **kwargs)
        finally:
            _depth[0] -= 1
            numba = sys.modules.get("numba")
            if not _hooked["numba"] and numba is not None and hasattr(numba, "njit"):
                _hooked["numba"] = True
                _listen_to_numba()
            if top:
                _t["import_s"] += time.perf_counter() - t0 - (_t["compile_s"] - c0)
                if not _hooked["runner"] and "uqmob.runner" in sys.modules:
                    runner = sys.modules["uqmob.runner"]
                    if hasattr(runner, "warm_up_backend"):
                        _hooked["runner"] = True
                        _time_warm_up()


    builtins.__import__ = _import


    @atexit.register
    def _write():
        _t["process_s"] = time.perf_counter() - _start
        _t["process_cpu_s"] = time.process_time()
        _t["compiles"] = _compiles
        with open(os.environ["UQMOB_BENCH_TIMINGS"], "w") as f:
            json.dump(_t, f)
    """
)


def sh(cmd: list[str], cwd: Path, env: dict[str, str]) -> float:
    """Run ``cmd`` (output shown), fail loudly on a non-zero exit; its wall time [s]."""
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, env=env, check=True)
    return time.perf_counter() - t0


def load() -> float:
    return os.getloadavg()[0]


def largest_packages(site: Path, n: int = 8) -> list[tuple[str, float]]:
    """The ``n`` largest entries of ``site`` (a site-packages folder) by size on disk [MB]."""
    out = subprocess.run(["du", "-sk", *map(str, site.iterdir())], capture_output=True, text=True, check=True)
    sizes = [
        (Path(p).name, int(k) / 1024) for k, p in (line.split("\t", 1) for line in out.stdout.splitlines())
    ]
    return sorted(sizes, key=lambda s: -s[1])[:n]


def timed_demo(repo: Path, env: dict[str, str], scratch: Path) -> tuple[float, dict[str, Any]]:
    """One instrumented ``make demo`` in ``repo``: its wall time and the split (see the module docs)."""
    hook = scratch / "hook"
    hook.mkdir(exist_ok=True)
    (hook / "sitecustomize.py").write_text(SITECUSTOMIZE)
    timings = scratch / "timings.json"
    run_env = {**env, "PYTHONPATH": str(hook), "UQMOB_BENCH_TIMINGS": str(timings)}
    shutil.rmtree(repo / DEMO_OUT, ignore_errors=True)
    wall = sh(["make", "demo"], repo, run_env)
    split = json.loads(timings.read_text())
    summary = json.loads((repo / DEMO_OUT / "summary.json").read_text())
    split["study_s"] = sum(m["wall_time_s"] for m in summary["methods"].values())
    return wall, split


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repo", type=Path, help="time this checkout instead of a fresh clone")
    parser.add_argument("--skip-install", action="store_true", help="with --repo: use its .venv as it is")
    args = parser.parse_args(argv)
    scratch = Path(tempfile.mkdtemp(prefix="uqmob-first-run-"))
    load_start = load()
    try:
        env = {
            **os.environ,
            "PIP_NO_CACHE_DIR": "1",
            "NUMBA_CACHE_DIR": str(scratch / "numba-cache"),
            "MPLCONFIGDIR": str(scratch / "matplotlib"),
            "PYTHON": getattr(sys, "_base_executable", sys.executable),
        }
        for name in ("VIRTUAL_ENV", "PYTHONPATH", "NUMBA_NUM_THREADS"):
            env.pop(name, None)
        if args.repo is None:
            repo = scratch / "uqmob"
            subprocess.run(["git", "clone", "--quiet", str(ROOT), str(repo)], check=True)
        else:
            repo = args.repo.resolve()
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=repo, capture_output=True, text=True, check=True
        ).stdout.strip()
        rows = []
        install_s = None
        if not args.skip_install:
            install_s = sh(["make", "install", f"PYTHON={env['PYTHON']}"], repo, env)
        site = next((repo / ".venv" / "lib").glob("python3*/site-packages"))
        packages = subprocess.run(
            [str(repo / ".venv" / "bin" / "python"), "-m", "pip", "list", "--format=json"],
            capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        n_packages = len(json.loads(packages))
        first_s, split = timed_demo(repo, env, scratch)
        warm_s, warm_split = timed_demo(repo, env, scratch)
        compile_s = split["compile_s"]
        warm_up_other = split["warm_up_s"] - split["compile_in_warm_up_s"]
        report_s = split.get("finish_s", 0.0)
        rest = first_s - split["import_s"] - compile_s - warm_up_other - split["study_s"] - report_s
        if install_s is not None:
            rows.append(row("fresh clone: make install (no pip cache)", install_s, "s"))
        first_target, compile_target = f"< {FIRST_RUN_TARGET_S:g} s", f"< {COMPILE_TARGET_S:g} s"
        rows += [
            row("installed packages (pip list, dev extra included)", n_packages, ""),
            row(
                "first make demo, no numba cache: wall time",
                first_s,
                "s",
                first_target,
                first_s < FIRST_RUN_TARGET_S,
            ),
            row("  import (top-level imports)", split["import_s"], "s"),
            row("  numba compiling", compile_s, "s", compile_target, compile_s < COMPILE_TARGET_S),
            row("  numba compiling, CPU time (~ its wall time when idle)", split["compile_cpu_s"], "s"),
            row("  warm-up besides compiling (automatic time step)", warm_up_other, "s"),
            row("  study (the method times)", split["study_s"], "s"),
            row("  summary, report and figures (the runner's finish)", report_s, "s"),
            row("  rest (result files, start-up)", rest, "s"),
            row("  CPU time of the uqmob process (all threads)", split["process_cpu_s"], "s"),
            row("second make demo (caches warm): wall time", warm_s, "s"),
            row("  its import", warm_split["import_s"], "s"),
            row("  its study (the method times)", warm_split["study_s"], "s"),
            row("  its summary, report and figures", warm_split.get("finish_s", 0.0), "s"),
        ]
        top = sorted(split["compiles"].items(), key=lambda kv: -kv[1])[:6]
        sizes = largest_packages(site)
        notes = (
            f"{'Checkout' if args.repo else 'Clone'} of commit {commit}; "
            f"{'make install with PIP_NO_CACHE_DIR=1, ' if install_s else ''}"
            "fresh NUMBA_CACHE_DIR and MPLCONFIGDIR; the first make demo split by a sitecustomize hook "
            "(benchmarks/bench_first_run.py's docstring says how). Largest compiles (s, each with its "
            "callees): " + ", ".join(f"{name.rsplit('.', 1)[-1]} {t:.1f}" for name, t in top) + ". "
            "Largest installed packages (MB): " + ", ".join(f"{name} {mb:.0f}" for name, mb in sizes) + ". "
            f"Load average (1 min) {load_start:.1f} at the start and {load():.1f} at the end on "
            f"{os.cpu_count()} cores (other jobs share the machine; wall times scale with it)."
        )
        write_results("first_run", rows, notes)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
