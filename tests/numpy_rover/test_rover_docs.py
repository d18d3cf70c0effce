"""The examples in docs/rover.md run as printed, and its figures exist."""

from __future__ import annotations

import doctest
from pathlib import Path

DOCS = Path(__file__).parents[2] / "docs"


def test_rover_page_examples_run_as_printed() -> None:
    result = doctest.testfile(str(DOCS / "rover.md"), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 6
    assert result.failed == 0


def test_rover_page_figures_are_committed() -> None:
    text = (DOCS / "rover.md").read_text()
    for name in ("traverse_lunar-simulant.png", "traverse_toyoura-sand.png", "step_size.png"):
        assert f"figures/rover/{name}" in text
        assert (DOCS / "figures" / "rover" / name).stat().st_size > 5_000
