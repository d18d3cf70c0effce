"""Backend discovery through the ``uqmob.backends`` entry-point group.

Discovery is lazy and cached (:func:`list_backends`, :func:`refresh_backends`). A plugin that
fails to import is reported with a :class:`RuntimeWarning` and skipped; it never breaks the
others. Two distributions declaring the same name warn and name every provider; the first
one found wins. Our own backends register through the same entry points as anyone else's.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from uqmob.backend import Backend
from uqmob.errors import BackendNotFound, unknown_name_message

GROUP = "uqmob.backends"


@dataclass(frozen=True)
class BackendEntry:
    """One registered backend: its name, where it comes from and the loaded class."""

    name: str
    value: str
    distribution: str
    cls: type

    @property
    def description(self) -> str:
        return str(getattr(self.cls, "description", "") or "")


def _provider(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    return f"{dist.name} {dist.version}" if dist is not None else "unknown distribution"


@functools.cache
def _discover(group: str) -> dict[str, BackendEntry]:
    found: dict[str, BackendEntry] = {}
    providers: dict[str, list[str]] = {}
    for ep in entry_points(group=group):
        providers.setdefault(ep.name, []).append(f"{ep.value} ({_provider(ep)})")
        if ep.name in found:
            continue
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plugin must not break the host
            warnings.warn(
                f"uqmob: backend {ep.name!r} from {ep.value} ({_provider(ep)}) failed to load and is "
                f"skipped: {type(exc).__name__}: {exc}",
                RuntimeWarning,
                stacklevel=2,
            )
            continue
        found[ep.name] = BackendEntry(ep.name, ep.value, _provider(ep), cls)
    for name, where in providers.items():
        if len(where) > 1:
            warnings.warn(
                f"uqmob: backend name {name!r} is provided more than once: {'; '.join(where)}; "
                f"using the first",
                RuntimeWarning,
                stacklevel=2,
            )
    return found


def list_backends() -> Mapping[str, BackendEntry]:
    """Every installed backend by name (cached; see :func:`refresh_backends`).

    Examples
    --------
    >>> "ishigami" in list_backends()
    True
    """
    return dict(_discover(GROUP))


def refresh_backends() -> None:
    """Forget the cached discovery, e.g. after installing a plugin in a running process."""
    _discover.cache_clear()


def get_backend_class(name: str) -> type:
    """The class registered under ``name``; an unknown name lists what is installed.

    Examples
    --------
    >>> get_backend_class("ishigami").__name__
    'Ishigami'
    """
    backends = _discover(GROUP)
    if name not in backends:
        raise BackendNotFound(unknown_name_message("backend", name, backends))
    return backends[name].cls


def load_backend(name: str, options: Mapping[str, Any] | None = None) -> Backend:
    """Construct the backend ``name`` from the study's ``[backend]`` options.

    Examples
    --------
    >>> load_backend("ishigami").name
    'ishigami'
    """
    cls = get_backend_class(name)
    try:
        backend = cls(**dict(options or {}))
    except TypeError as exc:
        from uqmob.errors import UserInputError

        raise UserInputError(
            f"backend {name!r}: invalid [backend] options {dict(options or {})}: {exc}"
        ) from exc
    return backend  # type: ignore[no-any-return]
