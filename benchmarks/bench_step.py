"""What ``dt_s = "auto"`` costs: the step search of the paper's Case A against the study's own time.

The search runs once, in the backend's warm-up, before the first batch: the nominal inputs and each
input at its 0.1 % and 99.9 % quantiles (``uqmob.runner.probe_inputs``), at 20 ms and 10 ms (the
default step converges here, so one halving decides). Target (issue 14): at most 10 % of the Case A
study's wall time. Both are measured in this process after the kernels are compiled (compiling is
``bench_first_run``'s business), the study with its step choice already made.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _common import row, write_results

from uqmob.runner import probe_inputs, run_study
from uqmob.study import load_study

ROOT = Path(__file__).parent.parent


def main() -> None:
    study = load_study(ROOT / "studies" / "paper-case-a-lunar.toml")
    backend = study.make_backend()
    scenario = dict(study.scenario)
    probes = probe_inputs(study.parameter_space())
    backend.simulate(probes, {**scenario, "duration_s": 1.0, "dt_s": 0.02})  # compile outside the timings
    t0 = time.perf_counter()
    chosen = backend.warm_up(scenario, inputs=probes)
    search_s = time.perf_counter() - t0
    out = Path(tempfile.mkdtemp())
    try:
        t0 = time.perf_counter()
        run_study(study, out, report=False)
        study_s = time.perf_counter() - t0
    finally:
        shutil.rmtree(out)
    share = search_s / study_s
    rows = [
        row(f"Case A step search ({probes.sizes['sample']} probes x 60 s)", search_s, "s"),
        row("Case A study (612 runs, no report), step already chosen", study_s, "s"),
        row("step search / Case A study wall time", 100 * share, "%", "<= 10", share <= 0.10),
    ]
    write_results("step_choice", rows, notes=f"Chosen: {chosen}.")


if __name__ == "__main__":
    main()
