"""Choosing the integration step: halve it until halving no longer moves where the rover ends up.

A rover backend's step is right for a soil and a terrain model only where the traverse has
converged: the wheel forces are stiff (thousands of N s/m against a 13 kg rover) and a model other
than the one a default was tuned for can need a much finer step. With ``dt_s = "auto"`` (the
default) the backend runs a few probe inputs (the nominal ones, and the extremes of the study's
ranges when the runner gives them) at a start step and at half of it, and halves again while
halving moves some final position of the centre of mass by ``step_tolerance_m`` or more (1 mm by
default), or a run ``ok`` at one of the two steps fails at the other (the energy audit, a
divergence). It keeps the longest step that passed (so a study whose default already converges
runs at it, unchanged). A step below ``min_step_s`` is not tried: the study stops with a
:class:`StepSizeError` naming ``dt_s``, the steps tried and what halving changed.

A fixed ``dt_s`` gets the same check once (that step against half of it): a warning, not an error.

:func:`choose_step` does the search for any function from a step to the probes' final positions
and statuses; :class:`StepChoice` is its result (what the runner prints and records).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from uqmob.errors import ScenarioError

Array = npt.NDArray[np.float64]

#: Halving may move a final position by less than this [m] (the ``step_tolerance_m`` option's default).
DEFAULT_STEP_TOLERANCE_M = 1e-3
#: The shortest step the search tries [s] (the ``min_step_s`` option's default).
DEFAULT_MIN_STEP_S = 1e-4
#: The value of ``dt_s`` that asks for the search.
AUTO = "auto"


class StepSizeError(ScenarioError):
    """No step down to ``min_step_s`` converged: the message names dt_s, the steps and the changes."""


class StepSizeWarning(UserWarning):
    """A fixed ``dt_s`` that has not converged: halving it moves a final position too much."""


@dataclass(frozen=True)
class StepChoice:
    """What the step search found.

    Attributes
    ----------
    dt_s : float
        The step the runs use [s].
    steps : tuple of float
        Every step run, longest first.
    changes_m : tuple of float
        For each step but the last, the largest change of a probe's final position when halving it [m]
        (``inf`` when a probe ran at one step and failed at the other).
    tolerance_m : float
        The tolerance on those changes.
    auto : bool
        Whether ``dt_s = "auto"`` chose the step (else it is the scenario's, checked).
    converged : bool
        Whether halving ``dt_s`` moves every final position by less than the tolerance.
    probes : int
        Number of probe inputs.
    status_changes : tuple of str
        ``"<status at dt> -> <status at dt / 2>"`` of the probes ``ok`` at one of the last two steps only.
    """

    dt_s: float
    steps: tuple[float, ...]
    changes_m: tuple[float, ...]
    tolerance_m: float
    auto: bool
    converged: bool
    probes: int
    status_changes: tuple[str, ...] = field(default=())

    def describe(self, backend: str = "") -> str:
        """One line for the user: the step, how it was found, what halving changed.

        Examples
        --------
        >>> choice = StepChoice(0.02, (0.02, 0.01), (4.9e-4,), 1e-3, True, True, 3)
        >>> print(choice.describe("numpy-rover"))  # doctest: +NORMALIZE_WHITESPACE
        numpy-rover: dt_s = auto chose 0.02 s: halving it moves the final positions of 3 probe runs
        by at most 0.49 mm (tolerance 1 mm; steps tried: 0.02, 0.01 s)
        """
        who = f"{backend}: " if backend else ""
        steps = ", ".join(f"{s:.4g}" for s in self.steps)
        change = self.changes_m[len(self.steps) - 2] if self.converged else self.changes_m[-1]
        moved = f"by at most {1e3 * change:.2g} mm" if math.isfinite(change) else "from ok to failed or back"
        tolerance = f"tolerance {1e3 * self.tolerance_m:.3g} mm; steps tried: {steps} s"
        if self.auto:
            head = f"{who}dt_s = {AUTO} chose {self.dt_s:.4g} s"
        else:
            head = f"{who}dt_s = {self.dt_s:.4g} s"
        if self.converged:
            runs = f"{self.probes} probe runs"
            return f"{head}: halving it moves the final positions of {runs} {moved} ({tolerance})"
        return (
            f"{head} has not converged: halving it moves the final position of a probe run {moved} "
            f"({tolerance}); a shorter dt_s is needed"
        )


def largest_change(coarse: Array, fine: Array) -> float:
    """The largest distance between two sets of final positions (n, 3) [m].

    A probe that failed at both steps (NaN at both) is left out: it fails whatever the step. One
    that ran at one step only counts as ``inf``.

    Examples
    --------
    >>> a = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [np.nan] * 3])
    >>> largest_change(a, a + [0.003, 0.004, 0.0])
    0.005
    >>> largest_change(a[:1], np.full((1, 3), np.nan))
    inf
    """
    coarse_ok = np.isfinite(coarse).all(axis=1)
    fine_ok = np.isfinite(fine).all(axis=1)
    if np.any(coarse_ok != fine_ok):
        return math.inf
    both = coarse_ok & fine_ok
    if not both.any():
        return 0.0
    return float(np.round(np.max(np.linalg.norm(coarse[both] - fine[both], axis=1)), 15))


def start_step(preferred: float, output_interval: float) -> float:
    """The longest step at most ``preferred`` that divides ``output_interval`` into whole steps.

    Examples
    --------
    >>> start_step(0.02, 0.5), start_step(0.02, 0.01), start_step(0.002, 0.03)
    (0.02, 0.01, 0.002)
    """
    parts = max(1, math.ceil(output_interval / preferred - 1e-9))
    return output_interval / parts


def choose_step(
    run: Callable[[float], tuple[Array, Sequence[str]]],
    start: float,
    tolerance: float = DEFAULT_STEP_TOLERANCE_M,
    floor: float = DEFAULT_MIN_STEP_S,
    auto: bool = True,
    backend: str = "",
) -> StepChoice:
    """Halve ``start`` until halving moves every final position by less than ``tolerance``.

    Parameters
    ----------
    run : callable
        ``run(dt)``: the probes' final positions (n, 3) [m] (NaN for a failed run) and statuses.
    start : float
        The first (longest) step [s].
    tolerance : float
        [m].
    floor : float
        The shortest step to run [s].
    auto : bool
        Search (True) or only check ``start`` against ``start / 2`` (False: never raises).
    backend : str
        The backend's name, for the messages.

    Raises
    ------
    StepSizeError
        When ``auto`` and halving still moves a final position by ``tolerance`` or more at the
        last step above ``floor``.

    Examples
    --------
    A first-order method's error, 0.5 m per second of step (halving changes the result by 0.25 dt):

    >>> def run(dt):
    ...     return np.array([[1.0 + 0.5 * dt, 0.0, 0.0]]), ["ok"]
    >>> choice = choose_step(run, 0.02)
    >>> choice.dt_s, choice.steps
    (0.0025, (0.02, 0.01, 0.005, 0.0025, 0.00125))
    >>> try:
    ...     choose_step(run, 0.02, floor=0.004)
    ... except StepSizeError as exc:
    ...     print(exc)  # doctest: +NORMALIZE_WHITESPACE
    dt_s = auto: no step from 0.02 s down to the floor min_step_s = 0.004 s converged: halving
    0.02, 0.01 s moved a final position by 5, 2.5 mm (tolerance 1 mm); give a finer min_step_s,
    a larger step_tolerance_m, or check the terrain model
    """
    steps = [start]
    changes: list[float] = []
    coarse, coarse_status = run(start)
    dt = start
    while True:
        fine, fine_status = run(dt / 2.0)
        steps.append(dt / 2.0)
        change = largest_change(coarse, fine)
        # A run ok at one step and failed at the other (the energy audit, a divergence) has not converged.
        differ = tuple(
            f"{c} -> {f}"
            for c, f in zip(coarse_status, fine_status, strict=True)
            if (c == "ok") != (f == "ok")
        )
        if differ:
            change = math.inf
        changes.append(change)
        converged = change < tolerance
        if converged or not auto:
            return StepChoice(
                dt, tuple(steps), tuple(changes), tolerance, auto, converged, len(coarse), differ
            )
        if dt / 4.0 < floor * (1.0 - 1e-9):
            tried = ", ".join(f"{s:.4g}" for s in steps[:-1])
            moved = ", ".join(
                f"{1e3 * c:.2g}" if math.isfinite(c) else "inf (a run failed at one step)" for c in changes
            )
            raise StepSizeError(
                f"{backend + ': ' if backend else ''}dt_s = {AUTO}: no step from {start:.4g} s down to the "
                f"floor min_step_s = {floor:.4g} s converged: halving {tried} s moved a final position by "
                f"{moved} mm (tolerance {1e3 * tolerance:.3g} mm); give a finer min_step_s, a larger "
                "step_tolerance_m, or check the terrain model"
            )
        dt /= 2.0
        coarse, coarse_status = fine, fine_status
