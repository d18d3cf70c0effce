"""PyBullet, imported lazily and quietly, and one physics client per process.

pybullet is only needed when this backend actually runs, so nothing imports it at module level:
``import uqmob`` and ``uqmob backends`` work without it, and the first simulation says what is
missing. pybullet prints ``pybullet build time: ...`` from C on import (to stderr in the 3.2.7 wheel,
stdout in some builds); :func:`import_pybullet` points file descriptors 1 and 2 at ``/dev/null``
for the import so that line does not end up in our command-line output.

One DIRECT-mode client per process (:func:`physics_client`) is created on first use and reused for
every sample that process runs; :func:`fresh_world` empties it between samples. The client id lives
in this module, never in a backend object, so backends pickle and each worker process gets its own.
(Strictly, one client per thread: should a Dask worker with several threads run two samples at
once, each thread steps its own world instead of both stepping one.)
"""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
import threading
from types import ModuleType

from uqmob.errors import UserInputError

MISSING_PYBULLET = "bullet-rover needs pybullet: pip install pybullet"

_local = threading.local()


class PyBulletMissing(UserInputError):
    """pybullet is not installed (the fix is the user's: install it)."""


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module, imported without its banner on stdout.

    Raises
    ------
    PyBulletMissing
        pybullet cannot be imported; the message says how to install it.

    Examples
    --------
    >>> import_pybullet().DIRECT
    2
    """
    if "pybullet" in sys.modules and sys.modules["pybullet"] is not None:
        return sys.modules["pybullet"]
    try:
        with _output_silenced():
            return importlib.import_module("pybullet")
    except ImportError as exc:
        raise PyBulletMissing(f"{MISSING_PYBULLET} ({exc})") from exc


class _output_silenced:
    """Point file descriptors 1 and 2 at /dev/null, flushing Python's and C's buffers around it."""

    def __enter__(self) -> None:
        self._saved: list[tuple[int, int]] = []
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
        except OSError:
            return
        for fd in (1, 2):
            try:
                saved = os.dup(fd)
            except OSError:  # no such descriptor (e.g. a daemon): nothing to silence
                continue
            os.dup2(devnull, fd)
            self._saved.append((fd, saved))
        os.close(devnull)

    def __exit__(self, *exc: object) -> None:
        # The banner is written with C stdio, which buffers when the stream is a pipe: flush it while
        # the descriptors still point at /dev/null, or it would come out later on the real stream.
        _flush_c_stdio()
        for fd, saved in self._saved:
            os.dup2(saved, fd)
            os.close(saved)


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library handle (not on a POSIX system)
        pass


def display_problem() -> str:
    """Why PyBullet's GUI cannot open in this process ('' when it can, as far as can be told).

    On Linux the GUI needs an X display; without one pybullet prints "cannot connect to X server"
    and ends the whole process, so the backend asks first.
    """
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        return "no display to open PyBullet's GUI on (DISPLAY is not set)"
    return ""


def physics_client(gui: bool = False) -> int:
    """This process's (this thread's) DIRECT-mode physics client, connected on first use.

    A forked child does not inherit a usable client, so the id is tied to the process id; each
    thread gets its own. ``gui``: the GUI client instead (one per process; check
    :func:`display_problem` first).

    Examples
    --------
    >>> physics_client() == physics_client()
    True
    """
    p = import_pybullet()
    key = "gui_client" if gui else "client"
    client, pid = getattr(_local, key, None), getattr(_local, f"{key}_pid", None)
    if client is None or pid != os.getpid() or not p.isConnected(physicsClientId=client):
        client = p.connect(p.GUI if gui else p.DIRECT)
        setattr(_local, key, client)
        setattr(_local, f"{key}_pid", os.getpid())
    return int(client)


def fresh_world(gravity: tuple[float, float, float], time_step: float, gui: bool = False) -> int:
    """Empty this process's world (the GUI's with ``gui``) and set gravity [m/s^2] and the time step [s].

    Every sample starts from here, so a sample's result does not depend on which samples the
    process ran before (``resetSimulation`` also clears the solver's warm-start caches).

    Examples
    --------
    >>> client = fresh_world((0.0, 0.0, -9.81), 1e-3)
    >>> import_pybullet().getPhysicsEngineParameters(physicsClientId=client)["fixedTimeStep"]
    0.001
    """
    p = import_pybullet()
    client = physics_client(gui)
    p.resetSimulation(physicsClientId=client)
    p.setGravity(*gravity, physicsClientId=client)
    # numSubSteps=0: one stepSimulation is exactly one step of `time_step`, so the wheel-soil forces
    # (cleared after every step) are recomputed at every integration step.
    p.setPhysicsEngineParameter(fixedTimeStep=time_step, numSubSteps=0, physicsClientId=client)
    return client
