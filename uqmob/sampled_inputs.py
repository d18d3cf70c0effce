"""Inputs given as samples: joint draws from a file (a posterior, or any CSV or netCDF of draws).

A study names the file and which of its columns (CSV) or variables (netCDF) are inputs:

.. code-block:: toml

    [parameters_from_samples]
    file = "calibrate-out/posterior.nc"     # relative to the study file's folder
    parameters = ["cohesion", "friction_angle"]
    units = {cohesion = "Pa", friction_angle = "deg"}   # optional, see below

Every named input must be a backend parameter and must not also be in ``[parameters]``; the
other ``[parameters]`` are independent of the drawn ones (their own ``[correlation]`` still
applies among themselves). The draws' units are those the file states (a netCDF variable's
``attrs["units"]``, a CSV header ``cohesion [Pa]``), else the ``units`` table's, else the
backend's; whichever is stated must be the backend's. At least :data:`MIN_DRAWS` rows, every
value finite.

How each method uses the draws
------------------------------
``monte-carlo``
    Whole rows of the file, so the draws' joint dependence is kept exactly and nothing is
    fitted: the rows are taken in a random permutation, without replacement, so a Monte Carlo
    may ask at most as many runs as there are rows (``uqmob validate`` refuses more: repeated
    rows would make its standard errors, which assume independent draws, too small).
every other design (PCE of any fit and design, LHS, Sobol, kriging, sampling Sobol)
    A fitted model of the draws in the independent standard space: each input's marginal is a
    Gaussian kernel density of its draws, with Silverman's robust bandwidth
    ``h = 0.9 min(s, IQR / 1.349) n^(-1/5)`` (Silverman 1986, eq. 3.31: the plain ``s n^(-1/5)`` of
    :class:`scipy.stats.gaussian_kde` oversmooths skewed draws, a lognormal's into negative values)
    and Jones' variance correction (the
    centres shrunk towards the mean so that the density's mean and variance are the draws' own;
    Jones, 1991, Comput. Stat. Data Anal. 11:3-15); the inputs are tied by a Gaussian copula
    whose matrix is the correlation of the draws' normal scores ``u = Phi^-1(F_kde(x))``. The
    inverse Nataf map of :mod:`uqmob.dependence` (``z = L^-1 u``) makes every input's standard
    variable an independent standard normal (Hermite polynomials). A Latin hypercube therefore
    stratifies the independent ``z``, not the rows. Sobol indices are those of ``z`` in the
    order of the inputs, as for ``[correlation]``.

The kernel density has unbounded support: draws close to a parameter's bound put a little mass
beyond it (``uqmob validate`` says how much, as for a ``[parameters]`` distribution).
"""

from __future__ import annotations

import hashlib
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.special
import xarray as xr

from uqmob.contract import SAMPLE, is_snake_case
from uqmob.dependence import CopulaMarginal, CorrelatedParameterSpace, matrix_problems
from uqmob.errors import UserInputError, did_you_mean
from uqmob.parameters import ParameterSpace, UncertainParameter

#: The study table that names a file of draws.
TABLE = "parameters_from_samples"
#: Keys of that table.
KEYS = ("file", "parameters", "units")
#: Fewest draws accepted: fewer describe neither a marginal's shape nor a correlation.
MIN_DRAWS = 50
#: Nodes of the tabulated maps between an input and its normal score.
GRID_NODES = 1025
#: The grid spans the (shrunk) draws and this many bandwidths beyond them.
GRID_MARGIN = 8.0
#: File suffixes read as netCDF (through xarray), and as CSV (through pandas).
NETCDF_SUFFIXES = (".nc", ".nc4", ".netcdf", ".h5")
CSV_SUFFIXES = (".csv", ".txt")
_HEADER = re.compile(r"^(?P<name>[A-Za-z0-9_]+)(\s*\[(?P<units>[^\]]*)\])?$")
#: The method kind whose design resamples the rows themselves.
ROW_DESIGN = "monte-carlo"


