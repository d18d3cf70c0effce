"""`make paper`'s pipeline end to end, in its quick mode (2 s traverses, a dozen runs per method).

Besides the pages and figures, the reproduced numbers are held to bounds taken from the paper
(``paper/published.py``) and from the documented reproduction (``docs/paper-reproduction.md``),
never re-derived from the code under test:

- roll at the end of the traverse: 10.1 deg in the paper's Case A (Table IV), 10.0 and 10.1 deg in
  the documented reproduction of Cases A and B: the 10 deg side slope sets it. Held to 0.5 deg.
- SRSM and SMC agree (the paper's point): their final mean positions are within the documented
  bound max(3 mm, two standard errors of the SMC mean) (paper: 1 and 2 mm apart), and SRSM's mean
  yaw, slip ratio and slip angle lie within SMC's mean +- 2 sigma (how Table IV reports them).
"""

from __future__ import annotations

import importlib.util
import json
import math
import re
import sys
from pathlib import Path

import pytest

PAPER = Path(__file__).resolve().parents[2] / "paper" / "reproduce.py"
sys.path.insert(0, str(PAPER.parent))
from published import FINAL_DIFFERENCE_M, TABLE_IV  # noqa: E402  (paper/ is no package)

sys.path.remove(str(PAPER.parent))

#: Roll at the end of the traverse [deg]: paper Case A (Table IV), documented reproduction A and B.
ROLL_DEG = {"a": TABLE_IV["a"]["roll"][0], "b": 10.1}
ROLL_TOLERANCE_DEG = 0.5
#: The documented bound on the SRSM-SMC distance of the final mean positions [m].
FLOOR_M = 0.003


def check_reproduced_numbers(docs: Path, work: Path) -> None:
    """The reproduced numbers of a ``paper/reproduce.py`` run within the bounds above."""
    text = (docs / "paper-reproduction.md").read_text()
    stated = re.findall(r"SRSM vs SMC final mean position: ([\d.]+) mm apart .*? = ([\d.]+) mm\.", text)
    assert len(stated) == 2, "one SRSM-SMC distance per case"
    for (apart_mm, bound_mm), case in zip(stated, ("a", "b"), strict=True):
        methods = json.loads((work / f"case-{case}" / "summary.json").read_text())["methods"]
        smc, srsm = methods["smc"]["final"], methods["srsm"]["final"]
        for name, run in (("smc", smc), ("srsm", srsm)):
            assert abs(run["roll"]["mean"] - ROLL_DEG[case]) < ROLL_TOLERANCE_DEG, (case, name, run["roll"])
        # the distance the page states is the summaries' distance, and within the documented bound
        distance = math.hypot(smc["x"]["mean"] - srsm["x"]["mean"], smc["y"]["mean"] - srsm["y"]["mean"])
        assert float(apart_mm) == pytest.approx(1000 * distance, abs=0.006)
        two_se = 2 * math.hypot(smc["x"]["mean_standard_error"], smc["y"]["mean_standard_error"])
        bound = max(FLOOR_M, two_se)
        assert float(bound_mm) == pytest.approx(1000 * bound, abs=0.006)
        assert distance <= bound, (case, distance, bound, FINAL_DIFFERENCE_M[case])
        for name in ("yaw", "slip_ratio", "slip_angle"):
            mean_smc, mean_srsm, std_smc = (
                value["front_left"] if isinstance(value, dict) else value
                for value in (smc[name]["mean"], srsm[name]["mean"], smc[name]["std"])
            )
            assert abs(mean_srsm - mean_smc) <= 2 * std_smc, (case, name, mean_srsm, mean_smc, std_smc)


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
    check_reproduced_numbers(docs, work)
