"""A run study's results as xarray Datasets: what :func:`uqmob.run` and :func:`uqmob.open_results` return.

One object for a study run now (in memory or into a folder) and for one reopened from its folder,
so a notebook reads both the same way. Each query takes ``method``:

- :meth:`StudyResults.statistics`, :meth:`~StudyResults.ellipses`, :meth:`~StudyResults.sobol`:
  ``method=None`` gives every method that can answer, stacked along a ``uq_method`` dim (to compare
  them; not ``method``, which ``Dataset.sel`` takes as an argument of its own); a name gives that
  method's alone, without the dim.
- :meth:`StudyResults.runs`, :meth:`~StudyResults.surrogate`, :meth:`~StudyResults.result`: one
  method; ``None`` is allowed when only one method (only one PCE, for the surrogate) can answer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from uqmob.contract import SAMPLE
from uqmob.errors import UserInputError, did_you_mean, unknown_name_message

if TYPE_CHECKING:
    from uqmob.results import Result

#: The dim along which queries with ``method=None`` stack the methods (``.sel(method=...)`` would
#: be taken by xarray as its own argument and silently select nothing).
METHOD = "uq_method"
#: The dim of :meth:`StudyResults.statistics` (``mean``, ``std``, then ``q5``, ``q50``, ...).
STATISTIC = "statistic"
#: The dim of :meth:`StudyResults.sobol`: ``first`` and ``total``.
INDEX = "index"
#: The dim of the parameters in Sobol indices (as :data:`uqmob.results.PARAMETER`).
PARAMETER = "parameter"


class StudyResults:
    """The results of a study: every method's runs and fitted result, queried as Datasets.

    Built by :func:`uqmob.run` and :func:`uqmob.open_results` (from a
    :class:`uqmob.runner.StudyRun`).

    Attributes
    ----------
    study
        The validated :class:`~uqmob.study.Study`.
    out_dir
        The result folder, or None for a study run in memory.
    methods
        The names of the methods that finished, in the study's order.
    errors
        Why each method that failed did so, by name.
    method_runs
        Each finished method's :class:`uqmob.runner.MethodRun`: its design, runs, fitted result,
        ``n_runs``, ``failed_runs``, ``reused_runs`` and ``wall_time_s``.
    """

    def __init__(self, study_run: Any) -> None:
        self._run = study_run
        self.study = study_run.study
        self.out_dir: Path | None = study_run.out_dir
        self.methods: tuple[str, ...] = tuple(study_run.methods)
        self.errors: dict[str, str] = dict(study_run.errors)
        self.method_runs: Mapping[str, Any] = dict(study_run.methods)

    def __repr__(self) -> str:
        where = "in memory" if self.out_dir is None else str(self.out_dir)
        listing = ", ".join(
            f"{name} ({run.kind}, {run.n_runs} runs)" for name, run in self._run.methods.items()
        )
        return f"<StudyResults {self.study.name!r} on {self.study.backend!r}, {where}: {listing}>"

    # -- one method ---------------------------------------------------------------------------------
    def _method(self, method: str | None, able: Sequence[str] | None = None, query: str = "") -> str:
        """The one method ``method`` names (or, for None, the one method among ``able``)."""
        candidates = list(self.methods if able is None else able)
        if method is None:
            if len(candidates) == 1:
                return candidates[0]
            what = f"methods that answer {query}()" if able is not None else "methods"
            raise UserInputError(
                f"{query or 'this query'}: the study has {len(candidates)} {what}"
                f"{': ' + ', '.join(candidates) if candidates else ''}; choose one with method=..."
            )
        if method not in self.methods:
            if method in self.errors:
                raise UserInputError(f"method {method!r} failed while running: {self.errors[method]}")
            raise UserInputError(unknown_name_message("method", method, self.methods))
        return method

    def result(self, method: str | None = None) -> Result:
        """The method's fitted :class:`uqmob.results.Result` (every query: quantiles, probabilities, ...)."""
        return self._run.methods[self._method(method, query="result")].result  # type: ignore[no-any-return]

    def runs(self, method: str | None = None) -> xr.Dataset:
        """The method's runs: its inputs (physical units), every output, ``status`` per run and
        ``compute_time_s``, along ``sample`` (failed runs included, with NaN outputs)."""
        run = self._run.methods[self._method(method, query="runs")]
        inputs = run.design.drop_vars([v for v in run.design.data_vars if v in run.runs])
        return xr.merge([inputs, run.runs], compat="override", join="override").assign_attrs(
            method=run.name, kind=run.kind
        )

    def surrogate(self, method: str | None = None) -> Surrogate:
        """The PCE ``method``'s surrogate as a function of new inputs (see :class:`Surrogate`)."""
        pce = [name for name, run in self._run.methods.items() if run.kind == "pce"]
        name = self._method(method, pce, query="surrogate")
        return Surrogate(self._run.methods[name].result, name)

    # -- every method, or one -----------------------------------------------------------------------
    def _each(self, method: str | None, query: str, compute: Any) -> xr.Dataset:
        """``compute(result)`` for ``method``, or stacked along ``uq_method`` for each method that answers."""
        from uqmob.results import UnsupportedQuery

        if method is not None:
            return compute(self.result(method))  # type: ignore[no-any-return]
        names, parts, refusal = [], [], None
        for name, run in self._run.methods.items():
            try:
                parts.append(compute(run.result))
            except UnsupportedQuery as exc:
                refusal = exc
                continue
            names.append(name)
        if not parts:
            raise refusal or UserInputError(f"{query}: no method finished")
        stacked = xr.concat(parts, dim=METHOD, combine_attrs="drop_conflicts")
        kinds = [self._run.methods[n].kind for n in names]
        return stacked.assign_coords({METHOD: np.array(names), "kind": (METHOD, np.array(kinds))})

    def statistics(self, method: str | None = None, quantiles: Sequence[float] = ()) -> xr.Dataset:
        """Mean, standard deviation (and ``quantiles``) of every output over time.

        Each output is one variable (units kept) with a ``statistic`` dim: ``mean``, ``std``, then
        ``q5``, ``q50``, ... for ``quantiles=(0.05, 0.5)``. A PCE's quantiles come from sampling its
        surrogate at every step (:meth:`uqmob.results.PCEResult.quantile`): seconds for long series.
        """

        def compute(result: Result) -> xr.Dataset:
            parts = [result.mean(), result.std()]
            labels = ["mean", "std"]
            if len(quantiles):
                q = result.quantile(list(quantiles))
                for level in q["quantile"].values:
                    parts.append(q.sel(quantile=level, drop=True))
                    labels.append(f"q{100 * float(level):g}")
            out = xr.concat(parts, dim=STATISTIC, combine_attrs="override")
            out = out.assign_coords({STATISTIC: np.array(labels)})
            for name in out.data_vars:  # the mean's attrs: the output's own units
                out[name].attrs = dict(parts[0][name].attrs)
            return out

        return self._each(method, "statistics", compute)

    def ellipses(
        self,
        method: str | None = None,
        x: str = "x",
        y: str = "y",
        probabilities: float | Sequence[float] | None = None,
    ) -> xr.Dataset:
        """Confidence ellipses of ``(x, y)`` at every time step (default probabilities: the study's
        ``[analysis].ellipse_probabilities``); variables as :func:`uqmob.ellipses.confidence_ellipses`."""
        levels = self.study.analysis.ellipse_probabilities if probabilities is None else probabilities
        return self._each(method, "ellipses", lambda result: result.ellipses(x, y, levels))

    def sobol(self, method: str | None = None) -> xr.Dataset:
        """First-order and total Sobol indices of every output (PCE methods), dims ``index``
        (``first``, ``total``) and ``parameter``."""

        def compute(result: Result) -> xr.Dataset:
            both = [result.sobol_first(), result.sobol_total()]
            out = xr.concat(both, dim=INDEX, combine_attrs="override")
            return out.assign_coords({INDEX: np.array(["first", "total"])}).transpose(INDEX, PARAMETER, ...)

        return self._each(method, "sobol", compute)

    # -- the study as a whole -----------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """What ``summary.json`` holds (final values, ellipses, Sobol indices per method)."""
        from uqmob.summary import summarize

        return summarize(self._run)

    def save(self, out: str | Path, *, report: bool = True) -> StudyResults:
        """Store these results in the folder ``out`` as ``uqmob run --out`` would (one netCDF file
        per method, ``summary.json`` and, unless ``report=False``, ``report.md``), without running
        anything again; returns the stored results (``out_dir`` set).

        The runs are kept in the method files, not in a run cache (``out/runs``): a later
        ``uqmob.run(study, out)`` runs them again. :func:`uqmob.open_results` reopens the folder.
        """
        import dataclasses

        from uqmob.runner import finish, provenance
        from uqmob.store import method_path, write_method_file

        folder = Path(out)
        if folder.exists() and not folder.is_dir():
            raise UserInputError(f"save: {folder} exists and is not a folder; give a folder (it is created)")
        folder.mkdir(parents=True, exist_ok=True)
        for name, run in self._run.methods.items():
            attrs = provenance(self.study, run, self._run.executor)
            write_method_file(method_path(folder, name), run.design, run.runs, run.result.to_dataset(), attrs)
        stored = dataclasses.replace(self._run, out_dir=folder)
        finish(stored, report=report and bool(stored.methods))
        return StudyResults(stored)

    def write_report(self) -> Path:
        """(Re)write ``summary.json`` and ``report.md`` in the result folder; returns the report's path."""
        if self.out_dir is None:
            raise UserInputError(
                "write_report: these results are in memory; run the study with out=DIR to store and report it"
            )
        from uqmob.runner import finish

        finish(self._run, report=True)
        return self.out_dir / "report.md"


