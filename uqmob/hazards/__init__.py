"""Hazard and reachability probabilities from any method's output time series.

Knows nothing of rovers: a hazard reads outputs (``x``, ``y`` or any named output) over ``time``.

- :mod:`~uqmob.hazards.geometry` -- circles, polygons (checked simple), polylines;
- :mod:`~uqmob.hazards.kinds` -- obstacle, goal, corridor, limit, failed, each a limit state;
- :mod:`~uqmob.hazards.spec` -- the study file's ``[[hazards]]`` tables;
- :mod:`~uqmob.hazards.evaluate` -- first passage over time on many paths at once;
- :mod:`~uqmob.hazards.estimate` -- the estimators per method (:func:`estimate_hazards`);
- :mod:`~uqmob.hazards.intervals`, :mod:`~uqmob.hazards.subset`, :mod:`~uqmob.hazards.form`,
  :mod:`~uqmob.hazards.ellipse`, :mod:`~uqmob.hazards.paths` -- the pieces they use;
- :mod:`~uqmob.hazards.report` -- results, summary.json entries and netCDF variables.

See ``docs/hazards.md``.
"""

from uqmob.hazards.estimate import estimate_hazards
from uqmob.hazards.kinds import Corridor, Failed, Goal, Hazard, Limit, Obstacle
from uqmob.hazards.report import Estimate, HazardReport, method_hazards_summary, with_hazards
from uqmob.hazards.spec import ANY, HazardSpec, parse_hazards, study_hazard_problems

__all__ = [
    "ANY",
    "Corridor",
    "Estimate",
    "Failed",
    "Goal",
    "Hazard",
    "HazardReport",
    "HazardSpec",
    "Limit",
    "Obstacle",
    "estimate_hazards",
    "method_hazards_summary",
    "parse_hazards",
    "study_hazard_problems",
    "with_hazards",
]
