"""Turn pydantic validation errors into uqmob's one-line-per-problem messages.

Each line names the file, the key path as it is written in TOML (``[study].seed``,
``methods[1].kind``, ``[parameters.cohesion].std``), the value found and what is allowed, with a
did-you-mean for a misspelt key or name.
"""

from __future__ import annotations

import typing
from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel, ValidationError

from uqmob.errors import did_you_mean, toml_key


def key_path(loc: Sequence[str | int]) -> str:
    """Write a pydantic location the way a TOML user reads it.

    Examples
    --------
    >>> key_path(("study", "seed")), key_path(("methods", 1, "kind")), key_path(("parameters", "cohesion"))
    ('[study].seed', 'methods[1].kind', '[parameters.cohesion]')
    >>> key_path(("parameters", "cohesion", "std")), key_path(("studdy",))
    ('[parameters.cohesion].std', '[studdy]')
    >>> key_path(("parameters", "friction angle"))  # quoted, as the file must spell it
    '[parameters."friction angle"]'
    """
    if not loc:
        return "(top level)"
    head, *rest = loc
    if rest and isinstance(rest[0], int):
        text = f"{toml_key(head)}[{rest[0]}]"
        rest = rest[1:]
    elif head == "parameters" and rest:
        text = f"[parameters.{toml_key(rest[0])}]"
        rest = rest[1:]
    else:
        text = f"[{toml_key(head)}]"
    for part in rest:
        text += f"[{part}]" if isinstance(part, int) else f".{toml_key(part)}"
    return text


def short_repr(value: Any, limit: int = 60) -> str:
    """``repr`` cut to ``limit`` characters, for values quoted in messages.

    Examples
    --------
    >>> short_repr("x" * 100, limit=10)
    "'xxxxxx..."
    """
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _fields_at(model: type[BaseModel], loc: Sequence[str | int]) -> list[str] | None:
    """The keys allowed at ``loc`` inside ``model`` (None when ``loc`` is not a model)."""
    current: Any = model
    for part in loc:
        if isinstance(part, int):
            continue
        if not (isinstance(current, type) and issubclass(current, BaseModel)):
            return None
        field = current.model_fields.get(str(part))
        if field is None:
            return None
        current = _model_in(field.annotation)
    if isinstance(current, type) and issubclass(current, BaseModel):
        return list(current.model_fields)
    return None


def _model_in(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _model_in(arg)
        if found is not None:
            return found
    return None


def validation_problems(error: ValidationError, model: type[BaseModel], source: str) -> list[str]:
    """One line per error of ``error``, raised while validating ``model`` from file ``source``.

    Examples
    --------
    >>> from uqmob.study.schema import StudyFile
    >>> try:
    ...     StudyFile.model_validate({"study": {"name": "s", "backend": "b", "sede": 1}})
    ... except ValidationError as exc:
    ...     for line in validation_problems(exc, StudyFile, "a.toml"):
    ...         print(line)
    a.toml: [study].seed: missing; required: an integer
    a.toml: [study].sede = 1: unknown key (did you mean 'seed'?); allowed: backend, description, name, seed
    a.toml: [parameters]: missing; required: a table
    a.toml: [methods]: missing; required: an array of tables
    """
    problems = []
    for err in error.errors():
        loc = tuple(err["loc"])
        path = key_path(loc)
        kind = err["type"]
        value = err.get("input")
        if kind == "missing":
            problems.append(f"{source}: {path}: missing; required: {_expected(model, loc)}")
        elif kind == "extra_forbidden":
            allowed = sorted(_fields_at(model, loc[:-1]) or [])
            problems.append(
                f"{source}: {path} = {short_repr(value)}: unknown key{did_you_mean(str(loc[-1]), allowed)}; "
                f"allowed: {', '.join(allowed)}"
            )
        elif kind == "literal_error":
            expected = str(err.get("ctx", {}).get("expected", ""))
            choices = [c.strip(" '") for c in expected.replace(" or ", ", ").split(",")]
            problems.append(
                f"{source}: {path} = {short_repr(value)}: not allowed{did_you_mean(str(value), choices)}; "
                f"allowed: {', '.join(choices)}"
            )
        elif kind == "string_pattern_mismatch":
            problems.append(
                f"{source}: {path} = {short_repr(value)}: must start with a letter or digit and hold only "
                "letters, digits, '_', '.' and '-'"
            )
        elif kind == "too_short":
            least = int(err.get("ctx", {}).get("min_length", 1))
            problems.append(
                f"{source}: {path} = {short_repr(value)}: must have at least {least} "
                f"entr{'y' if least == 1 else 'ies'}"
            )
        elif kind in _PLAIN_TYPES and len(loc) == 2 and loc[0] == "parameters":
            # `x1 = 3.0` inside [parameters]: name the key as written, and what a definition is
            problems.append(
                f"{source}: [parameters].{loc[1]} = {short_repr(value)}: must be a table "
                f"([parameters.{loc[1]}] with a distribution and its numbers)"
            )
        elif kind in _PLAIN_TYPES:
            problems.append(f"{source}: {path} = {short_repr(value)}: must be {_PLAIN_TYPES[kind]}")
        else:
            message = err["msg"].replace("Input should be", "must be")
            problems.append(f"{source}: {path} = {short_repr(value)}: {message}")
    return problems


#: Pydantic's type errors in the words of a TOML file.
_PLAIN_TYPES = {
    "model_type": "a table",
    "dict_type": "a table",
    "list_type": "an array",
}


_EXPECTED = {
    "study": "a table [study] with name, backend and seed",
    "parameters": "a table",
    "methods": "an array of tables",
}


def _expected(model: type[BaseModel], loc: Sequence[str | int]) -> str:
    if len(loc) == 1 and str(loc[0]) in _EXPECTED:
        return _EXPECTED[str(loc[0])]
    current: Any = model
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        current = _model_in(current.model_fields[str(part)].annotation)
    field = current.model_fields[str(loc[-1])]
    annotation = field.annotation
    names = {int: "an integer", str: "a string", float: "a number"}
    return names.get(annotation, str(getattr(annotation, "__name__", annotation)))
