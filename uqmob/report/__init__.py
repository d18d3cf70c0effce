"""``DIR/report.md``: the study's report, with PNG figures and CSV tables beside it.

The report opens with warnings about poor PCE surrogates and a Study section saying what was
simulated (backend and options, scenario, uncertain parameters, methods). The sections after it
follow Ishigami, Kewlani & Iagnemma, "Statistical Mobility Prediction for Planetary Surface
Exploration Rovers in Uncertain Terrain": run counts and timing (Table III), orientation and wheel
slip (Table IV), final-position differences between methods, paths with confidence ellipses
(Figs. 6-7) and the measured path's coverage; then each PCE's leave-one-out error, Sobol indices
over time and the final statistics. A section whose outputs the backend does not have is replaced
by a note, so the report works for any backend.
"""

from uqmob.report.markdown import write_report

__all__ = ["write_report"]
