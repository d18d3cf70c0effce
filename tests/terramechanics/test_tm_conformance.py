"""Every registered terrain model passes the conformance checks; a wrong model fails them."""

from __future__ import annotations

import numpy as np
import pytest

from uqmob.errors import ConformanceError
from uqmob_terramechanics.ishigami_model import IshigamiWheelModel
from uqmob_terramechanics.protocol import WheelForces
from uqmob_terramechanics.registry import list_terrain_models, load_terrain_model
from uqmob_terramechanics.soil import SOIL_PRESETS
from uqmob_terramechanics.testing import CHECKS, check_terrain_model


@pytest.mark.parametrize("name", sorted(list_terrain_models()))
@pytest.mark.parametrize("soil", ["lunar-simulant", "toyoura-sand"])
def test_registered_models_conform(name, soil):
    report = check_terrain_model(load_terrain_model(name), soil)
    assert report.soils == (soil,) and report.checks == len(CHECKS)


def test_every_preset_soil_is_checked_by_default_and_every_failure_is_listed():
    report = check_terrain_model(load_terrain_model("bekker-wong"))
    assert report.soils == tuple(SOIL_PRESETS) and len(report.soils) >= 2
    assert str(
        report
    ) == f"BekkerWongWheelModel: all {len(CHECKS)} conformance checks passed on " + ", ".join(SOIL_PRESETS)
    with pytest.raises(ConformanceError) as caught:
        check_terrain_model(LeaksForceWithoutContact())
    lines = str(caught.value).splitlines()
    # one line per soil, each naming the model, the check and the soil
    assert lines == [
        f"LeaksForceWithoutContact: check_no_contact_no_force on {soil}: non-zero force at zero or "
        "negative sinkage"
        for soil in SOIL_PRESETS
    ]


@pytest.mark.parametrize(
    "options", [{"engine": "numpy"}, {"k_slip_dependent": True, "bulldozing_ramp": 0.05}]
)
def test_model_variants_conform(options):
    check_terrain_model(IshigamiWheelModel(**options), "toyoura-sand")


class PushesWithTheSlip(IshigamiWheelModel):
    """A model with the side-force sign flipped: the checks must catch it."""

    def forces(self, state, soil, wheel):
        f = super().forces(state, soil, wheel)
        return WheelForces(f.fx, -f.fy, f.fz, f.torque)


class LeaksForceWithoutContact(IshigamiWheelModel):
    """A model that reports support when the wheel is in the air."""

    def forces(self, state, soil, wheel):
        f = super().forces(state, soil, wheel)
        return WheelForces(f.fx, f.fy, f.fz + 1e-9, f.torque)


class WrongSlopeInSinkage(IshigamiWheelModel):
    """A model whose exact derivatives claim a normal force twice as stiff as it is."""

    def force_derivatives(self, soil, wheel, shape):
        evaluate = super().force_derivatives(soil, wheel, shape)

        def doubled(h, s, beta, out, d_out):
            evaluate(h, s, beta, out, d_out)
            d_out[..., 2, 0] *= 2.0

        return doubled


class OtherForcesInItsDerivatives(IshigamiWheelModel):
    """A model whose derivative evaluator reports forces other than ``forces`` gives."""

    def force_derivatives(self, soil, wheel, shape):
        evaluate = super().force_derivatives(soil, wheel, shape)

        def shifted(h, s, beta, out, d_out):
            evaluate(h, s, beta, out, d_out)
            out[..., 0] += 0.01

        return shifted


@pytest.mark.parametrize(
    ("model", "check"),
    [
        (PushesWithTheSlip(), "check_side_force_resists_slip"),
        (LeaksForceWithoutContact(), "check_no_contact_no_force"),
        (WrongSlopeInSinkage(), "check_exact_derivatives on lunar-simulant: .* slope of fz in sinkage"),
        (
            OtherForcesInItsDerivatives(),
            "check_exact_derivatives on lunar-simulant: force_derivatives' fx = .* differs",
        ),
    ],
)
def test_wrong_models_fail_the_named_check(model, check):
    with pytest.raises(ConformanceError, match=check):
        check_terrain_model(model)
    assert check.split(":")[0].split(" on ")[0] in {c.__name__ for c in CHECKS}


class RoundOffInItsForces(IshigamiWheelModel):
    """Exact derivatives, but forces that carry round-off where the true slope is zero."""

    def forces(self, state, soil, wheel):
        f = super().forces(state, soil, wheel)
        beta = np.broadcast_to(state.slip_angle, f.fz.shape)
        return WheelForces(f.fx, f.fy, f.fz * (np.cos(beta) ** 2 + np.sin(beta) ** 2), f.torque)


def test_exact_derivatives_are_checked_and_round_off_is_not_a_failure():
    """The check really evaluates the derivatives (the per-sample soil is accepted) and tolerates
    the central differences' round-off on slopes that are exactly zero."""
    from uqmob_terramechanics.soil import get_soil
    from uqmob_terramechanics.testing import check_exact_derivatives
    from uqmob_terramechanics.wheel import PAPER_WHEEL

    soil = get_soil("lunar-simulant")
    per_sample = soil.replace(cohesion=np.array([[6000.0], [9000.0]]))
    assert IshigamiWheelModel().force_derivatives(per_sample, PAPER_WHEEL, (2, 3)) is not None
    check_exact_derivatives(RoundOffInItsForces(), soil, PAPER_WHEEL)


@pytest.mark.parametrize(
    "options", [{}, {"k_slip_dependent": True}, {"gravity": 1.0}, {"sinkage_ratio": 0.0}, {"nodes": 3}]
)
@pytest.mark.parametrize("soil", sorted(SOIL_PRESETS))
def test_ishigami_wheel_only_dissipates_with_every_open_choice(options, soil):
    """The no-net-work check holds for the paper's model under each open modelling choice."""
    from uqmob_terramechanics.soil import get_soil
    from uqmob_terramechanics.testing import check_no_net_work
    from uqmob_terramechanics.wheel import PAPER_WHEEL

    check_no_net_work(IshigamiWheelModel(**options), get_soil(soil), PAPER_WHEEL)


class TractionWithTheSlip(IshigamiWheelModel):
    """Traction and torque turned around: the wheel is pushed the way it slips."""

    def forces(self, state, soil, wheel):
        f = super().forces(state, soil, wheel)
        return WheelForces(-f.fx, f.fy, f.fz, -f.torque)


def test_a_model_that_pushes_along_the_slip_fails_the_no_net_work_check():
    with pytest.raises(ConformanceError, match="check_no_net_work on lunar-simulant: the soil does work"):
        check_terrain_model(TractionWithTheSlip(), "lunar-simulant")
