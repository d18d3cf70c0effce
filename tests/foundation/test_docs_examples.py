"""The backend examples in docs/backends.md run as printed and pass the conformance suite."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest
import xarray as xr

from uqmob.testing import check_backend

DOC = Path(__file__).parents[2] / "docs" / "backends.md"


def test_backend_examples_conform(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)
    # A real module on disk, so the classes pickle by reference as they would in a user's package.
    (tmp_path / "docs_backend_example.py").write_text(blocks[0] + "\n" + blocks[1])
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("docs_backend_example")
    for cls_name in ("SpringDrop", "Cantilever"):
        check_backend(getattr(module, cls_name)())
    out = module.SpringDrop().simulate(xr.Dataset({"mass": ("sample", [10.0, 20.0])}), {})
    assert out["sinkage"].values.tolist() == [10.0 * 1.62 / 2.0e4, 20.0 * 1.62 / 2.0e4]
