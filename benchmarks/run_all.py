"""Run every benchmarks/bench_*.py and render docs/benchmarks.md with the machine and the date.

Usage: ``python benchmarks/run_all.py [bench_name ...]`` (default: all). Each script writes its
own JSON file in benchmarks/results/; the page is rebuilt from all JSON files present, so a
partial run keeps the other areas' last results (each with its own date). ``first_run`` clones this
repository and installs it from the package registry (a few minutes, with the network).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).parent
DOC = HERE.parent / "docs" / "benchmarks.md"


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        mem_kb = int(Path("/proc/meminfo").read_text().split()[1])
        mem = f"{mem_kb / 2**20:.0f} GiB"
    except (OSError, ValueError, IndexError):
        mem = "unknown memory"
    return f"{cpu}, {os.cpu_count()} cores, {mem}, Python {platform.python_version()}, {platform.system()}"


def render() -> str:
    lines = [
        "# Benchmarks",
        "",
        "Written by `make bench` (`benchmarks/run_all.py`); do not edit by hand.",
        "",
        f"Machine: {machine()}. Page rendered {time.strftime('%Y-%m-%d %H:%M %Z')}.",
        "",
    ]
    for path in sorted((HERE / "results").glob("*.json")):
        lines += render_area(json.loads(path.read_text()))
    return "\n".join(lines)


def render_area(data: dict) -> list[str]:
    """One area's section of the page (lines), from its results JSON."""
    lines = [f"## {data['area']} (measured {data['date']})", ""]
    lines += ["| what | measured | target | status |", "|---|---|---|---|"]
    for r in data["rows"]:
        status = "" if r["ok"] is None else ("pass" if r["ok"] else "**miss**")
        lines.append(f"| {r['what']} | {r['measured']:.4g} {r['unit']} | {r['target']} | {status} |")
    if data.get("notes"):
        lines += ["", data["notes"]]
    lines.append("")
    return lines


def main(argv: list[str]) -> int:
    scripts = sorted(HERE.glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if s.stem in argv or s.stem.removeprefix("bench_") in argv]
    failed = []
    for script in scripts:
        print(f"== {script.name}", flush=True)
        if subprocess.call([sys.executable, str(script)]) != 0:
            failed.append(script.name)
    DOC.parent.mkdir(exist_ok=True)
    DOC.write_text(render())
    print(f"wrote {DOC}")
    if failed:
        print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
