"""Where the wheels stand: the ground's tangent plane and the soil under every wheel, at every step.

On the planar slope every wheel sees one normal and the plane through the origin. On any other
:class:`~uqmob_terrain.protocol.Terrain` (a heightmap) :class:`GroundModel` evaluates, once per
step and vectorised over samples x wheels, the ground under each wheel: its unit normal ``n_k``
and the offset ``d_k = n_k . g_k`` of its tangent plane (``g_k`` the ground point under the wheel),
so that the wheel centre ``c_k`` is ``c_k . n_k - d_k`` above the ground and sinks along ``n_k``.
The kernels hold that plane during the step: in one step a wheel moves ``dt v`` (0.3 mm at 2 cm/s
and 20 ms), so the normal turns by ``dt v kappa`` (3e-4 rad on ground curved at 1 m radius, 1e-5
rad on the shipped crater's wall) and the plane's height error is ``(dt v)^2 kappa / 2`` (under
0.1 um): far below the step's own error in the sinkage (the linearised normal force follows the
sinkage within the step through the stiffness matrix).

The point under the wheel is its lowest rim point, ``c_k - r n_k`` with the normal of the previous
step (the foot of the perpendicular from the centre, to first order), so the tangent plane is the
one the wheel touches; on a slope that point is ``r sin(slope)`` (1 cm at 10 deg) downhill of the
centre. It is also where the wheel's soil is read (:class:`WheelSoils`) and where ``inside`` is
checked (a wheel whose contact leaves the map stops the run with status ``off map``).

:class:`WheelSoils` gives each wheel the soil at its contact point: a soil class map, random soil
fields (KL expansions, :class:`uqmob.fields.RandomField`), or both. :class:`PerWheelDerivatives`
keeps the terrain model's exact Jacobians (``ishigami-wheel``) when every wheel has a soil of its own.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uqmob_terrain.plane import PlaneTerrain
from uqmob_terrain.protocol import Terrain
from uqmob_terrain.soil_map import SoilClassMap
from uqmob_terramechanics.protocol import TerrainModel, exact_force_derivatives
from uqmob_terramechanics.soil import NUMERIC_FIELDS, Soil
from uqmob_terramechanics.wheel import Wheel

Array = npt.NDArray[np.float64]
Mask = npt.NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class Ground:
    """The ground under every wheel at one step.

    Attributes
    ----------
    normals : (n, 4, 3)
        Unit normal under each wheel.
    offsets : (n, 4)
        ``d_k = n_k . g_k``: the tangent plane is ``{p : n_k . p = d_k}``.
    contact_x, contact_y : (n, 4)
        The contact points [m], where the soil is read.
    inside : (n, 4)
        Whether each contact point lies on the map.
    tilt_normal : (n, 3)
        The normalised mean of the four normals: the up direction a rover is judged tipped against.
    """

    normals: Array
    offsets: Array
    contact_x: Array
    contact_y: Array
    inside: Mask
    tilt_normal: Array


class GroundModel:
    """The terrain seen by ``n`` rovers with wheel centres at ``offsets_body`` (n, 4, 3) from their
    centres of mass (body frame) and wheels of ``radius`` [m].

    Examples
    --------
    >>> from uqmob_terrain import HeightmapTerrain
    >>> xs = ys = np.linspace(-5.0, 5.0, 21)
    >>> bump = HeightmapTerrain(xs, ys, 0.1 * np.cos(xs[:, None] / 2.0) + 0.0 * ys[None, :])
    >>> offsets = np.array([[[0.2, 0.15, -0.1], [0.2, -0.15, -0.1], [-0.2, 0.15, -0.1], [-0.2, -0.15, -0.1]]])
    >>> model = GroundModel(bump, offsets, 0.05)
    >>> g = model.evaluate(np.array([[0.0, 0.0, 0.25]]), np.eye(3)[None])
    >>> g.normals.shape, bool(g.inside.all()), (g.tilt_normal.round(6) + 0.0).tolist()  # no -0.0
    ((1, 4, 3), True, [[0.0, 0.0, 1.0]])
    """

    def __init__(self, terrain: Terrain, offsets_body: Array, radius: float) -> None:
        self.terrain = terrain
        self.offsets_body = np.asarray(offsets_body, dtype=np.float64)
        self.radius = float(radius)
        self.n = self.offsets_body.shape[0]
        #: On a plane through the origin the ground is the same at every step (no evaluation).
        self.planar = isinstance(terrain, PlaneTerrain)

    def centres(self, position: Array, rotation: Array) -> Array:
        """The wheel centres (n, 4, 3) in the world frame."""
        return np.asarray(position[:, None, :] + np.einsum("nij,nkj->nki", rotation, self.offsets_body))

    def evaluate(self, position: Array, rotation: Array, previous_normals: Array | None = None) -> Ground:
        """The ground under the wheels of rovers at ``position`` (n, 3) with attitude ``rotation``.

        ``previous_normals`` (n, 4, 3) locate the contact points ``c - r n`` (default: straight down).
        """
        centres = self.centres(position, rotation)
        if previous_normals is None:
            foot = centres.copy()
            foot[..., 2] -= self.radius
        else:
            foot = centres - self.radius * previous_normals
        fx, fy = foot[..., 0], foot[..., 1]
        if self.planar:
            assert isinstance(self.terrain, PlaneTerrain)
            normals = np.broadcast_to(self.terrain.unit_normal, (*fx.shape, 3)).copy()
            offsets = np.zeros(fx.shape)
        else:
            height_and_normal = getattr(self.terrain, "height_and_normal", None)
            if height_and_normal is not None:
                h, normals = height_and_normal(fx, fy)
            else:
                h, normals = self.terrain.height(fx, fy), self.terrain.normal(fx, fy)
            offsets = normals[..., 0] * fx + normals[..., 1] * fy + normals[..., 2] * h
        tilt = normals.sum(axis=1)
        tilt /= np.linalg.norm(tilt, axis=-1, keepdims=True)
        inside = np.asarray(self.terrain.inside(fx, fy), dtype=bool)
        return Ground(
            np.ascontiguousarray(normals), np.ascontiguousarray(offsets), fx, fy, inside,
            np.ascontiguousarray(tilt),
        )  # fmt: skip


class WheelSoils:
    """Each wheel's soil at its contact point, for ``n`` samples.

    Parameters
    ----------
    base : Soil
        The scenario's soil with the samples' values, fields of shape (n, 1) or scalars.
    n : int
        Number of samples.
    soil_map : SoilClassMap, optional
        Soil classes over the map. A class whose soil is the scenario's ``soil`` (``base_name``)
        takes the samples' uncertain values; the other classes keep their table's numbers.
    fields : mapping, optional
        ``{soil field name: (RandomField, xi (n, m))}``: the field's value at each wheel's contact
        point replaces that soil field (over any class).
    base_name : Soil, optional
        The scenario's soil before the samples' values (which classes count as it).
    grid : (x, y), optional
        The grid the fields' KL expansions were built on. A separable expansion (the
        squared-exponential and exponential kernels) is then realised on it once per batch and
        read bilinearly at every step, which is the expansion's own form between nodes (products of
        linear interpolations; equal to ``RandomField.values_per_sample`` to round-off, a lognormal
        field interpolated in its logarithm): 0.19 ms instead of 1.0 ms per step for 20 modes at
        500 x 4 wheels, for 8 bytes per sample and grid node (kept under :data:`MAX_GRID_VALUES`).

    Examples
    --------
    >>> from uqmob_terramechanics.soil import get_soil
    >>> x = y = np.linspace(0.0, 3.0, 4)
    >>> soil_map = SoilClassMap(x, y, np.where(x[:, None] >= 2.0, 2, 1) + 0 * y[None, :],
    ...                         {1: "lunar-simulant", 2: "toyoura-sand"})
    >>> base = get_soil("lunar-simulant").replace(cohesion=np.array([[7000.0], [9000.0]]))
    >>> soils = WheelSoils(base, 2, soil_map, base_name=get_soil("lunar-simulant"))
    >>> soils.at(np.array([[0.0, 0.0, 3.0, 3.0]] * 2), np.zeros((2, 4))).cohesion.tolist()
    [[7000.0, 7000.0, 80.0, 80.0], [9000.0, 9000.0, 80.0, 80.0]]
    """

    def __init__(
        self,
        base: Soil,
        n: int,
        soil_map: SoilClassMap | None = None,
        fields: Mapping[str, tuple[Any, Array]] | None = None,
        base_name: Soil | None = None,
        grid: tuple[Array, Array] | None = None,
    ) -> None:
        self.base = base
        self.n = n
        self.soil_map = soil_map
        self.fields = dict(fields or {})
        self.varies = soil_map is not None or bool(self.fields)
        #: Whether the last :meth:`at` gave other soils than the call before it.
        self.changed = True
        self._last_rows: npt.NDArray[np.intp] | None = None
        self._class_values: dict[str, Array] | None = None  # the classes' soils at _last_rows
        self._last: Soil | None = None
        self._table: dict[str, Array] = {}
        self._realised: dict[str, tuple[Array, Array, Array, bool]] = {}
        if grid is not None:
            gx, gy = (np.asarray(a, dtype=np.float64) for a in grid)
            for name, (field, xi) in self.fields.items():
                if field.expansion.method == "separable" and n * gx.size * gy.size <= MAX_GRID_VALUES:
                    log = field.spec.distribution == "lognormal"
                    values = field.grid_values(xi)  # (n, nx, ny)
                    self._realised[name] = (gx, gy, np.log(values) if log else values, log)
        if soil_map is not None:
            # Per sample and class, each soil field (n, C): the one lookup soil_at makes per step.
            codes = soil_map.codes
            for name in NUMERIC_FIELDS:
                columns = []
                for code in codes:
                    soil = soil_map.table[int(code)]
                    if base_name is not None and _same_soil(soil, base_name):
                        value = np.asarray(getattr(base, name), dtype=np.float64)
                    else:
                        value = np.asarray(getattr(soil, name), dtype=np.float64)
                    columns.append(np.broadcast_to(value.reshape(-1), (n,)))
                self._table[name] = np.stack(columns, axis=1)
            self._pressure_sinkage = soil_map.pressure_sinkage
        else:
            self._pressure_sinkage = base.pressure_sinkage

    def at(self, x: Array, y: Array) -> Soil:
        """One ``Soil`` with fields (n, 4): each wheel's soil at its contact point ``(x, y)`` (n, 4)."""
        changes: dict[str, Any] = {}
        if self.soil_map is not None:
            rows = self.soil_map.rows_at(x, y)
            # A wheel stays in one cell for many steps: the same classes are the same soils.
            last_rows = self._last_rows
            same_cells = last_rows is not None and np.array_equal(rows, last_rows)
            if not self.fields and self._last is not None and same_cells:
                self.changed = False
                return self._last
            if not same_cells or self._class_values is None:  # with fields: only the fields change
                self._last_rows = rows
                self._class_values = {
                    name: np.take_along_axis(table, rows, axis=1) for name, table in self._table.items()
                }
            changes.update(self._class_values)
        else:
            for name in NUMERIC_FIELDS:
                changes[name] = np.broadcast_to(
                    np.asarray(getattr(self.base, name), dtype=np.float64), x.shape
                ).copy()
        for name, (field, xi) in self.fields.items():
            realised = self._realised.get(name)
            changes[name] = (
                field.values_per_sample(xi, x, y) if realised is None else _bilinear(*realised, x, y)
            )
        self.changed = True
        self._last = self.base.replace(**changes, pressure_sinkage=self._pressure_sinkage)
        return self._last


