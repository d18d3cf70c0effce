"""The hazard kinds, each as a limit state over time: positive where the hazard holds at that time.

Every hazard turns output time series into ``g[sample, time]`` (:meth:`Hazard.limit_state`): at
time ``t`` the hazard holds when ``g > 0``. A run has met the hazard by ``t`` (first passage) when
``g`` has been positive at some step up to ``t``; at the end when ``max_t g > 0``. That one scalar,
``max_t g``, is what the rare-event estimators and the surrogate check work with, and ``|max_t g|``
is how far a sample is from the hazard's boundary, in the hazard's own units.

=============== ================================================= ===========================
kind            ``g`` at time ``t``                               units
=============== ================================================= ===========================
``obstacle``    footprint radius minus the signed distance of      m
                ``(x, y)`` to the shape (negative inside)
``goal``        before the deadline ``-inf``; from then on the     m
                least signed distance to the region reached by
                the deadline (not reached: ``> 0``)
``corridor``    distance of ``(x, y)`` from the polyline minus     m
                the allowed distance
``limit``       ``value - above`` or ``below - value`` (largest    the output's
                over any other dim, e.g. wheels); with
                ``sustained_s``, its least value over the last
                ``sustained_s`` seconds (``-inf`` until that long)
``failed``      not from outputs: the backend's ``status``         --
=============== ================================================= ===========================
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from uqmob.errors import UserInputError
from uqmob.hazards.geometry import Circle, Polygon, Polyline
from uqmob.hazards.kernels import planar_verdict, window_verdict

#: What a hazard's limit state is when it cannot hold yet (before a deadline, a short window).
NOT_YET = -np.inf
#: Placeholders for the dataclass defaults (every hazard made from a study file has its own shape).
_NO_REGION = Circle((0.0, 0.0), 0.0)
_NO_PATH = Polyline(((0.0, 0.0), (1.0, 0.0)))


@dataclass(frozen=True)
class Hazard(ABC):
    """Base of every hazard: a name and the outputs it reads."""

    name: str

    kind = ""

    @property
    def outputs(self) -> tuple[str, ...]:
        """The outputs :meth:`limit_state` reads."""
        return ()

    @property
    def uses_outputs(self) -> bool:
        """False for hazards judged from the backend's ``status`` alone."""
        return True

    @abstractmethod
    def limit_state(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> np.ndarray:
        """``g[sample, time]`` from ``values[name]`` of shape ``(sample, time, ...)``."""

    def verdict(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(first, margin)`` per sample: the first step with ``g > 0`` (``len(time)`` when never)
        and ``max_t g``; the same as reducing :meth:`limit_state`, without holding ``g``."""
        g = self.limit_state(values, time)
        above = g > 0
        first = np.where(above.any(axis=1), above.argmax(axis=1), g.shape[1])
        return first, g.max(axis=1)

    def describe(self) -> str:
        """One line for reports."""
        return f"{self.kind} {self.name!r}"


@dataclass(frozen=True)
class _PlanarHazard(Hazard):
    x: str = "x"
    y: str = "y"

    @property
    def outputs(self) -> tuple[str, ...]:
        return (self.x, self.y)

    def _xy(self, values: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        x, y = np.asarray(values[self.x], dtype=float), np.asarray(values[self.y], dtype=float)
        if x.ndim != 2 or y.ndim != 2:
            raise UserInputError(
                f"hazard {self.name!r}: outputs {self.x!r} and {self.y!r} must have dims (sample, time), "
                f"got shapes {x.shape} and {y.shape}"
            )
        return x, y


@dataclass(frozen=True)
class Obstacle(_PlanarHazard):
    """Touching ``shape`` (a circle or polygon) with a footprint of ``footprint_radius`` metres.

    Examples
    --------
    >>> hazard = Obstacle("rock", shape=Circle((5.0, 0.0), 1.0), footprint_radius=0.5)
    >>> x = np.array([[0.0, 2.0, 4.0]]); y = np.zeros_like(x)
    >>> hazard.limit_state({"x": x, "y": y}, np.arange(3.0)).tolist()
    [[-3.5, -1.5, 0.5]]
    """

    shape: Circle | Polygon = _NO_REGION
    footprint_radius: float = 0.0

    kind = "obstacle"

    def limit_state(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> np.ndarray:
        x, y = self._xy(values)
        return self.footprint_radius - self.shape.signed_distance(x, y)

    def verdict(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = self._xy(values)
        return _planar(x, y, self.shape, self.footprint_radius, -1.0)


@dataclass(frozen=True)
class Goal(_PlanarHazard):
    """Not inside ``region`` at any step up to ``deadline_s`` (the hazard is judged at the deadline).

    Examples
    --------
    >>> goal = Goal("goal", region=Circle((2.0, 0.0), 0.5), deadline_s=1.0)
    >>> x = np.array([[0.0, 1.0, 2.0], [0.0, 2.0, 2.0]]); y = np.zeros_like(x)
    >>> goal.limit_state({"x": x, "y": y}, np.arange(3.0)).tolist()
    [[-inf, 0.5, 0.5], [-inf, -0.5, -0.5]]
    """

    region: Circle | Polygon = _NO_REGION
    deadline_s: float = 0.0

    kind = "goal"

    def limit_state(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> np.ndarray:
        x, y = self._xy(values)
        time = np.asarray(time, dtype=float)
        if self.deadline_s > time[-1] + 1e-9 * max(1.0, abs(time[-1])):
            raise UserInputError(
                f"hazard {self.name!r}: deadline_s = {self.deadline_s:g} is after the end of the runs "
                f"({time[-1]:g} s): lower it or make the runs longer"
            )
        before = time <= self.deadline_s + 1e-9 * max(1.0, abs(self.deadline_s))
        distance = self.region.signed_distance(x[:, before], y[:, before])
        best = distance.min(axis=1) if distance.shape[1] else np.full(x.shape[0], np.inf)
        g = np.full(x.shape, NOT_YET)
        judged = int(np.count_nonzero(before)) - 1  # the last step at or before the deadline
        g[:, max(judged, 0) :] = best[:, None]
        return g

    def verdict(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = self._xy(values)
        self.limit_state({self.x: x[:1], self.y: y[:1]}, time)  # the deadline's check
        time = np.asarray(time, dtype=float)
        judged = max(int(np.count_nonzero(time <= self.deadline_s + 1e-9 * max(1.0, self.deadline_s))) - 1, 0)
        _, nearest = _planar(x[:, : judged + 1], y[:, : judged + 1], self.region, 0.0, -1.0)
        margin = -nearest  # the least signed distance up to the deadline
        return np.where(margin > 0, judged, time.size), margin


@dataclass(frozen=True)
class Corridor(_PlanarHazard):
    """Farther than ``max_distance`` metres from the polyline ``path``.

    Examples
    --------
    >>> corridor = Corridor("lane", path=Polyline(((0.0, 0.0), (10.0, 0.0))), max_distance=0.5)
    >>> corridor.limit_state({"x": np.array([[1.0, 2.0]]), "y": np.array([[0.2, -0.9]])}, np.arange(2.0))
    array([[-0.3,  0.4]])
    """

    path: Polyline = _NO_PATH
    max_distance: float = 0.0

    kind = "corridor"

    def limit_state(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> np.ndarray:
        x, y = self._xy(values)
        return self.path.distance(x, y) - self.max_distance

    def verdict(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = self._xy(values)
        return _planar(x, y, self.path, -self.max_distance, 1.0)


@dataclass(frozen=True)
class Limit(Hazard):
    """``output`` above ``above`` (or below ``below``), optionally for ``sustained_s`` seconds on end.

    An output with other dims than ``(sample, time)`` (one value per wheel) meets the limit when
    any of its values does.

    Examples
    --------
    >>> slip = Limit("slipping", output="slip", above=0.9, sustained_s=1.0)
    >>> values = {"slip": np.array([[0.5, 0.95, 0.97, 0.5], [0.95, 0.5, 0.95, 0.5]])}
    >>> np.round(slip.limit_state(values, np.arange(4.0)), 2).tolist()
    [[-inf, -0.4, 0.05, -0.4], [-inf, -0.4, -0.4, -0.4]]
    """

    output: str = ""
    above: float | None = None
    below: float | None = None
    sustained_s: float = 0.0

    kind = "limit"

    @property
    def outputs(self) -> tuple[str, ...]:
        return (self.output,)

    def limit_state(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> np.ndarray:
        value = np.asarray(values[self.output], dtype=float)
        time = np.asarray(time, dtype=float)
        if value.ndim == 1:  # no time dim: judged at the end
            g_end = self._margin(value)
            g = np.full((value.shape[0], time.size), NOT_YET)
            g[:, -1] = g_end
            return g
        g = self._margin(value)
        if g.ndim > 2:
            g = g.reshape(g.shape[0], g.shape[1], -1).max(axis=2)
        if self.sustained_s > 0:
            g = sustained(g, time, self.sustained_s)
        return g

    def verdict(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        value = np.asarray(values[self.output], dtype=float)
        time = np.asarray(time, dtype=float)
        if value.ndim == 1:
            return super().verdict(values, time)
        g = self._margin(value)
        if g.ndim > 2:
            g = g.reshape(g.shape[0], g.shape[1], -1).max(axis=2)
        start = window_starts(time, self.sustained_s) if self.sustained_s > 0 else np.arange(time.size)
        return window_verdict(np.ascontiguousarray(g), start)

    def _margin(self, value: np.ndarray) -> np.ndarray:
        if self.above is not None:
            return value - self.above
        assert self.below is not None
        return self.below - value


def window_starts(time: np.ndarray, duration: float) -> np.ndarray:
    """For each step, the last step at or before ``t - duration`` (-1 when there is none).

    Examples
    --------
    >>> window_starts(np.arange(5.0), 1.5).tolist()
    [-1, -1, 0, 1, 2]
    """
    time = np.asarray(time, dtype=float)
    tolerance = 1e-9 * max(1.0, float(np.abs(time).max()) if time.size else 1.0)
    return np.searchsorted(time, time - duration + tolerance, side="right").astype(np.int64) - 1


def _planar(
    x: np.ndarray, y: np.ndarray, shape: Circle | Polygon | Polyline, offset: float, sign: float
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`uqmob.hazards.kernels.planar_verdict` of ``offset + sign * distance to shape``."""
    x, y = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(y, dtype=float)
    none = np.zeros(0)
    if isinstance(shape, Circle):
        (cx, cy), r = shape.center, shape.radius
        return planar_verdict(x, y, 0, float(cx), float(cy), float(r), none, none, offset, sign)
    v = np.asarray(shape.vertices, dtype=float)
    code = 1 if isinstance(shape, Polygon) else 2
    vx, vy = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
    return planar_verdict(x, y, code, 0.0, 0.0, 0.0, vx, vy, offset, sign)


def sustained(g: np.ndarray, time: np.ndarray, duration: float) -> np.ndarray:
    """The least ``g`` over the window ``[t - duration, t]`` at each time ``t`` (``-inf`` before
    the first full window): positive when ``g`` stayed positive for at least ``duration``.

    Works on any increasing time grid; the window spans the steps from the last one at or before
    ``t - duration`` up to ``t``.

    Examples
    --------
    >>> sustained(np.array([[1.0, 2.0, -1.0, 3.0, 4.0]]), np.arange(5.0), 1.0).tolist()
    [[-inf, 1.0, -1.0, -1.0, 3.0]]
    """
    time = np.asarray(time, dtype=float)
    tolerance = 1e-9 * max(1.0, float(np.abs(time).max()) if time.size else 1.0)
    start = np.searchsorted(time, time - duration + tolerance, side="right") - 1
    out = np.full(g.shape, NOT_YET)
    valid = start >= 0
    if not valid.any():
        return out
    lags = np.arange(time.size) - start
    window = np.where(valid, g, NOT_YET)
    for lag in range(1, int(lags[valid].max()) + 1):
        shifted = np.full(g.shape, np.inf)
        shifted[:, lag:] = g[:, :-lag]
        use = valid & (lags >= lag)
        window[:, use] = np.minimum(window[:, use], shifted[:, use])
    out[:, valid] = window[:, valid]
    return out


@dataclass(frozen=True)
class Failed(Hazard):
    """A run the backend itself marked failed (its ``status`` is not ``"ok"``: stuck, tipped over).

    Known only per run, not over time, and only for runs of the true model: a surrogate has no
    status, so a PCE reports the failed fraction of its design runs.
    """

    kind = "failed"

    @property
    def uses_outputs(self) -> bool:
        return False

    def limit_state(self, values: Mapping[str, np.ndarray], time: np.ndarray) -> np.ndarray:
        """None over outputs: a failed run is judged from the backend's ``status`` (estimators ask
        :attr:`uses_outputs` first)."""
        raise TypeError(
            f"hazard {self.name!r} (kind 'failed') has no limit state over outputs: judge its status"
        )


HAZARD_CLASSES: dict[str, type[Hazard]] = {
    "obstacle": Obstacle,
    "goal": Goal,
    "corridor": Corridor,
    "limit": Limit,
    "failed": Failed,
}
