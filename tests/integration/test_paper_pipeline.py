"""`make paper`'s pipeline end to end, in its quick mode (2 s traverses, a dozen runs per method)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

PAPER = Path(__file__).resolve().parents[2] / "paper" / "reproduce.py"


@pytest.mark.slow
def test_quick_paper_reproduction_writes_every_table(tmp_path: Path) -> None:
    sys.path.insert(0, str(PAPER.parent))
    try:
        spec = importlib.util.spec_from_file_location("paper_reproduce", PAPER)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # its dataclasses look their module up while being defined
        spec.loader.exec_module(module)
        docs, work = tmp_path / "docs", tmp_path / "work"
        assert module.main(["--docs", str(docs), "--work", str(work), "--executor", "serial", "--quick"]) == 0
    finally:
        sys.path.remove(str(PAPER.parent))
        sys.modules.pop("paper_reproduce", None)
    text = (docs / "paper-reproduction.md").read_text()
    for heading in ("Table III", "Table IV", "Where our numbers differ from the paper's"):
        assert heading in text
    rows = [line for line in text.splitlines() if line.startswith(("| A | ", "| B | "))]
    choice_rows = [r for r in rows if "defaults (ours)" in r or "exit angle" in r]
    assert len(choice_rows) == 4
    for row in choice_rows:  # dt column: the study's step or a halving of it; the change under 1 mm
        cells = [c.strip() for c in row.strip("|").split("|")]
        dt, change = float(cells[-2]), float(cells[-1])
        assert dt in (0.02, 0.01, 0.005, 0.0025, 0.00125) and (change < 1.0 or dt == 0.00125)
    assert (docs / "figures" / "paper" / "case-a-paths.png").stat().st_size > 10_000
