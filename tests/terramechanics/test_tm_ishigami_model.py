"""The paper's wheel model: engines agree, physics holds, limits are finite, the plug-in point works."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from uqmob.errors import UserInputError
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import TerrainModel, WheelForces, WheelState
from uqmob_terramechanics.soil import get_soil
from uqmob_terramechanics.wheel import PAPER_WHEEL

SOILS = ["lunar-simulant", "toyoura-sand"]
OUTPUTS = ("fx", "fy", "fz", "torque")


def grid_state() -> WheelState:
    h = np.array([0.0, 2e-4, 1e-3, 4e-3, 1.2e-2, 0.03])[:, None, None]
    s = np.array([-1.0, -0.4, 0.0, 0.2, 0.5, 0.9, 1.0])[None, :, None]
    beta = np.deg2rad([-90.0, -30.0, -5.0, 0.0, 12.0, 45.0])[None, None, :]
    return WheelState(h, s, beta)


def assert_forces_close(a: WheelForces, b: WheelForces, rtol: float) -> None:
    for name in OUTPUTS:
        x, y = getattr(a, name), getattr(b, name)
        scale = np.maximum(np.abs(x), np.abs(a.fz) * 1e-3 + 1e-300)  # fx, fy may cross zero
        assert np.all(np.abs(x - y) <= rtol * scale), (name, np.max(np.abs(x - y) / scale))


@pytest.mark.parametrize("soil_name", SOILS)
@pytest.mark.parametrize(
    "options",
    [
        {},
        {"k_slip_dependent": True},
        {"bulldozing_ramp": 0.1, "nodes": 5},
        {"bulldozing": False, "sinkage_ratio": 0.0},
    ],
)
def test_numba_kernel_matches_numpy_reference(soil_name, options):
    soil = get_soil(soil_name)
    fast = IshigamiWheelModel(engine="numba", **options).forces(grid_state(), soil, PAPER_WHEEL)
    slow = IshigamiWheelModel(engine="numpy", **options).forces(grid_state(), soil, PAPER_WHEEL)
    assert fast.shape == slow.shape == (6, 7, 6)
    assert_forces_close(slow, fast, rtol=1e-12)


def test_engines_agree_on_array_soils_and_bekker_form():
    rng = np.random.default_rng(1)
    soil = get_soil("lunar-simulant").replace(
        cohesion=rng.normal(8000.0, 1000.0, (50, 1)), friction_angle=rng.normal(37.2, 4.65, (50, 1))
    )
    state = WheelState(
        rng.uniform(0, 0.01, (50, 4)), rng.uniform(-1, 1, (50, 4)), rng.uniform(-1, 1, (50, 4))
    )
    for s in (soil, soil.replace(pressure_sinkage="bekker", k_c=1e4, k_phi=5e6)):
        fast = IshigamiWheelModel().forces(state, s, PAPER_WHEEL)
        slow = IshigamiWheelModel(engine="numpy").forces(state, s, PAPER_WHEEL)
        assert_forces_close(slow, fast, rtol=1e-12)


def test_serial_and_parallel_kernels_give_identical_results():
    rng = np.random.default_rng(3)
    state = WheelState(rng.uniform(0, 0.02, 3000), rng.uniform(-1, 1, 3000), rng.uniform(-1.6, 1.6, 3000))
    soil = get_soil("toyoura-sand")
    serial = IshigamiWheelModel(parallel_min_states=10**9).forces(state, soil, PAPER_WHEEL)
    parallel = IshigamiWheelModel(parallel_min_states=0).forces(state, soil, PAPER_WHEEL)
    np.testing.assert_array_equal(serial.as_array(), parallel.as_array())


def test_batch_equals_one_by_one():
    rng = np.random.default_rng(2)
    cohesion = rng.normal(8000.0, 1000.0, (3, 1))
    soil = get_soil("lunar-simulant").replace(cohesion=cohesion)
    state = WheelState(
        rng.uniform(0, 0.01, (3, 4)), rng.uniform(0, 0.9, (3, 4)), rng.uniform(-0.5, 0.5, (3, 4))
    )
    batch = IshigamiWheelModel().forces(state, soil, PAPER_WHEEL)
    for i in range(3):
        for j in range(4):
            one = IshigamiWheelModel().forces(
                WheelState(state.sinkage[i, j], state.slip_ratio[i, j], state.slip_angle[i, j]),
                soil.replace(cohesion=float(cohesion[i, 0])),
                PAPER_WHEEL,
            )
            for name in OUTPUTS:
                assert getattr(one, name) == pytest.approx(getattr(batch, name)[i, j], rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("engine", ["numba", "numpy"])
def test_no_contact_gives_exactly_zero(engine):
    state = WheelState(np.array([0.0, -0.01]), 0.5, 0.3)
    forces = IshigamiWheelModel(engine=engine).forces(state, get_soil("lunar-simulant"), PAPER_WHEEL)
    for name in OUTPUTS:
        np.testing.assert_array_equal(getattr(forces, name), 0.0)


@pytest.mark.parametrize("engine", ["numba", "numpy"])
@pytest.mark.parametrize("soil_name", SOILS)
def test_every_limit_is_finite(engine, soil_name):
    forces = IshigamiWheelModel(engine=engine).forces(grid_state(), get_soil(soil_name), PAPER_WHEEL)
    assert np.all(np.isfinite(forces.as_array()))
    buried = WheelState(np.array([0.055, 0.11, 0.5]), 1.0, np.pi / 2)
    assert np.all(
        np.isfinite(
            IshigamiWheelModel(engine=engine).forces(buried, get_soil(soil_name), PAPER_WHEEL).as_array()
        )
    )


@pytest.mark.parametrize("soil_name", SOILS)
def test_drawbar_pull_rises_with_slip_and_is_a_resistance_at_zero_slip(soil_name):
    slip = np.linspace(0.0, 0.9, 46)
    for h in (5e-4, 2e-3, 8e-3):
        fx = IshigamiWheelModel().forces(WheelState(h, slip, 0.0), get_soil(soil_name), PAPER_WHEEL).fx
        assert fx[0] < 0.0
        assert np.all(np.diff(fx) > 0.0)


@pytest.mark.parametrize("soil_name", SOILS)
def test_side_force_is_odd_in_slip_angle_and_resists_lateral_slip(soil_name):
    beta = np.deg2rad(np.linspace(0.5, 30.0, 20))
    state = WheelState(3e-3, np.array([0.0, 0.3, 0.8])[:, None], beta)
    mirrored = WheelState(3e-3, np.array([0.0, 0.3, 0.8])[:, None], -beta)
    model = IshigamiWheelModel()
    f, g = (
        model.forces(state, get_soil(soil_name), PAPER_WHEEL),
        model.forces(mirrored, get_soil(soil_name), PAPER_WHEEL),
    )
    np.testing.assert_allclose(g.fy, -f.fy, rtol=1e-14)
    np.testing.assert_allclose(g.fx, f.fx, rtol=1e-14)
    assert np.all(f.fy < 0.0) and np.all(g.fy > 0.0)
    at_zero = model.forces(WheelState(3e-3, 0.3, 0.0), get_soil(soil_name), PAPER_WHEEL)
    assert at_zero.fy == 0.0


@pytest.mark.parametrize("soil_name", SOILS)
def test_normal_force_grows_with_sinkage(soil_name):
    h = np.linspace(1e-5, 0.04, 80)
    for s in (0.0, 0.5, 0.9):
        fz = IshigamiWheelModel().forces(WheelState(h, s, -0.2), get_soil(soil_name), PAPER_WHEEL).fz
        assert np.all(fz > 0.0) and np.all(np.diff(fz) > 0.0)


def test_zero_cohesion_and_friction_give_no_shear():
    soil = get_soil("lunar-simulant").replace(cohesion=0.0, friction_angle=0.0)
    state = WheelState(
        np.array([1e-3, 5e-3])[:, None], np.array([0.0, 0.5, 1.0]), np.array([[[-0.3]], [[0.3]]])
    )
    for engine in ("numba", "numpy"):
        f = IshigamiWheelModel(engine=engine, bulldozing=False).forces(state, soil, PAPER_WHEEL)
        np.testing.assert_array_equal(f.torque, 0.0)
        np.testing.assert_array_equal(f.fy, 0.0)
        assert np.all(f.fx < 0.0) and np.all(f.fz > 0.0)  # compaction resistance and support remain


def test_slip_dependent_moduli_change_the_forces():
    state = WheelState(3e-3, 0.3, -0.3)
    soil = get_soil("toyoura-sand")
    constant = IshigamiWheelModel().forces(state, soil, PAPER_WHEEL)
    fitted = IshigamiWheelModel(k_slip_dependent=True).forces(state, soil, PAPER_WHEEL)
    # JFR's fit gives smaller moduli than Table II here, so more shear is mobilised.
    assert fitted.fx > constant.fx and fitted.fy > constant.fy


def test_model_is_a_picklable_terrain_model():
    model = IshigamiWheelModel(nodes=6, bulldozing_ramp=0.05)
    assert isinstance(model, TerrainModel)
    copy = pickle.loads(pickle.dumps(model))
    state = WheelState(2e-3, 0.4, -0.2)
    a, b = (
        model.forces(state, get_soil("lunar-simulant"), PAPER_WHEEL),
        copy.forces(state, get_soil("lunar-simulant"), PAPER_WHEEL),
    )
    np.testing.assert_array_equal(a.as_array(), b.as_array())
    assert "nodes=6" in repr(copy)


@pytest.mark.parametrize(
    ("options", "fragment"),
    [
        ({"nodes": 0}, "nodes"),
        ({"engine": "numbaa"}, "did you mean 'numba'"),
        ({"gravity": -1.0}, "gravity"),
        ({"parallel_min_states": -1}, "parallel_min_states"),
    ],
)
def test_bad_options_are_user_errors(options, fragment):
    with pytest.raises(UserInputError, match=fragment):
        IshigamiWheelModel(**options)


def test_state_fields_of_different_shapes_broadcast_on_a_uniform_soil():
    """The one-soil fast path packs the state alone: mixed shapes must still broadcast."""
    sinkage = np.linspace(1e-3, 8e-3, 12).reshape(3, 4)
    mixed = WheelState(sinkage, 0.3, np.array([-0.2, 0.0, 0.1, 0.4]))
    full = WheelState(sinkage, np.full((3, 4), 0.3), np.broadcast_to([-0.2, 0.0, 0.1, 0.4], (3, 4)))
    soil = get_soil("toyoura-sand")
    got = IshigamiWheelModel().forces(mixed, soil, PAPER_WHEEL)
    np.testing.assert_array_equal(
        got.as_array(), IshigamiWheelModel().forces(full, soil, PAPER_WHEEL).as_array()
    )
    reference = IshigamiWheelModel(engine="numpy").forces(mixed, soil, PAPER_WHEEL)
    assert_forces_close(reference, got, rtol=1e-12)


def test_shapes_that_do_not_broadcast_are_a_user_error():
    soil = get_soil("lunar-simulant").replace(cohesion=np.ones(3))
    with pytest.raises(UserInputError, match="broadcast"):
        IshigamiWheelModel().forces(WheelState(np.ones(4) * 1e-3, 0.0, 0.0), soil, PAPER_WHEEL)
