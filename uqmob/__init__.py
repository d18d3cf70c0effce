"""uqmob: statistical mobility prediction for rovers in uncertain terrain.

The core package is generic: it propagates uncertain inputs through any registered
:class:`~uqmob.backend.Backend` with Monte Carlo, Latin hypercube or polynomial chaos,
and knows nothing about rovers.

The Python API (``docs/python.md``): :func:`load_study`, :func:`run`, :func:`open_results`
(:mod:`uqmob.api`) and :func:`register_backend` (:mod:`uqmob.registry`). They are imported on
first use, so ``import uqmob`` stays quick (the CLI imports only what a command needs).
"""

import importlib
import os
from typing import Any

# numba's OpenMP thread pool (uqmob's surrogate kernels, the backends' batched kernels) busy-waits
# after every parallel region by default. When another process keeps a core busy, the spinning
# threads take the cores the work needs: a batched rover step ran 8x slower than in one thread.
# Passive waiting costs microseconds per region. Set before any pool starts; the user's setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from uqmob.errors import (
    BackendNotFound,
    ConformanceError,
    ParameterError,
    ScenarioError,
    SimulationError,
    StudyError,
    UqmobError,
    UserInputError,
)

__version__ = "0.1.0.dev0"

#: Public names imported on first use: name -> module.
_LAZY = {
    "load_study": "uqmob.api",
    "run": "uqmob.api",
    "open_results": "uqmob.api",
    "StudyResults": "uqmob.study_results",
    "Surrogate": "uqmob.study_results",
    "register_backend": "uqmob.registry",
    "load_backend": "uqmob.registry",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # once imported, an ordinary attribute
        return value
    raise AttributeError(f"module 'uqmob' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})


__all__ = [
    "BackendNotFound",
    "ConformanceError",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
    "StudyError",
    "StudyResults",
    "Surrogate",
    "UqmobError",
    "UserInputError",
    "__version__",
    "load_backend",
    "load_study",
    "open_results",
    "register_backend",
    "run",
]
