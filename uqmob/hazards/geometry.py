"""Plane geometry for hazards: circles, polygons and polylines, vectorised over many points.

Every shape answers :meth:`signed_distance` for arrays of points of any shape: the distance to
its boundary, negative inside (a polyline has no inside: its distance is never negative). The
rover's footprint enters as a number subtracted from that distance by the hazards, not here.

Polygons are checked to be simple (no edge crosses or touches another but its neighbours at their
shared corner) by an exact orientation test on the vertices as given: a bow-tie obstacle has no
well-defined inside, so it is refused rather than silently read by the even-odd rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

import numba
import numpy as np

Point = tuple[float, float]


@numba.njit(parallel=True, cache=True)
def _chain_distance(
    x: np.ndarray, y: np.ndarray, vx: np.ndarray, vy: np.ndarray, closed: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each point to the chain of segments through ``(vx, vy)`` (closed: back to the
    first vertex), and whether the point is inside (even-odd rule; meaningful when closed).

    One pass over the edges per point, in parallel over points: numpy's edge-by-edge array
    expressions made a 10^6-path x 121-step obstacle test take 40 s, this takes well under one.
    """
    n = x.size
    m = vx.size
    edges = m if closed else m - 1
    distance = np.empty(n)
    inside = np.zeros(n, dtype=np.bool_)
    for i in numba.prange(n):
        px, py = x[i], y[i]
        best = np.inf
        parity = False
        for e in range(edges):
            ax, ay = vx[e], vy[e]
            j = e + 1 if e + 1 < m else 0
            bx, by = vx[j], vy[j]
            dx, dy = bx - ax, by - ay
            length2 = dx * dx + dy * dy
            t = 0.0
            if length2 > 0.0:
                t = ((px - ax) * dx + (py - ay) * dy) / length2
                t = min(1.0, max(0.0, t))
            ex, ey = px - (ax + t * dx), py - (ay + t * dy)
            d2 = ex * ex + ey * ey
            if d2 < best:
                best = d2
            if closed and ((ay > py) != (by > py)):
                if px < ax + (py - ay) * dx / dy:
                    parity = not parity
        distance[i] = np.sqrt(best)
        inside[i] = parity
    return distance, inside


def _chain(
    x: np.ndarray, y: np.ndarray, vertices: tuple[Point, ...], closed: bool
) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    v = np.asarray(vertices, dtype=float)
    flat_x, flat_y = np.ascontiguousarray(x).ravel(), np.ascontiguousarray(y).ravel()
    distance, inside = _chain_distance(
        flat_x, flat_y, np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]), closed
    )
    return distance.reshape(x.shape), inside.reshape(x.shape)


def _segment_distance(
    px: np.ndarray, py: np.ndarray, ax: float, ay: float, bx: float, by: float
) -> np.ndarray:
    """Distance from points ``(px, py)`` to the segment ``a-b`` (a point when ``a == b``)."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    if length2 == 0.0:
        return np.hypot(px - ax, py - ay)
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / length2, 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


@dataclass(frozen=True)
class Circle:
    """A disc of ``radius`` around ``center``.

    Examples
    --------
    >>> Circle((0.0, 0.0), 1.0).signed_distance(np.array([0.0, 3.0]), np.array([0.0, 0.0])).tolist()
    [-1.0, 2.0]
    """

    center: Point
    radius: float

    def signed_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.hypot(np.asarray(x) - self.center[0], np.asarray(y) - self.center[1]) - self.radius

    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)``."""
        (cx, cy), r = self.center, self.radius
        return cx - r, cx + r, cy - r, cy + r


@dataclass(frozen=True)
class Polygon:
    """A simple polygon given by its vertices in order (either orientation; not closed twice).

    Examples
    --------
    >>> square = Polygon(((0, 0), (2, 0), (2, 2), (0, 2)))
    >>> square.signed_distance(np.array([1.0, 3.0, 1.0]), np.array([1.0, 1.0, 0.5])).tolist()
    [-1.0, 1.0, -0.5]
    """

    vertices: tuple[Point, ...]

    def signed_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        distance, inside = _chain(x, y, self.vertices, closed=True)
        return np.where(inside, -distance, distance)

    def bounds(self) -> tuple[float, float, float, float]:
        v = np.asarray(self.vertices, dtype=float)
        return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max())


@dataclass(frozen=True)
class Polyline:
    """An open chain of segments through ``vertices`` (at least two).

    Examples
    --------
    >>> line = Polyline(((0, 0), (10, 0), (10, 10)))
    >>> line.distance(np.array([5.0, 12.0]), np.array([1.0, 5.0])).tolist()
    [1.0, 2.0]
    """

    vertices: tuple[Point, ...]

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return _chain(x, y, self.vertices, closed=False)[0]

    def signed_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.distance(x, y)

    def bounds(self) -> tuple[float, float, float, float]:
        v = np.asarray(self.vertices, dtype=float)
        return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max())


