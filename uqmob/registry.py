"""Backend discovery through the ``uqmob.backends`` entry-point group.

Discovery is lazy and cached (:func:`backend_names`, :func:`refresh_backends`): it reads the
names from the entry points without importing any plugin, and a backend's module is imported
only when its class is needed (:func:`get_backend_class`, cached). :func:`list_backends` needs
every description, so it loads them all. A plugin that fails to import is reported with a
:class:`RuntimeWarning` (once) and skipped by the listing; it never breaks the others. Two
distributions declaring the same name warn and name every provider; the first one found wins.
Our own backends register through the same entry points as anyone else's.
"""

from __future__ import annotations

import functools
import inspect
import warnings
from collections.abc import Mapping
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from uqmob.backend import Backend
from uqmob.errors import BackendNotFound, UserInputError, did_you_mean, unknown_name_message

GROUP = "uqmob.backends"


class BackendEntry:
    """One registered backend: its name, where it comes from, and its class (loaded on first use).

    Examples
    --------
    >>> entry = list_backends()["ishigami"]
    >>> entry.value, entry.cls.__name__
    ('uqmob_analytic.ishigami:Ishigami', 'Ishigami')
    """

    def __init__(self, entry_point: EntryPoint) -> None:
        self._entry_point = entry_point
        self.name: str = entry_point.name
        self.value: str = entry_point.value
        self.distribution: str = _provider(entry_point)

    @property
    def cls(self) -> type:
        """The backend class; imports the plugin the first time (:class:`BackendLoadError` if broken)."""
        return _load(self._entry_point)

    @property
    def description(self) -> str:
        return str(getattr(self.cls, "description", "") or "")

    def __repr__(self) -> str:
        return f"BackendEntry({self.name!r}, {self.value!r}, {self.distribution!r})"


class BackendLoadError(UserInputError):
    """An installed backend's plugin failed to import."""


def _provider(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"{dist.name} {dist.version}" if dist is not None else "unknown distribution"


@functools.cache
def _load(ep: EntryPoint) -> type:
    try:
        cls = ep.load()
    except Exception as exc:  # a broken plugin must not break the host
        message = (
            f"uqmob: backend {ep.name!r} from {ep.value} ({_provider(ep)}) failed to load and is "
            f"skipped: {type(exc).__name__}: {exc}"
        )
        warnings.warn(message, RuntimeWarning, stacklevel=2)
        raise BackendLoadError(message) from exc
    return cls  # type: ignore[no-any-return]


@functools.cache
def _discover(group: str) -> dict[str, BackendEntry]:
    """Every name in ``group``, the first provider of each; imports nothing."""
    found: dict[str, BackendEntry] = {}
    providers: dict[str, list[str]] = {}
    for ep in entry_points(group=group):
        providers.setdefault(ep.name, []).append(f"{ep.value} ({_provider(ep)})")
        found.setdefault(ep.name, BackendEntry(ep))
    for name, where in providers.items():
        if len(where) > 1:
            warnings.warn(
                f"uqmob: backend name {name!r} is provided more than once: {'; '.join(where)}; "
                f"using the first",
                RuntimeWarning,
                stacklevel=2,
            )
    return found


def backend_names() -> list[str]:
    """The names of every installed backend, without importing any (cached).

    Examples
    --------
    >>> "ishigami" in backend_names()
    True
    """
    return sorted(_discover(GROUP))


def list_backends() -> Mapping[str, BackendEntry]:
    """Every installed backend that loads, by name; broken plugins warn and are left out.

    Loads every plugin (the listing shows their descriptions); cached, see
    :func:`refresh_backends`.

    Examples
    --------
    >>> "ishigami" in list_backends()
    True
    """
    loaded = {}
    for name, entry in _discover(GROUP).items():
        try:
            _ = entry.cls  # imports the plugin; a broken one warns once
        except BackendLoadError:
            continue
        loaded[name] = entry
    return loaded


def refresh_backends() -> None:
    """Forget the cached discovery, e.g. after installing a plugin in a running process."""
    _discover.cache_clear()
    _load.cache_clear()


def get_backend_class(name: str) -> type:
    """The class registered under ``name`` (imports only that plugin); an unknown name lists
    what is installed.

    Examples
    --------
    >>> get_backend_class("ishigami").__name__
    'Ishigami'
    """
    backends = _discover(GROUP)
    if name not in backends:
        raise BackendNotFound(unknown_name_message("backend", name, backends))
    return backends[name].cls


def option_problems(cls: type, options: Mapping[str, Any]) -> list[str]:
    """One line per ``[backend]`` option that ``cls(**options)`` would reject by its signature.

    Examples
    --------
    >>> class Rover:
    ...     def __init__(self, terrain_model="ishigami-wheel", steps=100): ...
    >>> option_problems(Rover, {"terain_model": "x"})  # doctest: +NORMALIZE_WHITESPACE
    ["[backend].terain_model = 'x': unknown option (did you mean 'terrain_model'?);
      allowed: steps, terrain_model"]
    """
    try:
        parameters = inspect.signature(cls).parameters
    except (TypeError, ValueError):  # no introspectable signature: let the constructor decide
        return []
    kinds = {p.kind for p in parameters.values()}
    if inspect.Parameter.VAR_KEYWORD in kinds:
        return []
    allowed = sorted(
        name
        for name, p in parameters.items()
        if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    )
    problems = [
        f"[backend].{key} = {value!r:.60}: unknown option{did_you_mean(key, allowed)}; "
        f"allowed: {', '.join(allowed) or '(none)'}"
        for key, value in options.items()
        if key not in allowed
    ]
    for name, p in parameters.items():
        if p.default is inspect.Parameter.empty and name in allowed and name not in options:
            problems.append(f"[backend].{name}: missing; the backend needs this option")
    return problems


def load_backend(name: str, options: Mapping[str, Any] | None = None) -> Backend:
    """Construct the backend ``name`` from the study's ``[backend]`` options.

    Examples
    --------
    >>> load_backend("ishigami").name
    'ishigami'
    """
    cls = get_backend_class(name)
    problems = option_problems(cls, dict(options or {}))
    if problems:
        raise UserInputError(f"backend {name!r}: " + "; ".join(problems))
    try:
        backend = cls(**dict(options or {}))
    except TypeError as exc:
        raise UserInputError(
            f"backend {name!r}: invalid [backend] options {dict(options or {})}: {exc}"
        ) from exc
    return backend  # type: ignore[no-any-return]


def backend_distribution(name: str) -> str:
    """``"<distribution> <version>"`` of the package providing backend ``name`` (for provenance
    and run-cache keys), ``"unknown distribution"`` when it cannot be told.

    Examples
    --------
    >>> backend_distribution("ishigami").startswith("uqmob ")
    True
    """
    entry = _discover(GROUP).get(name)
    return entry.distribution if entry is not None else "unknown distribution"


def backend_identity(name: str) -> str:
    """The identity of the code of backend ``name``, for run-cache keys.

    Its distribution's name and version, and for a distribution installed from a local directory
    (editable or not) a hash of its source files (:func:`uqmob.identity.distribution_identity`);
    without a distribution, the hash of the module its entry point names.

    Examples
    --------
    >>> backend_identity("ishigami").startswith("uqmob ")
    True
    """
    from uqmob.identity import distribution_identity, source_hash

    entry = _discover(GROUP).get(name)
    if entry is None:
        return "unknown distribution"
    dist = getattr(entry._entry_point, "dist", None)
    if dist is not None:
        return distribution_identity(dist)
    top = entry.value.split(":")[0].split(".")[0]
    return f"module {top} source {source_hash([top])}"
