"""``DIR/report.md``: the study's report, with PNG figures and CSV tables beside it.

Sections follow the paper: run counts and timing (Table III), orientation and wheel slip
(Table IV), final-position differences between methods, paths with confidence ellipses
(Figs. 6-7) and the measured path's coverage, and Sobol indices over time. A section whose
outputs the backend does not have is replaced by a note, so the report works for any backend.
"""

from uqmob.report.markdown import write_report

__all__ = ["write_report"]
