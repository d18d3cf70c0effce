"""What code made a run: the identity of a package, for the run cache's keys.

A run's outputs depend on the code that computed them. A package from an index is identified by
its distribution name and version; a package installed from a local directory (``pip install
./plugin`` or ``pip install -e ./plugin``) may change without a new version, so it is also
identified by a hash of its source files. :func:`code_identity` gives that identity for any class
or module (a backend, a terrain model); an optional ``revision`` attribute of the class (see
:mod:`uqmob.backend`) is added to it.

Examples
--------
>>> from uqmob_analytic.ishigami import Ishigami
>>> code_identity(Ishigami).startswith("uqmob ")
True
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import sys
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path
from typing import Any

#: Hex digits of a source hash shown in an identity (64 bits: no accidental collision).
HASH_DIGITS = 16
#: Files whose contents are hashed: the code, and the data files a package may read its model from.
SOURCE_SUFFIXES = (".py", ".pyx", ".json", ".toml", ".csv", ".yaml", ".yml")


def local_install(dist: metadata.Distribution) -> dict[str, Any] | None:
    """``direct_url.json`` of a distribution installed from a local directory (else None).

    PEP 610: pip writes ``{"url": "file:///...", "dir_info": {"editable": bool}}`` for an install
    from a directory, editable or not; an install from an index writes no such file.

    Examples
    --------
    >>> local_install(metadata.distribution("numpy")) is None
    True
    """
    try:
        text = dist.read_text("direct_url.json")
    except (OSError, UnicodeDecodeError):
        return None
    if not text:
        return None
    try:
        info = json.loads(text)
    except ValueError:
        return None
    if isinstance(info, dict) and "dir_info" in info and str(info.get("url", "")).startswith("file:"):
        return info
    return None


def top_level_names(dist: metadata.Distribution) -> list[str]:
    """The import names a distribution provides (``top_level.txt``, else its installed files)."""
    text = dist.read_text("top_level.txt")
    if text:
        return sorted({line.strip() for line in text.splitlines() if line.strip()})
    names = set()
    for file in dist.files or ():
        parts = Path(str(file)).parts
        if not parts or parts[0].endswith((".dist-info", ".egg-info", ".pth")) or parts[0] == "..":
            continue
        if parts[0].startswith("__") or parts[0] == "__pycache__":
            continue
        if len(parts) == 1 and parts[0].endswith(".py"):
            names.add(parts[0][:-3])
        elif len(parts) > 1:
            names.add(parts[0])
    return sorted(names)


def _source_files(module: str) -> list[tuple[str, Path]]:
    """``(label, path)`` of every source file of the top-level module or package ``module``.

    Found the way ``import`` would find it (so an editable install's source directory and a
    regular install's copy are both what really runs), without importing it.
    """
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return []
    if spec is None:
        return []
    files: list[tuple[str, Path]] = []
    for location in spec.submodule_search_locations or ():
        root = Path(location)
        for path in sorted(root.rglob("*")):
            if path.suffix in SOURCE_SUFFIXES and "__pycache__" not in path.parts and path.is_file():
                files.append((f"{module}/{path.relative_to(root).as_posix()}", path))
    if not spec.submodule_search_locations and spec.origin and Path(spec.origin).is_file():
        files.append((Path(spec.origin).name, Path(spec.origin)))
    return files


def source_hash(modules: Iterable[str]) -> str:
    """SHA-256 (first :data:`HASH_DIGITS` hex digits) of the source files of ``modules``.

    Each file enters with its path relative to its package, so a renamed or moved file changes
    the hash as an edited one does. Computed once per process: a process runs the code it
    imported, and a file edited after that is run by the next process (the next ``uqmob run``),
    which hashes it anew (:func:`clear_source_hashes` forgets the hashes in this one).

    Examples
    --------
    >>> source_hash(["uqmob_analytic"]) == source_hash(["uqmob_analytic"]) != source_hash(["uqmob"])
    True
    """
    return _source_hash(tuple(sorted(set(modules))))


def clear_source_hashes() -> None:
    """Forget the source hashes computed in this process (after reloading edited code)."""
    _source_hash.cache_clear()
    _packages_distributions.cache_clear()


@functools.lru_cache(maxsize=64)
def _source_hash(modules: tuple[str, ...]) -> str:
    digest = hashlib.sha256()
    for module in modules:
        for label, path in _source_files(module):
            try:
                content = path.read_bytes()
            except OSError:  # vanished while we looked: it is not part of what runs
                continue
            digest.update(label.encode() + b"\0" + hashlib.sha256(content).digest())
    return digest.hexdigest()[:HASH_DIGITS]


def distribution_identity(dist: metadata.Distribution) -> str:
    """``"<name> <version>"``, plus ``" source <hash>"`` when installed from a local directory.

    Examples
    --------
    >>> distribution_identity(metadata.distribution("numpy")) == "numpy " + metadata.version("numpy")
    True
    """
    name = dist.metadata["Name"]
    identity = f"{name} {dist.version}"
    if from_source(dist):
        identity += f" source {source_hash(top_level_names(dist))}"
    return identity


def from_source(dist: metadata.Distribution) -> bool:
    """Whether ``dist``'s code may change without a new version: installed from a local directory,
    or metadata found in a source tree (an ``*.egg-info`` next to the code, e.g. when Python runs
    from a checkout), which no installer recorded (no ``RECORD``).

    Examples
    --------
    >>> from_source(metadata.distribution("numpy"))
    False
    """
    if local_install(dist) is not None:
        return True
    return not dist.read_text("RECORD")


@functools.lru_cache(maxsize=8)
def _packages_distributions(path_key: tuple[str, ...]) -> dict[str, list[str]]:
    # keyed on sys.path: a plugin directory added later (a test, a notebook) is seen
    return dict(metadata.packages_distributions())


def module_distribution(module: str) -> metadata.Distribution | None:
    """The installed distribution providing the top-level module of ``module``, if any.

    Examples
    --------
    >>> module_distribution("uqmob_analytic.ishigami").metadata["Name"]
    'uqmob'
    """
    top = module.split(".")[0]
    names = _packages_distributions(tuple(sys.path)).get(top, [])
    for name in names:
        try:
            return metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue
    return None


def code_identity(obj: Any) -> str:
    """The identity of the code of ``obj`` (a class, an instance or a module), for cache keys.

    Its distribution's :func:`distribution_identity`; for code installed by no distribution (a
    module on ``sys.path``), ``"module <name> source <hash>"``. A ``revision`` attribute (a string
    or an integer) is appended as ``"; revision <r>"``.

    Examples
    --------
    >>> from uqmob_analytic.ishigami import Ishigami
    >>> code_identity(Ishigami) == code_identity(Ishigami())
    True
    """
    module = obj.__name__ if isinstance(obj, type(sys)) else getattr(obj, "__module__", None)
    if not isinstance(module, str):
        module = type(obj).__module__
    dist = module_distribution(module)
    top = module.split(".")[0]
    if dist is not None:
        identity = distribution_identity(dist)
    else:
        identity = f"module {top} source {source_hash([top])}"
    revision = getattr(obj, "revision", None)
    if isinstance(revision, str | int) and not isinstance(revision, bool):
        identity += f"; revision {revision}"
    return identity
