"""Exact derivatives of the ishigami-wheel model: the model's values, the slopes of its finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelForces, WheelState, exact_force_derivatives
from uqmob_terramechanics.registry import load_terrain_model
from uqmob_terramechanics.soil import Soil, get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL

N = 40


def _soils(name: str, rng: np.random.Generator) -> Soil:
    """A batch of N soils around a preset, per-sample fields of shape (N, 1)."""
    soil = get_soil(name)
    return soil.replace(
        cohesion=rng.uniform(0.5, 1.5, (N, 1)) * max(float(soil.cohesion), 200.0),
        friction_angle=rng.uniform(25.0, 45.0, (N, 1)),
    )


CASES = [
    ("lunar-simulant", {"nodes": 3, "bulldozing_ramp": np.deg2rad(1.0)}),  # the rover's Jacobian model
    ("toyoura-sand", {"nodes": 8}),  # the full model, bulldozing with sign(beta)
    ("lunar-simulant", {"nodes": 4, "k_slip_dependent": True, "bulldozing_ramp": 0.5}),
    ("toyoura-sand", {"nodes": 3, "bulldozing": False, "sinkage_ratio": 0.0}),
]


@pytest.mark.parametrize(("soil_name", "options"), CASES)
@pytest.mark.parametrize(("exponent", "form"), [(None, "reece"), (0.6, "reece"), (1.4, "bekker")])
def test_values_are_the_models_and_derivatives_its_central_differences(
    soil_name, options, exponent, form
) -> None:
    rng = np.random.default_rng(5)
    soil = _soils(soil_name, rng)
    if exponent is not None:  # exercise depth**n (the presets have n = 1)
        soil = soil.replace(sinkage_exponent=exponent)
    if form == "bekker":  # k = k_c / b + k_phi [N/m^(n+2)]
        soil = soil.replace(pressure_sinkage="bekker", k_c=2e3, k_phi=8e5)
    model = load_terrain_model("ishigami-wheel", **options)
    derivatives = exact_force_derivatives(model, soil, PAPER_WHEEL, (N, 4))
    assert derivatives is not None
    h = rng.uniform(1e-4, 0.02, (N, 4))
    s = rng.uniform(-0.9, 0.9, (N, 4))
    beta = rng.uniform(-1.3, 1.3, (N, 4))
    forces, d = np.empty((N, 4, 4)), np.empty((N, 4, 4, 3))
    derivatives(h, s, beta, forces, d)

    def model_forces(h: np.ndarray, s: np.ndarray, beta: np.ndarray) -> np.ndarray:
        return model.forces(WheelState(h, s, beta), soil, PAPER_WHEEL).as_array()

    expected = model_forces(h, s, beta)
    np.testing.assert_allclose(forces, expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())
    for axis, (dh, ds, db) in enumerate([(1e-8, 0.0, 0.0), (0.0, 1e-6, 0.0), (0.0, 0.0, 1e-6)]):
        step = dh + ds + db
        central = (model_forces(h + dh, s + ds, beta + db) - model_forces(h - dh, s - ds, beta - db)) / (
            2.0 * step
        )
        scale = np.abs(central).max(axis=(0, 1)) + 1e-300  # per output
        assert (np.abs(d[..., axis] - central) <= 1e-7 * scale).all(), axis


def test_no_contact_has_no_force_and_no_slope() -> None:
    model = load_terrain_model("ishigami-wheel")
    derivatives = exact_force_derivatives(model, get_soil("lunar-simulant"), PAPER_WHEEL, (1, 4))
    assert derivatives is not None
    forces, d = np.full((1, 4, 4), np.nan), np.full((1, 4, 4, 3), np.nan)
    derivatives(np.array([[0.0, -1e-3, 0.0, -1.0]]), np.full((1, 4), 0.3), np.full((1, 4), -0.2), forces, d)
    assert (forces == 0.0).all() and (d == 0.0).all()


class _StiffenedModel(IshigamiWheelModel):
    """An Ishigami model with a different normal force: not the model the derivatives describe."""

    def forces(self, state: WheelState, soil: Soil, wheel) -> WheelForces:  # type: ignore[no-untyped-def]
        f = super().forces(state, soil, wheel)
        return WheelForces(f.fx, f.fy, 1.001 * f.fz, f.torque)


class _SideForceModel(IshigamiWheelModel):
    """An Ishigami model whose side force alone differs (zero on straight, unslipped states)."""

    def forces(self, state: WheelState, soil: Soil, wheel) -> WheelForces:  # type: ignore[no-untyped-def]
        f = super().forces(state, soil, wheel)
        return WheelForces(f.fx, 2.0 * f.fy, f.fz, f.torque)


def test_only_a_model_whose_values_they_reproduce_gets_analytic_derivatives() -> None:
    soil = get_soil("lunar-simulant")
    assert exact_force_derivatives(load_terrain_model("bekker-wong"), soil, PAPER_WHEEL, (2, 4)) is None
    assert exact_force_derivatives(_StiffenedModel(), soil, PAPER_WHEEL, (2, 4)) is None
    assert exact_force_derivatives(IshigamiWheelModel(engine="numpy"), soil, PAPER_WHEEL, (2, 4)) is not None
    # Any number of wheels per sample, not only the rover's four; the check does not depend on it.
    assert exact_force_derivatives(IshigamiWheelModel(), soil, PAPER_WHEEL, (3, 6)) is not None
    for shape in ((3, 1), (3, 2), (1, 4)):
        assert exact_force_derivatives(_SideForceModel(), soil, PAPER_WHEEL, shape) is None, shape
