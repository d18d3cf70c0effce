"""uqmob: statistical mobility prediction for rovers in uncertain terrain.

The core package is generic: it propagates uncertain inputs through any registered
:class:`~uqmob.backend.Backend` with Monte Carlo, Latin hypercube or polynomial chaos,
and knows nothing about rovers.
"""

import os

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

__all__ = [
    "BackendNotFound",
    "ConformanceError",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
    "StudyError",
    "UqmobError",
    "UserInputError",
    "__version__",
]
