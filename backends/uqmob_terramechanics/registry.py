"""Terrain-model discovery through the ``uqmob.terrain_models`` entry-point group.

Same behaviour as :mod:`uqmob.registry` for backends: discovery is lazy and cached
(:func:`list_terrain_models`, :func:`refresh_terrain_models`); a plugin that fails to import gives
a :class:`RuntimeWarning` and is skipped; a name declared twice warns, naming every provider, and
the first wins; an unknown name lists the installed ones. Our own two models register through the
same entry points as a third party's would.
"""

from __future__ import annotations

import functools
import inspect
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from uqmob.errors import BackendNotFound, UserInputError, unknown_name_message
from uqmob_terramechanics.protocol import TerrainModel

GROUP = "uqmob.terrain_models"
DEFAULT_TERRAIN_MODEL = "ishigami-wheel"


class TerrainModelNotFound(BackendNotFound):
    """No installed terrain model has the requested name."""


@dataclass(frozen=True)
class TerrainModelEntry:
    """One registered terrain model: its name, where it comes from and the loaded class."""

    name: str
    value: str
    distribution: str
    cls: type

    @property
    def description(self) -> str:
        """The class's one-line ``description`` attribute, or its docstring's first line."""
        text = getattr(self.cls, "description", "") or (self.cls.__doc__ or "").strip().split("\n")[0]
        return str(text)


def _provider(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"{dist.name} {dist.version}" if dist is not None else "unknown distribution"


@functools.cache
def _discover() -> dict[str, TerrainModelEntry]:
    found: dict[str, TerrainModelEntry] = {}
    providers: dict[str, list[str]] = {}
    for ep in entry_points(group=GROUP):
        providers.setdefault(ep.name, []).append(f"{ep.value} ({_provider(ep)})")
        if ep.name in found:
            continue
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plugin must not break the host
            warnings.warn(
                f"uqmob: terrain model {ep.name!r} from {ep.value} ({_provider(ep)}) failed to load and "
                f"is skipped: {type(exc).__name__}: {exc}",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        found[ep.name] = TerrainModelEntry(ep.name, ep.value, _provider(ep), cls)
    for name, where in providers.items():
        if len(where) > 1:
            warnings.warn(
                f"uqmob: terrain model name {name!r} is provided more than once: {'; '.join(where)}; "
                "using the first",
                RuntimeWarning,
                stacklevel=2,
            )
    return found


def list_terrain_models() -> Mapping[str, TerrainModelEntry]:
    """Every installed terrain model by name (cached; see :func:`refresh_terrain_models`).

    Examples
    --------
    >>> sorted(list_terrain_models())[:2]
    ['bekker-wong', 'ishigami-wheel']
    """
    return dict(_discover())


def refresh_terrain_models() -> None:
    """Forget the cached discovery, e.g. after installing a plugin in a running process."""
    _discover.cache_clear()


def get_terrain_model_class(name: str) -> type:
    """The class registered under ``name``; an unknown name lists what is installed.

    Examples
    --------
    >>> get_terrain_model_class("bekker-wong").__name__
    'BekkerWongWheelModel'
    """
    models = _discover()
    if name not in models:
        raise TerrainModelNotFound(unknown_name_message("terrain model", name, models))
    return models[name].cls


def load_terrain_model(name: str = DEFAULT_TERRAIN_MODEL, **options: Any) -> TerrainModel:
    """Construct the terrain model ``name`` with keyword ``options``.

    The option names are checked against the constructor's signature first, so an unknown name
    gets a did-you-mean message; any error the constructor itself raises (its own validation, or a
    bug in a plugin) propagates unchanged.

    Raises
    ------
    TerrainModelNotFound
        ``name`` is not installed (the message lists what is).
    UserInputError
        An option the model's constructor does not take, or a required one missing.

    Examples
    --------
    >>> load_terrain_model("ishigami-wheel", nodes=6).nodes
    6
    >>> load_terrain_model("ishigami-whel")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob_terramechanics.registry.TerrainModelNotFound: unknown terrain model 'ishigami-whel' (did you mean...
    """
    return construct_terrain_model(get_terrain_model_class(name), options, name)


def construct_terrain_model(cls: type, options: Mapping[str, Any], name: str | None = None) -> TerrainModel:
    """``cls(**options)``, with the option names checked against the constructor first.

    What :func:`load_terrain_model` does once it has found the class; also usable on a model
    class that is not (yet) registered. ``name`` labels the messages (default: the class name).

    Examples
    --------
    >>> from uqmob_terramechanics.bekker_wong import BekkerWongWheelModel
    >>> construct_terrain_model(BekkerWongWheelModel, {"gravity": 1.62})
    BekkerWongWheelModel(gravity=1.62)
    >>> construct_terrain_model(BekkerWongWheelModel, {"gravty": 1.62})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: unknown BekkerWongWheelModel option 'gravty' (did you mean...
    """
    label = name if name is not None else cls.__name__
    _check_options(label, cls, options)
    model = cls(**options)  # the constructor's own errors, and a plugin's bugs, propagate as they are
    if not isinstance(model, TerrainModel):
        raise UserInputError(
            f"terrain model {label!r} ({cls.__name__}) has no forces(state, soil, wheel) method"
        )
    return model


def _check_options(name: str, cls: type, options: Mapping[str, Any]) -> None:
    """Raise :class:`UserInputError` unless ``cls(**options)`` binds to the constructor's signature."""
    try:
        signature = inspect.signature(cls)
    except (TypeError, ValueError):  # no introspectable signature (some C types): let the call decide
        return
    parameters = signature.parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return
    accepted = [p.name for p in parameters if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    unknown = [unknown_name_message(f"{name} option", k, accepted) for k in options if k not in accepted]
    if unknown:
        raise UserInputError("; ".join(unknown))
    try:
        signature.bind(**options)
    except TypeError as exc:  # e.g. a required option is missing
        raise UserInputError(f"terrain model {name!r}: {exc}") from exc
