"""Shared helpers for benchmark scripts: every script writes benchmarks/results/<area>.json.

``benchmarks/run_all.py`` runs every ``bench_*.py`` and renders ``docs/benchmarks.md`` from the JSON
files, with the machine and the date.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results"


def best_time(fn: Callable[[], Any], repeat: int = 3) -> float:
    """Best wall time of ``repeat`` calls of ``fn`` in seconds (the least disturbed run)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def row(what: str, measured: float, unit: str, target: str = "", ok: bool | None = None) -> dict[str, Any]:
    """One line of the benchmarks table."""
    return {"what": what, "measured": measured, "unit": unit, "target": target, "ok": ok}


def write_results(area: str, rows: list[dict[str, Any]], notes: str = "") -> Path:
    """Write one area's rows to benchmarks/results/<area>.json and print them."""
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"{area}.json"
    payload = {"area": area, "date": time.strftime("%Y-%m-%d"), "rows": rows, "notes": notes}
    path.write_text(json.dumps(payload, indent=2) + "\n")
    for r in rows:
        flag = "" if r["ok"] is None else ("PASS" if r["ok"] else "MISS")
        print(f"{area:16s} {r['what']:60s} {r['measured']:12.4g} {r['unit']:6s} {r['target']:12s} {flag}")
    return path
