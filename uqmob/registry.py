"""Backend discovery through the ``uqmob.backends`` entry-point group.

Discovery is lazy and cached (:func:`backend_names`, :func:`refresh_backends`): it reads the
names from the entry points without importing any plugin, and a backend's module is imported
only when its class is needed (:func:`get_backend_class`, cached). :func:`list_backends` needs
every description, so it loads them all. A plugin that fails to import is reported with a
:class:`RuntimeWarning` (once) and skipped by the listing; it never breaks the others. Two
distributions declaring the same name warn and name every provider; the first one found wins.
Our own backends register through the same entry points as anyone else's.

A class defined in a script or notebook needs no package: :func:`register_backend` registers it
under its ``name`` in the running interpreter only, beside the installed ones (whose names it may not
take). The runner sends the class itself to its workers, so they need not register it again.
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
#: Backends registered in this interpreter by :func:`register_backend`, by name.
_REGISTERED: dict[str, type] = {}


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
    return sorted({*_discover(GROUP), *_REGISTERED})


def list_backends() -> Mapping[str, BackendEntry | RegisteredBackend]:
    """Every installed backend that loads, by name; broken plugins warn and are left out.

    Loads every plugin (the listing shows their descriptions); cached, see
    :func:`refresh_backends`.

    Examples
    --------
    >>> "ishigami" in list_backends()
    True
    """
    loaded: dict[str, BackendEntry | RegisteredBackend] = {}
    for name, entry in _discover(GROUP).items():
        try:
            _ = entry.cls  # imports the plugin; a broken one warns once
        except BackendLoadError:
            continue
        loaded[name] = entry
    for name, cls in _REGISTERED.items():
        loaded[name] = RegisteredBackend(name, cls)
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
    if name in _REGISTERED:
        return _REGISTERED[name]
    backends = _discover(GROUP)
    if name not in backends:
        raise BackendNotFound(unknown_name_message("backend", name, backend_names()))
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


def load_backend(name: str, options: Mapping[str, Any] | None = None, /, **kwargs: Any) -> Backend:
    """Construct the backend ``name`` with its options (the study's ``[backend]`` table).

    Give the options as keyword arguments, or as one mapping (the form the study loader uses);
    a keyword argument wins over the same key in the mapping.

    Examples
    --------
    >>> load_backend("ishigami").name
    'ishigami'
    >>> load_backend("numpy-rover", gravity=1.62).gravity
    1.62
    >>> load_backend("ishigami", gravity=1.62)
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: backend 'ishigami': [backend].gravity = 1.62: unknown option; allowed: (none)
    """
    return construct_backend(get_backend_class(name), {**dict(options or {}), **kwargs}, name)


def construct_backend(cls: type, options: Mapping[str, Any], name: str | None = None) -> Backend:
    """``cls(**options)``, every option its signature rejects reported at once (as :func:`load_backend`).

    Examples
    --------
    >>> from uqmob_analytic.ishigami import Ishigami
    >>> construct_backend(Ishigami, {}).name
    'ishigami'
    """
    name = name or str(getattr(cls, "name", "") or cls.__name__)
    problems = option_problems(cls, dict(options))
    if problems:
        raise UserInputError(f"backend {name!r}: " + "; ".join(problems))
    try:
        backend = cls(**dict(options))
    except TypeError as exc:
        raise UserInputError(f"backend {name!r}: invalid [backend] options {dict(options)}: {exc}") from exc
    return backend  # type: ignore[no-any-return]


#: What a class needs to be registered as a backend (see :class:`uqmob.backend.Backend`).
_REQUIRED = ("parameters", "scenario_keys", "simulate")


def register_backend(cls: type, name: str | None = None) -> type:
    """Register the backend class ``cls`` under ``name`` (default: its ``name`` attribute) in this
    interpreter, so that a study can name it like an installed one; returns ``cls`` (a decorator).

    Registering a name again replaces the class (a notebook cell run twice); the names of installed
    backends cannot be taken. Worker processes need not register it: the runner sends them the
    class, which must pickle (docs/python.md says what that requires).

    Raises
    ------
    UserInputError
        If ``cls`` is not a class with the Backend methods, or ``name`` is empty or taken by an
        installed backend.

    Examples
    --------
    >>> from uqmob.backend import OutputInfo, ParameterInfo, function_backend
    >>> @register_backend
    ... @function_backend("doc-square", [ParameterInfo("a", "m", 1.0, "side")], {"area": OutputInfo("m^2")})
    ... def Square(params, scenario):
    ...     return {"area": params["a"] ** 2}
    >>> "doc-square" in backend_names(), load_backend("doc-square").name
    (True, 'doc-square')
    >>> unregister_backend("doc-square")
    >>> register_backend(Square, name="ishigami")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    uqmob.errors.UserInputError: register_backend: the name 'ishigami' is taken by the installed backend ...
    """
    if not inspect.isclass(cls):
        raise UserInputError(
            f"register_backend: {cls!r} is not a class; give the backend's class (its options go in "
            "the study's [backend] table)"
        )
    missing = [m for m in _REQUIRED if not callable(getattr(cls, m, None))]
    if missing:
        raise UserInputError(
            f"register_backend: {cls.__qualname__} lacks {', '.join(missing)}; a backend needs "
            f"{', '.join(_REQUIRED)} (subclass uqmob.backend.BaseBackend, or use function_backend)"
        )
    name = name if name is not None else getattr(cls, "name", None)
    if not isinstance(name, str) or not name.strip():
        raise UserInputError(
            f"register_backend: {cls.__qualname__} has no name; set the class attribute `name` or "
            f"pass name=..."
        )
    installed = _discover(GROUP).get(name)
    if installed is not None:
        raise UserInputError(
            f"register_backend: the name {name!r} is taken by the installed backend {installed.value} "
            f"({installed.distribution}); register {cls.__qualname__} under another name (name=...)"
        )
    _REGISTERED[name] = cls
    return cls


def unregister_backend(name: str) -> None:
    """Forget a backend :func:`register_backend` registered (nothing happens for other names)."""
    _REGISTERED.pop(name, None)


def is_registered(name: str) -> bool:
    """Whether ``name`` was registered in this interpreter by :func:`register_backend`."""
    return name in _REGISTERED


def qualified_name(cls: type) -> str:
    """``module:QualName`` of a class, as an entry point writes it.

    Examples
    --------
    >>> from uqmob_analytic.ishigami import Ishigami
    >>> qualified_name(Ishigami)
    'uqmob_analytic.ishigami:Ishigami'
    """
    return f"{cls.__module__}:{cls.__qualname__}"


def registered_identity(cls: type) -> str:
    """The code identity of a class registered by :func:`register_backend`, for run-cache keys:
    its qualified name and a hash of its source (of every class it derives from that is defined
    outside uqmob; where a class's own source is not kept, as in a notebook or for a class made by
    :func:`~uqmob.backend.function_backend`, its functions' source and plain class attributes), so
    that runs of a class edited in a notebook are never reused for the new one.

    Examples
    --------
    >>> from uqmob_analytic.ishigami import Ishigami
    >>> registered_identity(Ishigami).startswith("uqmob_analytic.ishigami:Ishigami source ")
    True
    """
    import hashlib

    texts = []
    for base in cls.__mro__:
        if base is object or base.__module__.split(".")[0] == "uqmob":
            continue
        try:
            texts.append(inspect.getsource(base))
            continue
        except (OSError, TypeError):  # a notebook keeps its functions' source, not its classes'
            pass
        for key, value in sorted(vars(base).items()):
            function = getattr(value, "__func__", value)
            spec_function = getattr(value, "function", None)  # a function_backend class's model
            for code in (function, spec_function):
                if inspect.isfunction(code):
                    try:
                        texts.append(inspect.getsource(code))
                    except (OSError, TypeError):
                        texts.append(f"{key}: {code.__qualname__}")
            if isinstance(value, str | int | float | tuple) and not key.startswith("__"):
                texts.append(f"{key} = {value!r}")
    digest = hashlib.sha256("\n".join(texts).encode()).hexdigest()[:16]
    return f"{qualified_name(cls)} source {digest}"


class RegisteredBackend:
    """A backend registered by :func:`register_backend`, as listed (like :class:`BackendEntry`)."""

    def __init__(self, name: str, cls: type) -> None:
        self.name = name
        self.cls = cls
        self.value = qualified_name(cls)
        self.distribution = "registered in this interpreter"

    @property
    def description(self) -> str:
        return str(getattr(self.cls, "description", "") or "")

    def __repr__(self) -> str:
        return f"RegisteredBackend({self.name!r}, {self.value!r})"


def backend_distribution(name: str) -> str:
    """``"<distribution> <version>"`` of the package providing backend ``name`` (for provenance
    and run-cache keys), ``"unknown distribution"`` when it cannot be told.

    Examples
    --------
    >>> backend_distribution("ishigami").startswith("uqmob ")
    True
    """
    if name in _REGISTERED:
        return f"{qualified_name(_REGISTERED[name])}, registered in Python"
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

    if name in _REGISTERED:
        return registered_identity(_REGISTERED[name])
    entry = _discover(GROUP).get(name)
    if entry is None:
        return "unknown distribution"
    dist = getattr(entry._entry_point, "dist", None)
    if dist is not None:
        return distribution_identity(dist)
    top = entry.value.split(":")[0].split(".")[0]
    return f"module {top} source {source_hash([top])}"
