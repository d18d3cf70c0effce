"""Study files: a declarative TOML description of a UQ study, validated before anything runs.

See ``docs/study-files.md`` for every key. :func:`load_study` returns a :class:`Study` or raises
:class:`~uqmob.errors.StudyError` listing every problem at once.
"""

from uqmob.study.loader import Analysis, Study, load_study, measured_path_problem, parse_study
from uqmob.study.schema import METHOD_KINDS, MethodSection, StudyFile

__all__ = [
    "METHOD_KINDS",
    "Analysis",
    "MethodSection",
    "Study",
    "StudyFile",
    "load_study",
    "measured_path_problem",
    "parse_study",
]
