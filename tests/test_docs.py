"""Every Python example in the docs runs as printed.

Pages written as doctests (``>>>``) run through ``--doctest-glob``; this module runs the plain
```python blocks of the pages listed here, each page's blocks in order in one namespace, in a
temporary working directory so examples that write files leave nothing behind. (docs/backends.md is
checked by tests/foundation/test_docs_examples.py and tests/bullet_rover/test_bullet_docs.py,
because its blocks are modules of a user's package.)
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

DOCS = Path(__file__).parents[1] / "docs"
PAGES = ["uq.md"]  # uq-sparse.md is written as doctests (its values are asserted)


def python_blocks(page: Path) -> list[str]:
    """The ```python blocks of a page that are not doctests (those run through --doctest-glob)."""
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    return [b for b in blocks if not b.lstrip().startswith(">>>")]


@pytest.mark.parametrize("page", PAGES)
def test_page_examples_run(page: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(DOCS / page)
    assert blocks, f"docs/{page} has no python example"
    namespace: dict = {"__name__": f"docs_{page.replace('.', '_').replace('-', '_')}"}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/{page} (block {i + 1})", "exec"), namespace)