#: The most grid values (samples x nodes) :class:`WheelSoils` realises per field (160 MB).
MAX_GRID_VALUES = 20_000_000


def _bilinear(gx: Array, gy: Array, values: Array, log: bool, x: Array, y: Array) -> Array:
    """Each sample's grid ``values`` (n, nx, ny) at its own points ``x``, ``y`` (n, k), clamped."""
    u = (np.clip(x, gx[0], gx[-1]) - gx[0]) / (gx[1] - gx[0])
    v = (np.clip(y, gy[0], gy[-1]) - gy[0]) / (gy[1] - gy[0])
    i = np.clip(np.floor(u).astype(np.intp), 0, gx.size - 2)
    j = np.clip(np.floor(v).astype(np.intp), 0, gy.size - 2)
    fu, fv = u - i, v - j
    s = np.arange(values.shape[0])[:, None]
    out = (1.0 - fv) * ((1.0 - fu) * values[s, i, j] + fu * values[s, i + 1, j]) + fv * (
        (1.0 - fu) * values[s, i, j + 1] + fu * values[s, i + 1, j + 1]
    )
    return np.exp(out) if log else out


def _same_soil(a: Soil, b: Soil) -> bool:
    return all(
        np.array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f))) for f in NUMERIC_FIELDS
    ) and (a.pressure_sinkage == b.pressure_sinkage)


