"""uqmob: statistical mobility prediction for rovers in uncertain terrain.

The core package is generic: it propagates uncertain inputs through any registered
:class:`~uqmob.backend.Backend` with Monte Carlo, Latin hypercube or polynomial chaos,
and knows nothing about rovers.
"""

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
