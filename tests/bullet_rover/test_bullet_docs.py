"""The two-backend example in docs/backends.md runs as printed and both backends agree in it."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

DOC = Path(__file__).parents[2] / "docs" / "backends.md"


def test_doc_example_runs_and_the_backends_agree() -> None:
    examples = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    blocks = [b for b in examples if "bullet-rover" in b]
    assert blocks, "docs/backends.md has no bullet-rover example"
    printed, namespace = io.StringIO(), {}
    with contextlib.redirect_stdout(printed):
        exec(compile(blocks[0], str(DOC), "exec"), namespace)
    assert printed.getvalue().startswith("largest difference in y: ")
    for out in namespace["outs"].values():
        assert out["status"].values.tolist() == ["ok", "ok"]
    assert 0.0 < float(namespace["gap"]) < 2e-4  # m: different engines, the same traverse
