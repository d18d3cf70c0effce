"""The paper's ellipse-based estimate: the position taken as Gaussian at each time on its own.

The paper proposes using its confidence ellipses to mark collision-free areas. Taken literally,
that treats ``(x, y)`` at each time as a bivariate normal with the method's mean and covariance;
the probability of being inside a hazard at time ``t`` is then that Gaussian's mass over the
hazard's region (computed from a fixed set of 2^14 scrambled-Sobol normal points, mapped by the
covariance's square root at every time). An output limit uses the output's own normal
approximation, per component (wheel), the largest component's.

What it can and cannot say:

- it is an *instantaneous* probability: the chance of being in the region at ``t``, not of having
  entered it by ``t``. Its largest value over time is a lower bound of the first-passage
  probability, and equal to it only when the spread grows along one direction (a straight drive);
- a curved or skewed spread (a banana-shaped cloud on a slope) is not Gaussian: the estimate can
  be off either way, most in the tails. The sampled estimates next to it show by how much.
- "any" is the largest single hazard's probability at each time (the union needs the joint law).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy import special, stats
from scipy.stats import qmc

from uqmob.contract import TIME
from uqmob.hazards.kinds import Goal, Hazard, Limit, _PlanarHazard

GAUSSIAN_POINTS_LOG2 = 14


def _standard_normal_points(log2: int = GAUSSIAN_POINTS_LOG2, seed: int = 0) -> np.ndarray:
    u = qmc.Sobol(2, scramble=True, seed=seed).random_base2(log2)
    return special.ndtri(np.clip(u, 1e-16, 1 - 1e-16)).T  # (2, M)


def _sqrt_cov(vxx: np.ndarray, vyy: np.ndarray, vxy: np.ndarray) -> np.ndarray:
    """A square root ``L`` (``L L^T = C``) of each 2x2 covariance, shape ``(T, 2, 2)``; a
    symmetric one, so a singular ``C`` (a deterministic start) needs no special case."""
    cov = np.stack([np.stack([vxx, vxy], -1), np.stack([vxy, vyy], -1)], -2)
    w, v = np.linalg.eigh(cov)
    return (v * np.sqrt(np.clip(w, 0, None))[..., None, :]) @ np.swapaxes(v, -1, -2)


def _series(da: Any, n_time: int) -> np.ndarray:
    values = np.asarray(da.transpose(TIME, ...).values if TIME in da.dims else da.values, dtype=float)
    values = values.reshape(values.shape[0], -1) if values.ndim > 1 else values.reshape(-1, 1)
    return np.broadcast_to(values, (n_time, values.shape[1])) if values.shape[0] == 1 else values


def ellipse_probabilities(hazards: Sequence[Hazard], result: Any, time: np.ndarray) -> dict[str, np.ndarray]:
    """``{hazard name: probability per time}`` under the Gaussian approximation (see the module).

    Hazards it cannot judge (``failed``) are left out. ``result`` is any :class:`uqmob.results.Result`.

    Examples
    --------
    >>> import xarray as xr
    >>> from uqmob.results import SampleResult
    >>> from uqmob.hazards.geometry import Polygon
    >>> from uqmob.hazards.kinds import Obstacle
    >>> rng = np.random.default_rng(0)
    >>> y = rng.standard_normal(4000)
    >>> runs = xr.Dataset({"x": ("sample", np.zeros(4000)), "y": ("sample", y)})
    >>> half_plane = Obstacle("wall", shape=Polygon(((-9, 1), (9, 1), (9, 9), (-9, 9))))
    >>> p = ellipse_probabilities([half_plane], SampleResult("monte-carlo", runs, 4000, 0, {}), np.zeros(1))
    >>> bool(abs(p["wall"][0] - stats.norm.sf(1.0)) < 0.01)
    True
    """
    mean, var = result.mean(), result.var()
    n_time = len(time)
    z = None
    out: dict[str, np.ndarray] = {}
    for hazard in hazards:
        if isinstance(hazard, Limit):
            m = _series(mean[hazard.output], n_time)
            s = np.sqrt(_series(var[hazard.output], n_time))
            with np.errstate(divide="ignore", invalid="ignore"):
                if hazard.above is not None:
                    p = stats.norm.sf((hazard.above - m) / s)
                    p = np.where(s > 0, p, (m > hazard.above).astype(float))
                else:
                    p = stats.norm.cdf((hazard.below - m) / s)  # type: ignore[operator]
                    p = np.where(s > 0, p, (m < hazard.below).astype(float))  # type: ignore[operator]
            out[hazard.name] = p.max(axis=1) if p.shape[1] else np.zeros(n_time)
        elif isinstance(hazard, _PlanarHazard):
            if z is None:
                z = _standard_normal_points()
            mx, my = _series(mean[hazard.x], n_time)[:, 0], _series(mean[hazard.y], n_time)[:, 0]
            vxx = _series(var[hazard.x], n_time)[:, 0]
            vyy = _series(var[hazard.y], n_time)[:, 0]
            vxy = _series(result.cov(hazard.x, hazard.y), n_time)[:, 0]
            root = _sqrt_cov(vxx, vyy, vxy)
            px = mx[None, :] + (
                root[:, 0, 0][None, :] * z[0][:, None] + root[:, 0, 1][None, :] * z[1][:, None]
            )
            py = my[None, :] + (
                root[:, 1, 0][None, :] * z[0][:, None] + root[:, 1, 1][None, :] * z[1][:, None]
            )
            if isinstance(hazard, Goal):
                # not inside the region at the deadline, and from then on
                g = hazard.region.signed_distance(px, py)
                judged = (
                    int(np.count_nonzero(time <= hazard.deadline_s + 1e-9 * max(1.0, hazard.deadline_s))) - 1
                )
                p = np.zeros(n_time)
                p[max(judged, 0) :] = float(np.mean(g[:, max(judged, 0)] > 0))
            else:
                g = hazard.limit_state({hazard.x: px, hazard.y: py}, time)
                p = np.mean(g > 0, axis=0)
            out[hazard.name] = p
    return out