Shape = Circle | Polygon | Polyline


# -- simple-polygon check ------------------------------------------------------------------------
def _orientation(p: Sequence[Fraction], q: Sequence[Fraction], r: Sequence[Fraction]) -> int:
    """Sign of the cross product (q - p) x (r - p), exactly (floats converted to fractions)."""
    value = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    return (value > 0) - (value < 0)


def _on_segment(p: Sequence[Fraction], q: Sequence[Fraction], r: Sequence[Fraction]) -> bool:
    """``q`` lies within the bounding box of ``p-r`` (used once the three are collinear)."""
    return min(p[0], r[0]) <= q[0] <= max(p[0], r[0]) and min(p[1], r[1]) <= q[1] <= max(p[1], r[1])


def segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool:
    """Whether the closed segments ``a-b`` and ``c-d`` share a point (exact for float input).

    Examples
    --------
    >>> segments_intersect((0, 0), (2, 2), (0, 2), (2, 0)), segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))
    (True, False)
    >>> segments_intersect((0, 0), (2, 0), (1, 0), (3, 0))  # collinear, overlapping
    True
    """
    p1, p2, p3, p4 = ((Fraction(u), Fraction(v)) for u, v in (a, b, c, d))
    o1, o2 = _orientation(p1, p2, p3), _orientation(p1, p2, p4)
    o3, o4 = _orientation(p3, p4, p1), _orientation(p3, p4, p2)
    if o1 != o2 and o3 != o4 and 0 not in (o1, o2, o3, o4):
        return True
    return (
        (o1 == 0 and _on_segment(p1, p3, p2))
        or (o2 == 0 and _on_segment(p1, p4, p2))
        or (o3 == 0 and _on_segment(p3, p1, p4))
        or (o4 == 0 and _on_segment(p3, p2, p4))
    )


def polygon_problem(vertices: Sequence[Point]) -> str:
    """Why ``vertices`` is not a simple polygon with an inside (``""`` when it is one).

    Examples
    --------
    >>> polygon_problem([(0, 0), (1, 0), (1, 1), (0, 1)])
    ''
    >>> polygon_problem([(0, 0), (1, 1), (1, 0), (0, 1)])
    'edges 1 ((0, 0)-(1, 1)) and 3 ((1, 0)-(0, 1)) cross: the polygon intersects itself'
    >>> polygon_problem([(0, 0), (1, 0), (2, 0)])
    'the vertices are all on one line: the polygon has no area'
    """
    n = len(vertices)
    if n < 3:
        return f"a polygon needs at least 3 vertices, got {n}"
    if len({tuple(v) for v in vertices}) != n:
        return "a vertex is repeated (give each corner once; the polygon closes itself)"
    edges = [(vertices[i], vertices[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            neighbours = j == i + 1 or (i == 0 and j == n - 1)
            a, b = edges[i]
            c, d = edges[j]
            if neighbours:
                # adjacent edges share one corner; they may not fold back onto each other
                shared, other_i, other_j = (b, a, d) if j == i + 1 else (a, b, c)
                p0, p1, p2 = ((Fraction(u), Fraction(v)) for u, v in (other_i, shared, other_j))
                if _orientation(p0, p1, p2) == 0 and n > 3 and _folds_back(p0, p1, p2):
                    return f"edges {i + 1} and {j + 1} fold back onto each other at {shared}"
                continue
            if segments_intersect(a, b, c, d):
                return (
                    f"edges {i + 1} ({_point(a)}-{_point(b)}) and {j + 1} ({_point(c)}-{_point(d)}) "
                    "cross: the polygon intersects itself"
                )
    area2 = sum(Fraction(a[0]) * Fraction(b[1]) - Fraction(b[0]) * Fraction(a[1]) for a, b in edges)
    if area2 == 0:
        return "the vertices are all on one line: the polygon has no area"
    return ""


def _folds_back(p0: Sequence[Fraction], corner: Sequence[Fraction], p2: Sequence[Fraction]) -> bool:
    """Collinear neighbours fold back when both far ends lie on the same side of the corner."""
    d1 = (p0[0] - corner[0], p0[1] - corner[1])
    d2 = (p2[0] - corner[0], p2[1] - corner[1])
    return d1[0] * d2[0] + d1[1] * d2[1] > 0


def _point(p: Point) -> str:
    return f"({p[0]:g}, {p[1]:g})"
