"""Whether ``[analysis]`` names outputs and a wheel that a backend's output Dataset has.

Asked twice: by ``uqmob validate`` of a backend's ``output_template`` (before anything runs), and
by the runner of the first batch that comes back (for backends without a template).
"""

from __future__ import annotations

from typing import Any

import xarray as xr

from uqmob.contract import STATUS, WHEEL
from uqmob.errors import did_you_mean
from uqmob.store import RUN_KEY

#: Variables the runner adds to a backend's outputs; they are not outputs of the model.
BOOKKEEPING = (RUN_KEY, "compute_time_s")


def analysis_output_problems(source: str, backend: str, analysis: Any, outputs: xr.Dataset) -> list[str]:
    """One line per ``[analysis].outputs`` entry or ``.wheel`` that ``outputs`` lacks.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace
    >>> out = xr.Dataset({"x": (("sample", "wheel"), np.zeros((0, 2)))}, coords={"wheel": ["left", "right"]})
    >>> analysis = SimpleNamespace(outputs=["xx"], wheel="lef")
    >>> for line in analysis_output_problems("s.toml", "b", analysis, out):
    ...     print(line)
    s.toml: [analysis].outputs[0] = 'xx': backend 'b' has no such output (did you mean 'x'?); outputs: x
    s.toml: [analysis].wheel = 'lef': not a wheel of backend 'b' (did you mean 'left'?); wheels: left, right
    """
    available = [str(v) for v in outputs.data_vars if v not in (STATUS, *BOOKKEEPING)]
    problems = []
    for i, name in enumerate(analysis.outputs or ()):
        if name not in available:
            problems.append(
                f"{source}: [analysis].outputs[{i}] = {name!r}: backend {backend!r} has no such "
                f"output{did_you_mean(name, available)}; outputs: {', '.join(available)}"
            )
    wheel = analysis.wheel
    if wheel is not None:
        wheels = [str(w) for w in outputs[WHEEL].values] if WHEEL in outputs.coords else []
        if wheel not in wheels:
            problems.append(
                f"{source}: [analysis].wheel = {wheel!r}: not a wheel of backend {backend!r}"
                f"{did_you_mean(wheel, wheels)}; wheels: {', '.join(wheels) or '(no wheel dim)'}"
            )
    return problems