class Surrogate:
    """A fitted PCE as a function: inputs in physical units in, every output out.

    Call it with a Dataset (one variable per uncertain parameter, dim ``sample``) or a dict of
    arrays (or numbers) of equal length; it returns a Dataset with dim ``sample`` and the outputs'
    other dims (``time``, ``wheel``), units kept.

    Attributes
    ----------
    parameters
        The uncertain parameters it takes, in order.
    outputs
        The outputs it gives.
    method
        The study method it was fitted by.
    """

    def __init__(self, result: Any, method: str) -> None:
        self._result = result
        self.method = method
        self.parameters: tuple[str, ...] = tuple(result.space.names)
        self.outputs: tuple[str, ...] = tuple(map(str, result.output_names))

    def __repr__(self) -> str:
        return f"<Surrogate {self.method!r}: ({', '.join(self.parameters)}) -> {', '.join(self.outputs)}>"

    def __call__(self, inputs: xr.Dataset | Mapping[str, Any]) -> xr.Dataset:
        points = inputs if isinstance(inputs, xr.Dataset) else self._as_dataset(inputs)
        unknown = [str(n) for n in points.data_vars if n not in self.parameters]
        if unknown:
            raise UserInputError(
                "; ".join(
                    f"surrogate input {name!r}: not a parameter of the study"
                    + did_you_mean(name, self.parameters)
                    for name in unknown
                )
                + f"; parameters: {', '.join(self.parameters)}"
            )
        return self._result.surrogate(points)  # type: ignore[no-any-return]

    def _as_dataset(self, inputs: Mapping[str, Any]) -> xr.Dataset:
        if not isinstance(inputs, Mapping):
            raise UserInputError(
                f"surrogate inputs: a Dataset or a dict of arrays by parameter, got {type(inputs).__name__}"
            )
        try:
            columns = {str(k): np.atleast_1d(np.asarray(v, dtype=float)) for k, v in inputs.items()}
        except (TypeError, ValueError) as exc:
            raise UserInputError(f"surrogate inputs: every value must be numbers ({exc})") from exc
        shapes = {k: v.shape for k, v in columns.items()}
        try:
            if any(len(shape) != 1 for shape in shapes.values()):
                raise ValueError
            arrays = np.broadcast_arrays(*columns.values())
        except ValueError:
            raise UserInputError(
                "surrogate inputs: numbers or 1-D arrays of one length (numbers are repeated), "
                f"got shapes {shapes}"
            ) from None
        return xr.Dataset({k: (SAMPLE, a) for k, a in zip(columns, arrays, strict=True)})
