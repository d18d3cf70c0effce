"""Two defaults that buy speed: the batch split over numba's threads, and 6 quadrature nodes per side.

Neither may change the traverse: the split must give the serial result bit for bit, however the
samples are cut into chunks, and the 6-node forces must stay within what docs/rover.md states.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
import xarray as xr

from uqmob_numpy_rover import kernels, simulation
from uqmob_numpy_rover.backend import NumpyRover
from uqmob_terramechanics.protocol import WheelState
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL

SIDE = {"slope_deg": 10.0, "duration_s": 2.0, "output_interval_s": 0.5}


def _inputs(n: int, seed: int = 4) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    return xr.Dataset(
        {
            "cohesion": ("sample", rng.uniform(6000.0, 10000.0, n)),
            "friction_angle": ("sample", rng.uniform(30.0, 42.0, n)),
        }
    )


def _serial(n: int):  # type: ignore[no-untyped-def]
    return kernels.model_states, kernels.wheel_loads, kernels.implicit_euler_step


def _chunked(chunks: int, n: int):  # type: ignore[no-untyped-def]
    return (
        partial(kernels.model_states_parallel, chunks),
        partial(kernels.wheel_loads_parallel, chunks),
        partial(kernels.implicit_euler_step_parallel, chunks),
    )


def test_any_split_of_the_batch_gives_the_serial_traverse_bit_for_bit(monkeypatch) -> None:
    """37 samples cut into 1, 3 and 7 uneven chunks (more chunks than threads, too)."""
    inputs = _inputs(37)
    monkeypatch.setattr(simulation, "_step_kernels", _serial)
    serial = NumpyRover().simulate(inputs, SIDE)
    for chunks in (1, 3, 7):
        monkeypatch.setattr(simulation, "_step_kernels", partial(_chunked, chunks))
        split = NumpyRover().simulate(inputs, SIDE)
        for name in ("x", "y", "z", "roll", "yaw", "slip_ratio", "slip_angle", "fy", "torque"):
            np.testing.assert_array_equal(split[name].values, serial[name].values, err_msg=f"{chunks} {name}")


def test_the_exact_derivatives_on_threads_equal_those_in_one_thread() -> None:
    soil = get_soil("toyoura-sand")
    rng = np.random.default_rng(8)
    shape = (50, 4)
    h, s, beta = rng.uniform(1e-4, 0.02, shape), rng.uniform(-0.9, 0.9, shape), rng.uniform(-1.3, 1.3, shape)
    results = []
    for threshold in (10**9, 0):  # one thread, the pool
        model = load_terrain_model("ishigami-wheel", nodes=3, parallel_min_states=threshold)
        evaluate = model.force_derivatives(soil, PAPER_WHEEL, shape)
        forces, d = np.empty((*shape, 4)), np.empty((*shape, 4, 3))
        evaluate(h, s, beta, forces, d)
        results.append((forces, d))
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][1], results[1][1])


@pytest.mark.parametrize("soil_name", ["lunar-simulant", "toyoura-sand"])
def test_six_nodes_change_the_forces_by_less_than_4e_7(soil_name) -> None:
    h, s, b = np.meshgrid(
        np.linspace(3e-4, 0.012, 12), np.linspace(-0.5, 1.0, 13), np.deg2rad(np.linspace(-30, 12, 8))
    )
    state = WheelState(h.ravel(), s.ravel(), b.ravel())
    soil = get_soil(soil_name)
    eight = load_terrain_model("ishigami-wheel", nodes=8).forces(state, soil, PAPER_WHEEL).as_array()
    six = load_terrain_model("ishigami-wheel", nodes=6).forces(state, soil, PAPER_WHEEL).as_array()
    relative = np.abs(six - eight) / np.abs(eight).max(axis=-1, keepdims=True)
    assert relative.max() < 4e-7
    assert relative.max() > 1e-10  # six nodes are a different rule, not the same one twice


@pytest.mark.slow
@pytest.mark.parametrize(
    ("soil_name", "cohesion", "friction"), [("lunar-simulant", 8000.0, 37.2), ("toyoura-sand", 80.0, 38.0)]
)
def test_six_nodes_move_a_60_s_traverse_by_less_than_a_micrometre(soil_name, cohesion, friction) -> None:
    inputs = xr.Dataset(
        {
            "cohesion": ("sample", [cohesion, 0.8 * cohesion]),
            "friction_angle": ("sample", [friction, friction - 4.0]),
        }
    )
    scenario = {"soil": soil_name, "slope_deg": 10.0, "duration_s": 60.0, "output_interval_s": 60.0}
    default = NumpyRover().simulate(inputs, scenario).isel(time=-1)
    eight = NumpyRover(terrain_options={"nodes": 8}).simulate(inputs, scenario).isel(time=-1)
    moved = np.hypot(default["x"] - eight["x"], default["y"] - eight["y"])
    assert float(moved.max()) < 1e-6  # m; the step-size error is about 1 mm
