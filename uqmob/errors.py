"""The error hierarchy: a user's mistake versus a failure while running.

A :class:`UserInputError` is something the user can fix by editing a study file, a parameter
definition or a command line; the CLI prints its message alone (no traceback) and exits with 2.
A :class:`SimulationError` is a failure while running; the CLI exits with 1. Both derive from
:class:`UqmobError` so callers can catch everything uqmob raises in one place.
"""

from __future__ import annotations

import difflib
import json
import re
from collections.abc import Iterable


class UqmobError(Exception):
    """Base class of every error uqmob raises on purpose."""


class UserInputError(UqmobError, ValueError):
    """A mistake in what the user gave us: one clear message, no traceback."""


class StudyError(UserInputError):
    """A study file is invalid. ``problems`` lists every problem found, each one line.

    Examples
    --------
    >>> err = StudyError(["study.toml: [study].seed = 'x': must be an integer"])
    >>> print(err)
    study.toml: [study].seed = 'x': must be an integer
    """

    def __init__(self, problems: Iterable[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class ParameterError(UserInputError):
    """An uncertain parameter is badly defined or unknown to the backend."""


class ScenarioError(UserInputError):
    """A scenario key or value is not accepted by the backend."""


class BackendNotFound(UserInputError, LookupError):
    """No installed backend has the requested name."""


class SimulationError(UqmobError, RuntimeError):
    """A failure while running a simulation or fitting (not the user's input)."""


class ConformanceError(AssertionError):
    """A backend failed a :mod:`uqmob.testing` conformance check; the message names the check."""


def did_you_mean(value: str, allowed: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest allowed name, or ``""``.

    Examples
    --------
    >>> did_you_mean("cohesoin", ["cohesion", "friction_angle"])
    " (did you mean 'cohesion'?)"
    >>> did_you_mean("X3", ["x1", "x2", "x3"])  # a name that differs only in case
    " (did you mean 'x3'?)"
    """
    allowed = list(allowed)
    close = difflib.get_close_matches(str(value), allowed, n=1, cutoff=0.6)
    close = close or [a for a in allowed if str(a).lower() == str(value).lower()][:1]
    return f" (did you mean {close[0]!r}?)" if close else ""


def unknown_name_message(kind: str, value: str, allowed: Iterable[str]) -> str:
    """One-line message for an unknown name, listing what is allowed with a did-you-mean.

    Examples
    --------
    >>> unknown_name_message("parameter", "cohesoin", ["cohesion", "friction_angle"])
    "unknown parameter 'cohesoin' (did you mean 'cohesion'?); allowed: cohesion, friction_angle"
    """
    allowed = sorted(allowed)
    return (
        f"unknown {kind} {value!r}{did_you_mean(value, allowed)}; allowed: {', '.join(allowed) or '(none)'}"
    )


def toml_key(name: object) -> str:
    """A key as it must be written in TOML: bare if it can be, else quoted.

    Examples
    --------
    >>> toml_key("friction_angle"), toml_key("friction angle")
    ('friction_angle', '"friction angle"')
    """
    text = str(name)
    return text if re.fullmatch(r"[A-Za-z0-9_-]+", text) else json.dumps(text, ensure_ascii=False)
