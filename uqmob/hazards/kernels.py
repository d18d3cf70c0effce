"""Compiled reductions of a limit state over time: each path's first passage and margin in one pass.

A hazard's verdict on a path is two numbers: the first step at which ``g > 0`` (``n_time`` when
never) and ``max_t g``. Materialising ``g`` for 10^6 paths x 121 steps and reducing it with numpy
cost about 20 s of CPU for five hazards; these kernels compute ``g`` point by point, keep only the
two numbers, and run in parallel over paths.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(inline="always")
def _chain_point(
    px: float,
    py: float,
    vx: np.ndarray,
    vy: np.ndarray,
    inv_length2: np.ndarray,
    slope: np.ndarray,
    closed: bool,
) -> float:
    """Distance from a point to a chain of segments; negative inside when ``closed`` (even-odd).

    ``inv_length2[e]`` is ``1 / |edge e|^2`` (0 for a zero-length edge) and ``slope[e]`` its
    ``dx / dy``: precomputed, so the loop over edges has no division.
    """
    m = vx.size
    edges = m if closed else m - 1
    best = np.inf
    parity = False
    for e in range(edges):
        ax, ay = vx[e], vy[e]
        j = e + 1 if e + 1 < m else 0
        bx, by = vx[j], vy[j]
        dx, dy = bx - ax, by - ay
        t = min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) * inv_length2[e]))
        ex, ey = px - (ax + t * dx), py - (ay + t * dy)
        d2 = ex * ex + ey * ey
        if d2 < best:
            best = d2
        if closed and ((ay > py) != (by > py)):
            if px < ax + (py - ay) * slope[e]:
                parity = not parity
    d = np.sqrt(best)
    return -d if parity else d


@numba.njit(parallel=True, cache=True)
def planar_verdict(
    x: np.ndarray,
    y: np.ndarray,
    shape: int,
    cx: float,
    cy: float,
    radius: float,
    vx: np.ndarray,
    vy: np.ndarray,
    offset: float,
    sign: float,
) -> tuple[np.ndarray, np.ndarray]:
    """First passage and margin of ``g = offset + sign * d`` over rows of ``x``, ``y`` (path, time).

    ``d`` is the signed distance to a circle (``shape`` 0: centre ``cx, cy``, ``radius``), to a
    polygon (1: vertices ``vx, vy``) or the distance to a polyline (2).
    """
    n, n_time = x.shape
    first = np.full(n, n_time, dtype=np.int64)
    margin = np.empty(n)
    # the bounding box of a polygon or polyline: a point outside it is at least its distance to
    # the box away, so where even that bound cannot raise the margin nor start a passage, the
    # exact distance is not needed (g = offset - d only: a lower bound of d bounds g from above)
    prune = shape != 0 and sign < 0
    m = vx.size
    inv_length2 = np.zeros(m)
    slope = np.zeros(m)
    for e in range(m):
        j = e + 1 if e + 1 < m else 0
        dx, dy = vx[j] - vx[e], vy[j] - vy[e]
        if dx * dx + dy * dy > 0.0:
            inv_length2[e] = 1.0 / (dx * dx + dy * dy)
        if dy != 0.0:
            slope[e] = dx / dy
    xmin = vx.min() if vx.size else 0.0
    xmax = vx.max() if vx.size else 0.0
    ymin = vy.min() if vy.size else 0.0
    ymax = vy.max() if vy.size else 0.0
    for i in numba.prange(n):
        best = -np.inf
        hit = n_time
        for k in range(n_time):
            px, py = x[i, k], y[i, k]
            if prune:
                bx = max(xmin - px, 0.0, px - xmax)
                by = max(ymin - py, 0.0, py - ymax)
                # only outside the box: inside it the signed distance may be negative
                if bx > 0.0 or by > 0.0:
                    bound = offset - np.sqrt(bx * bx + by * by)
                    if bound <= best and (bound <= 0 or hit < n_time):
                        continue
            if shape == 0:
                d = np.sqrt((px - cx) ** 2 + (py - cy) ** 2) - radius
            else:
                d = _chain_point(px, py, vx, vy, inv_length2, slope, shape == 1)
            g = offset + sign * d
            if g > best:
                best = g
            if g > 0 and hit == n_time:
                hit = k
        first[i] = hit
        margin[i] = best
    return first, margin


@numba.njit(parallel=True, cache=True)
def window_verdict(g: np.ndarray, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First passage and margin of the running minimum of ``g`` (path, time) over each window
    ``[start[k], k]`` (``start[k] < 0``: no full window yet, ``-inf``); ``start[k] = k`` is ``g`` itself."""
    n, n_time = g.shape
    first = np.full(n, n_time, dtype=np.int64)
    margin = np.empty(n)
    for i in numba.prange(n):
        best = -np.inf
        hit = n_time
        for k in range(n_time):
            s = start[k]
            if s < 0:
                continue
            low = g[i, k]
            for j in range(s, k):
                if g[i, j] < low:
                    low = g[i, j]
            if low > best:
                best = low
            if low > 0 and hit == n_time:
                hit = k
        first[i] = hit
        margin[i] = best
    return first, margin