class PerWheelDerivatives:
    """Exact forces and derivatives of the ``ishigami-wheel`` model for a soil per wheel, set per step.

    The model's own evaluator (:func:`~uqmob_terramechanics.protocol.exact_force_derivatives`) is
    set up once for one soil per sample; on a soil map or a random field every wheel's soil changes
    as it drives. This evaluator calls the same compiled kernel with the soil columns of every
    wheel, refreshed by :meth:`set_soil` (a copy of 5 x 4n numbers per step). :meth:`build`
    returns None for any other model (the rover then takes finite differences, correct for any
    model) or when the model's own check refuses the kernel for these soils.
    """

    def __init__(self, model: Any, wheel: Wheel, n: int) -> None:
        from uqmob_terramechanics._kernel import graded_gauss_legendre
        from uqmob_terramechanics.ishigami_derivatives import SOIL_ROWS

        self.n = n
        self._rows = SOIL_ROWS
        self._columns = np.empty((len(SOIL_ROWS), 4 * n))
        self._sample_of = np.arange(4 * n, dtype=np.int64)
        self._model = model
        self._params: Array | None = None
        self._wheel = wheel
        self._nodes, self._weights = (np.ascontiguousarray(a) for a in graded_gauss_legendre(model.nodes))

    @classmethod
    def build(cls, model: TerrainModel, soils: Soil, wheel: Wheel, n: int) -> PerWheelDerivatives | None:
        """The evaluator, if ``model`` is ``ishigami-wheel`` and its check passes on ``soils``
        (a ``Soil`` with one row per soil that may occur, fields (k, 1))."""
        from uqmob_terramechanics.ishigami_model import IshigamiWheelModel

        if not isinstance(model, IshigamiWheelModel):
            return None
        k = int(np.asarray(soils.cohesion).reshape(-1).size)
        if exact_force_derivatives(model, soils, wheel, (k, 1)) is None:
            return None
        return cls(model, wheel, n)

    def set_soil(self, soil: Soil) -> None:
        """Take each wheel's soil (fields (n, 4)) for the next calls."""
        for row, name in enumerate(self._rows):
            self._columns[row] = np.broadcast_to(
                np.asarray(getattr(soil, name), dtype=np.float64), (self.n, 4)
            ).reshape(-1)
        self._params = self._model._params(self._wheel, soil)

    def __call__(self, h: Array, s: Array, beta: Array, out: Array, d_out: Array) -> None:
        """Forces (n, 4, 4) and derivatives (n, 4, 4, 3) at the states (n, 4) (the protocol's evaluator)."""
        from uqmob_terramechanics.ishigami_derivatives import (
            forces_and_derivatives,
            forces_and_derivatives_parallel,
        )

        assert self._params is not None, "set_soil first"
        parallel = h.size >= self._model.parallel_min_states
        (forces_and_derivatives_parallel if parallel else forces_and_derivatives)(
            np.ascontiguousarray(h).reshape(-1),
            np.ascontiguousarray(s).reshape(-1),
            np.ascontiguousarray(beta).reshape(-1),
            self._columns,
            self._sample_of,
            self._params,
            self._nodes,
            self._weights,
            out.reshape(-1, 4),
            d_out.reshape(-1, 4, 3),
        )