class KernelDensityMap:
    """A variance-corrected Gaussian kernel density of 1-D draws, and its map to the normal score.

    ``to_score(x) = Phi^-1(F(x))`` and its inverse ``to_value(u)`` are tabulated on
    :data:`GRID_NODES` nodes and interpolated linearly (each the exact inverse of the other),
    extrapolated linearly beyond the grid (the density's tails are Gaussian, where the score is
    linear in ``x``). The lower half of the scores comes from the CDF, the upper half from the
    survival function, so both tails keep their precision.

    Examples
    --------
    >>> draws = np.random.default_rng(0).normal(5.0, 2.0, 4000)
    >>> kde = KernelDensityMap(draws)
    >>> round(kde.mean, 6) == round(float(draws.mean()), 6), round(kde.std / float(draws.std(ddof=1)), 9)
    (True, 1.0)
    >>> x = kde.to_value(np.array([-1.0, 0.0, 1.0]))
    >>> np.allclose(kde.to_score(x), [-1.0, 0.0, 1.0])
    True
    """

    def __init__(self, draws: np.ndarray) -> None:
        x = np.asarray(draws, dtype=float).ravel()
        n = x.size
        mean, var = float(x.mean()), float(x.var(ddof=1))
        biased = float(x.var())
        q25, q75 = np.quantile(x, [0.25, 0.75])
        scale = min(math.sqrt(var), float(q75 - q25) / 1.349) or math.sqrt(var)
        h = 0.9 * scale * n ** (-1.0 / 5.0)  # Silverman's robust rule of thumb
        # shrink the centres by a and use the bandwidth a h: the mixture's variance is
        # a^2 (biased + h^2), set equal to the draws' own (unbiased) variance
        a = math.sqrt(var / (biased + h**2))
        self.centres = mean + a * (x - mean)
        self.bandwidth = a * h
        self.mean, self.std, self.n_draws = mean, math.sqrt(var), n
        low = float(self.centres.min()) - GRID_MARGIN * self.bandwidth
        high = float(self.centres.max()) + GRID_MARGIN * self.bandwidth
        grid = np.linspace(low, high, GRID_NODES)
        cdf, sf = self._cdf_sf(grid)
        score = np.where(cdf < 0.5, scipy.special.ndtri(cdf), -scipy.special.ndtri(sf))
        keep = np.concatenate([[True], np.diff(score) > 0])  # strictly increasing nodes only
        self.grid, self.scores = grid[keep], score[keep]

    def _cdf_sf(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """CDF and survival function at ``t``; the survival function summed only above the median
        (below it ``1 - cdf`` is exact enough), the CDF only below (likewise)."""
        median = float(np.median(self.centres))
        cdf, sf = np.empty(t.size), np.empty(t.size)
        step = max(1, 2_000_000 // self.centres.size)  # bounded memory for large files
        for start in range(0, t.size, step):
            part = t[start : start + step]
            block = (part[:, None] - self.centres[None, :]) / self.bandwidth
            low = part <= median
            c = np.empty(part.size)
            c[low] = scipy.special.ndtr(block[low]).mean(axis=1)
            sf_part = np.empty(part.size)
            sf_part[~low] = scipy.special.ndtr(-block[~low]).mean(axis=1)
            sf_part[low], c[~low] = 1.0 - c[low], 1.0 - sf_part[~low]
            cdf[start : start + step], sf[start : start + step] = c, sf_part
        return cdf, sf

    def cdf(self, x: np.ndarray) -> np.ndarray:
        """The density's CDF at ``x`` (exact, not tabulated)."""
        return self._cdf_sf(np.asarray(x, dtype=float).ravel())[0].reshape(np.shape(x))

    @staticmethod
    def _interp(v: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
        out = np.interp(v, xp, fp)
        low, high = v < xp[0], v > xp[-1]
        if low.any():
            out[low] = fp[0] + (v[low] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
        if high.any():
            out[high] = fp[-1] + (v[high] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
        return out

    def to_score(self, x: np.ndarray) -> np.ndarray:
        """The normal score ``Phi^-1(F(x))`` of physical values ``x``."""
        x = np.asarray(x, dtype=float)
        return self._interp(x.ravel(), self.grid, self.scores).reshape(x.shape)

    def to_value(self, u: np.ndarray) -> np.ndarray:
        """The physical value of normal score ``u``: ``F^-1(Phi(u))``."""
        u = np.asarray(u, dtype=float)
        return self._interp(u.ravel(), self.scores, self.grid).reshape(u.shape)


@dataclass(frozen=True)
class SampledMarginal(CopulaMarginal):
    """An input defined by draws: a kernel-density marginal inside the fitted Gaussian copula.

    ``distribution`` is ``"kernel-density"``; ``numbers`` are the draws' mean and std.
    """

    density: KernelDensityMap | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        import chaospy as cp

        if self.density is None:
            raise ValueError(f"sampled input {self.name!r} needs its kernel density")
        object.__setattr__(self, "numbers", {"mean": self.density.mean, "std": self.density.std})
        object.__setattr__(self, "_standard", cp.Normal(0.0, 1.0))

    def problems(self) -> list[str]:
        return []

    def to_physical(self, xi: np.ndarray) -> np.ndarray:
        assert self.density is not None
        return self.density.to_value(np.asarray(xi, dtype=float))

    def to_standard(self, x: np.ndarray) -> np.ndarray:
        assert self.density is not None
        return self.density.to_score(np.asarray(x, dtype=float))

    @property
    def support(self) -> tuple[float, float]:
        return -math.inf, math.inf

    def outside_support(self, x: np.ndarray) -> np.ndarray:
        return ~np.isfinite(np.asarray(x, dtype=float))

    def physical(self) -> Any:
        raise UserInputError(
            f"input {self.name!r} is given as draws (a kernel density): it has no closed-form distribution"
        )

    def describe(self) -> str:
        assert self.density is not None
        units = f" [{self.units}]" if self.units else ""
        return (
            f"{self.name} ~ kernel density of {self.density.n_draws} draws (mean={self.density.mean:g}, "
            f"std={self.density.std:g}, bandwidth={self.density.bandwidth:g}){units}"
        )


@dataclass(frozen=True)
class SampledInputs:
    """A checked ``[parameters_from_samples]`` table and its draws (see the module docstring)."""

    file: str
    path: Path
    names: tuple[str, ...]
    units: Mapping[str, str]
    draws: np.ndarray = field(compare=False, repr=False)  # (d, n), in the order of names
    sha256: str = ""
    _built: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_draws(self) -> int:
        return int(self.draws.shape[1])

    def marginals(self) -> list[SampledMarginal]:
        """One kernel-density marginal per input (built once)."""
        if "marginals" not in self._built:
            self._built["marginals"] = self._marginals()
        return list(self._built["marginals"])

    def _marginals(self) -> list[SampledMarginal]:
        return [
            SampledMarginal(
                name,
                "kernel-density",
                {},
                self.units.get(name, ""),
                f"{name}: kernel density of {self.n_draws} draws from {self.file}",
                density=KernelDensityMap(row),
            )
            for name, row in zip(self.names, self.draws, strict=True)
        ]

    def copula(self, marginals: Sequence[SampledMarginal]) -> np.ndarray:
        """The Gaussian copula's matrix: the correlation of the draws' normal scores."""
        scores = np.stack(
            [
                m.to_standard(m.density.centres) if m.density is not None else row
                for m, row in zip(marginals, self.draws, strict=True)
            ]
        )
        return np.atleast_2d(np.corrcoef(scores))

    def describe(self) -> str:
        """One line for the report."""
        return (
            f"{', '.join(self.names)}: {self.n_draws} joint draws from `{self.file}` (sha256 "
            f"{self.sha256[:12]}); Monte Carlo resamples whole rows; every other design uses Gaussian "
            "kernel-density marginals (Scott's bandwidth, variance-corrected) tied by a Gaussian copula "
            "fitted to the draws' normal scores"
        )


class SampledParameterSpace(CorrelatedParameterSpace):
    """A Gaussian copula over ``[parameters]`` and inputs given as draws; Monte Carlo resamples the rows.

    The copula's matrix is block-diagonal: ``[correlation]`` among ``[parameters]``, the draws'
    normal-score correlation among the sampled inputs, none between the two groups.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> a = rng.normal(0.0, 1.0, 500)
    >>> draws = np.stack([a, 0.8 * a + 0.6 * rng.normal(0.0, 1.0, 500)])
    >>> samples = SampledInputs("d.csv", Path("d.csv"), ("a", "b"), {}, draws)
    >>> space = SampledParameterSpace.build(None, None, samples)
    >>> design = space.resampled_rows(100, seed=0)
    >>> bool(np.isin(design["a"].values, a).all()), round(float(space.correlation[0, 1]), 1)
    (True, 0.8)
    """

    def __init__(
        self, parameters: Sequence[UncertainParameter], correlation: np.ndarray, samples: SampledInputs
    ) -> None:
        super().__init__(parameters, correlation)
        self.samples = samples
        self.sampled_index = [self.names.index(n) for n in samples.names]

    @classmethod
    def build(
        cls, space: ParameterSpace | None, correlation: np.ndarray | None, samples: SampledInputs
    ) -> SampledParameterSpace:
        """``space`` (the ``[parameters]``, None without) with ``correlation``, then the sampled inputs."""
        marginals = samples.marginals()
        block = samples.copula(marginals)
        problems = matrix_problems(block, samples.names)
        if problems:
            raise UserInputError(
                f"{samples.file}: the draws' normal scores: "
                + "; ".join(problems)
                + " (is one column a function of the others?)"
            )
        own = list(space.parameters) if space is not None else []
        k = len(own)
        matrix = np.eye(k + len(marginals))
        if k:
            matrix[:k, :k] = correlation if correlation is not None else np.eye(k)
        matrix[k:, k:] = block
        return cls([*own, *marginals], matrix, samples)

    def __repr__(self) -> str:
        return f"SampledParameterSpace({', '.join(self.names)})"

    def describe(self) -> str:
        return super().describe() + "\nDrawn inputs: " + self.samples.describe()

    def resampled_rows(self, n: int, seed: int) -> xr.Dataset:
        """A Monte Carlo design of ``n`` points: the file's rows for the sampled inputs (see the module)."""
        rng = np.random.default_rng(seed)
        x = self.to_physical(rng.standard_normal((self.dimension, n)))
        rows = self.samples.n_draws
        order = np.concatenate([rng.permutation(rows) for _ in range(-(-n // rows))])[:n]
        x[self.sampled_index] = self.samples.draws[:, order]
        design = xr.Dataset(
            {
                p.name: (SAMPLE, row, {"units": p.units, "long_name": p.description or p.name})
                for p, row in zip(self.parameters, x, strict=True)
            },
            coords={SAMPLE: np.arange(n)},
        )
        design.attrs["resampled_rows"] = f"{', '.join(self.samples.names)} from {self.samples.file}"
        return design


# -- reading and checking -----------------------------------------------------------------------


def _read(path: Path, where: str) -> tuple[dict[str, np.ndarray], dict[str, str], list[str]]:
    """Every column or variable of the file as float arrays, their units, and the problems."""
    suffix = path.suffix.lower()
    if suffix in NETCDF_SUFFIXES:
        try:
            with xr.open_dataset(path) as ds:
                ds = ds.load()
        except Exception as exc:  # netCDF readers raise many types for a broken file
            return {}, {}, [f"{where}: cannot read it as netCDF: {exc}"]
        columns: dict[str, np.ndarray] = {}
        units: dict[str, str] = {}
        for name, var in ds.data_vars.items():
            if var.ndim != 1 or not np.issubdtype(var.dtype, np.number):
                continue  # only one value per draw can be an input
            columns[str(name)] = np.asarray(var.values, dtype=float)
            if var.attrs.get("units"):
                units[str(name)] = str(var.attrs["units"])
        return columns, units, []
    if suffix in CSV_SUFFIXES:
        import pandas as pd

        try:
            frame = pd.read_csv(path, skipinitialspace=True)
        except (ValueError, OSError, UnicodeDecodeError) as exc:
            return {}, {}, [f"{where}: cannot read it as CSV: {exc}"]
        columns, units = {}, {}
        for column in frame.columns:
            match = _HEADER.match(str(column).strip())
            name = match["name"] if match else str(column).strip()
            values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
            columns[name] = values
            if match and match["units"] is not None:
                units[name] = match["units"].strip()
        return columns, units, []
    return (
        {},
        {},
        [
            f"{where}: unknown format {path.suffix!r}; allowed: a CSV ({', '.join(CSV_SUFFIXES)}) or "
            f"netCDF ({', '.join(NETCDF_SUFFIXES)}) file of draws, one column or variable per input"
        ],
    )


def _rows_text(rows: np.ndarray) -> str:
    shown = ", ".join(str(int(r) + 1) for r in rows[:5])
    return shown + (f" and {rows.size - 5} more" if rows.size > 5 else "")


def samples_problems(
    table: Any, source: str, base_dir: Path, *, read_file: bool = True
) -> tuple[SampledInputs | None, list[str]]:
    """The ``[parameters_from_samples]`` table checked and its draws read; every problem at once.

    Backend-dependent checks (each name is a backend parameter, the units are its units) are
    :func:`backend_problems`'. With ``read_file=False`` a missing file is not a problem (a study
    re-read from a store) and the draws are then left out (None).

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> _ = (folder / "d.csv").write_text("a,b\\n" + "".join(f"{i},{2 * i}\\n" for i in range(60)))
    >>> samples, problems = samples_problems({"file": "d.csv", "parameters": ["a", "c"]}, "s.toml", folder)
    >>> print(problems[0])  # doctest: +ELLIPSIS
    s.toml: [parameters_from_samples].parameters: 'c' is not a column of .../d.csv; columns: a, b
    """
    here = f"{source}: [{TABLE}]"
    if not isinstance(table, Mapping):
        return None, [f'{here}: must be a table with file = "..." and parameters = [names]']
    problems = [
        f"{here}.{key}: unknown key{did_you_mean(str(key), KEYS)}; allowed: {', '.join(KEYS)}"
        for key in table
        if key not in KEYS
    ]
    file, names, units = table.get("file"), table.get("parameters"), table.get("units", {})
    if file is None:
        problems.append(f"{here}.file: missing; required: the CSV or netCDF file of draws")
    elif not isinstance(file, str) or not file:
        problems.append(f"{here}.file = {file!r}: must be a file name (relative to the study's folder)")
        file = None
    if names is None:
        problems.append(f"{here}.parameters: missing; required: the names of the drawn inputs")
        names = []
    elif not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
        problems.append(f"{here}.parameters = {names!r}: must be a non-empty list of names")
        names = []
    else:
        for n in names:
            if not is_snake_case(n):
                problems.append(f"{here}.parameters: {n!r}: names are snake_case")
        doubled = sorted({n for n in names if names.count(n) > 1})
        if doubled:
            problems.append(f"{here}.parameters: {', '.join(doubled)} named twice")
    if not isinstance(units, Mapping) or not all(isinstance(v, str) for v in units.values()):
        problems.append(f'{here}.units = {units!r}: must be a table of name = "units"')
        units = {}
    for n in units:
        if n not in names:
            problems.append(f"{here}.units.{n}: not in parameters{did_you_mean(str(n), names)}")
    if file is None:
        return None, problems
    path = Path(file).expanduser()
    path = path if path.is_absolute() else (base_dir / path)
    at = f"{here}.file = {file!r}"
    if not path.is_file():
        if read_file:
            problems.append(f"{at}: no such file ({path})")
        return None, problems
    columns, file_units, read_problems = _read(path, at)
    problems.extend(read_problems)
    if read_problems:
        return None, problems
    present = [n for n in names if n in columns]
    for n in names:
        if n not in columns:
            problems.append(
                f"{here}.parameters: {n!r} is not a column of {path}{did_you_mean(n, columns)}; "
                f"columns: {', '.join(columns) or '(none)'}"
            )
    for n in present:
        bad = np.flatnonzero(~np.isfinite(columns[n]))
        if bad.size:
            problems.append(
                f"{at}: {n} is not a finite number in {bad.size} of {columns[n].size} draws (draw "
                f"{_rows_text(bad)}, counted from 1): remove those draws"
            )
        elif columns[n].size >= 2 and not np.ptp(columns[n]) > 0:
            problems.append(
                f"{at}: {n} is the same ({columns[n][0]:g}) in every draw: a fixed value, not an input"
            )
        if n in file_units and n in units and file_units[n] != units[n]:
            problems.append(f"{here}.units.{n} = {units[n]!r}: the file gives {n} in {file_units[n]!r}")
    n_rows = max((columns[n].size for n in present), default=0)
    if present and n_rows < MIN_DRAWS:
        problems.append(
            f"{at}: {n_rows} draws; at least {MIN_DRAWS} are needed to describe the inputs' distribution"
        )
    if problems:
        return None, problems
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return (
        SampledInputs(
            file=file,
            path=path.resolve(),
            names=tuple(names),
            units={n: file_units.get(n, units.get(n, "")) for n in names},
            draws=np.stack([columns[n] for n in names]),
            sha256=digest,
        ),
        problems,
    )


def backend_problems(
    table: Any,
    samples: SampledInputs | None,
    declared: Mapping[str, Any],
    parameters: Mapping[str, Any],
    backend: str,
    source: str,
) -> tuple[list[str], dict[str, str]]:
    """Each drawn input is a parameter of ``backend``, not also in ``[parameters]``, in its units.

    Returns the problems and each input's units (the backend's where the file states none).
    """
    here = f"{source}: [{TABLE}]"
    names = table.get("parameters") if isinstance(table, Mapping) else None
    if not isinstance(names, list):
        return [], {}
    problems = []
    units: dict[str, str] = {}
    for n in names:
        if not isinstance(n, str):
            continue
        if n in parameters:
            problems.append(
                f"{here}.parameters: {n!r} is also in [parameters]; an input is either drawn from the file "
                f"or given a distribution: remove [parameters.{n}] or drop it from the list"
            )
        if n not in declared:
            problems.append(
                f"{here}.parameters: backend {backend!r} has no parameter {n!r}{did_you_mean(n, declared)}; "
                f"parameters: {', '.join(sorted(declared))}"
            )
            continue
        want = str(declared[n].units)
        given = samples.units.get(n, "") if samples is not None else ""
        if not given and isinstance(table.get("units"), Mapping):
            given = str(table["units"].get(n, ""))
        if given and given != want:
            problems.append(
                f"{here}: {n} is drawn in {given!r} (file {table.get('file')!r}); backend {backend!r} takes "
                f"{n} in {want!r}: convert the draws"
            )
        units[n] = want
    return problems, units


def range_problems(
    samples: SampledInputs, declared: Mapping[str, Any], backend: str, source: str, only_rows: bool
) -> tuple[list[str], list[str]]:
    """``(errors, warnings)``: the mass each input's kernel density puts outside the backend's valid range.

    Draws inside the range are checked by :func:`samples_problems`' caller (a draw outside is an
    error: that row's run would fail). The density's tails reach past a bound the draws crowd:
    above :data:`uqmob.study.bounds.MAX_MASS_OUTSIDE` that is an error unless every method is
    Monte Carlo (``only_rows``: it runs the rows themselves), else a warning.
    """
    from uqmob.study.bounds import MAX_MASS_OUTSIDE, NEGLIGIBLE_MASS

    errors: list[str] = []
    warnings: list[str] = []
    here = f"{source}: [{TABLE}]"
    densities = {m.name: m.density for m in samples.marginals()}
    for name, row in zip(samples.names, samples.draws, strict=True):
        info = declared.get(name)
        if info is None:
            continue
        lower = -math.inf if info.lower is None else float(info.lower)
        upper = math.inf if info.upper is None else float(info.upper)
        outside = np.flatnonzero((row < lower) | (row > upper))
        if outside.size:
            errors.append(
                f"{here}: {name} is outside {backend}'s valid range [{lower:g}, {upper:g}] in {outside.size} "
                f"draws (draw {_rows_text(outside)}, counted from 1): those runs would fail"
            )
            continue
        density = densities[name]
        assert density is not None
        mass = float(density.cdf(np.array([lower]))[0]) if math.isfinite(lower) else 0.0
        mass += 1.0 - float(density.cdf(np.array([upper]))[0]) if math.isfinite(upper) else 0.0
        if mass <= NEGLIGIBLE_MASS:
            continue
        line = (
            f"{here}: the kernel density of {name}'s draws puts {100 * mass:.2g} % of its probability "
            f"outside {backend}'s valid range [{lower:g}, {upper:g}] (the draws crowd a bound): the designs "
            "other than Monte Carlo (which runs the rows themselves) may place runs there"
        )
        (errors if mass > MAX_MASS_OUTSIDE and not only_rows else warnings).append(
            line + (f" (at most {100 * MAX_MASS_OUTSIDE:g} % allowed)" if mass > MAX_MASS_OUTSIDE else "")
        )
    return errors, warnings


def copula_problems(samples: SampledInputs, source: str) -> list[str]:
    """Why the draws' normal scores make no Gaussian copula (one input a function of the others)."""
    block = samples.copula(samples.marginals())
    return [
        f"{source}: [{TABLE}].file = {samples.file!r}: the draws' normal scores: {p} (is one column a "
        "function of the others?)"
        for p in matrix_problems(block, samples.names)
    ]


#: How the draws are modelled, as summary.json states it.
MARGINALS = "gaussian-kde (Scott's bandwidth, variance-corrected: the draws' mean and variance)"
COPULA = "gaussian (the correlation of the draws' normal scores)"


def summary_entry(study: Any) -> dict[str, Any]:
    """summary.json's ``{"parameters_from_samples": {...}}`` for a study with drawn inputs, else ``{}``.

    ``file``, ``sha256``, ``draws``, ``parameters``, ``marginals`` and ``copula`` (how every design
    but Monte Carlo models the draws), ``monte_carlo`` (``"resamples rows"``) and the copula's
    ``correlation`` matrix as ``{name: {name: rho}}``.
    """
    samples = getattr(study, "samples", None)
    if samples is None:
        return {}
    matrix = samples.copula(samples.marginals())
    names = list(samples.names)
    return {
        TABLE: {
            "file": samples.file,
            "sha256": samples.sha256,
            "draws": samples.n_draws,
            "parameters": names,
            "monte_carlo": "resamples rows",
            "marginals": MARGINALS,
            "copula": COPULA,
            "correlation": {
                a: {b: float(matrix[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)
            },
        }
    }


def with_units(samples: SampledInputs, units: Mapping[str, str]) -> SampledInputs:
    """``samples`` with every input's units filled in (the backend's where the file states none)."""
    filled = {n: samples.units.get(n) or units.get(n, "") for n in samples.names}
    return SampledInputs(samples.file, samples.path, samples.names, filled, samples.draws, samples.sha256)


__all__ = [
    "MIN_DRAWS",
    "TABLE",
    "KernelDensityMap",
    "SampledInputs",
    "SampledMarginal",
    "SampledParameterSpace",
    "backend_problems",
    "copula_problems",
    "range_problems",
    "samples_problems",
]
