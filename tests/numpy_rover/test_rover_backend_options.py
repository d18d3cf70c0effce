"""What the two rover backends share through RoverBackend: options, their checks, repr and pickling."""

from __future__ import annotations

import inspect
import pickle

import pytest

from uqmob.errors import UserInputError
from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.backend import NumpyRover

BACKENDS = [NumpyRover, BulletRover]


@pytest.mark.parametrize("cls", BACKENDS)
def test_the_options_are_the_constructor_arguments(cls) -> None:
    """repr, effective_options and the run cache's signature reading must all see the same options."""
    assert set(cls.OPTIONS) == set(inspect.signature(cls).parameters)
    backend = cls(damping_ratio=0.4)
    assert set(backend.effective_options()) == set(cls.OPTIONS)
    text = repr(backend)
    assert text.startswith(f"{cls.__name__}(") and all(f"{name}=" in text for name in cls.OPTIONS)
    assert "damping_ratio=0.4" in text


@pytest.mark.parametrize("cls", BACKENDS)
@pytest.mark.parametrize(
    ("option", "value", "allowed"),
    [
        ("gravity", True, "must be a positive number"),
        ("gravity", 0.0, "must be a positive number"),
        ("damping_ratio", float("nan"), "must be a finite number >= 0"),
        ("creep_speed", False, "must be a finite number >= 0"),
        ("creep_speed", "1", "must be a finite number >= 0"),
    ],
)
def test_bad_shared_options_name_the_option_and_what_is_allowed(cls, option, value, allowed) -> None:
    with pytest.raises(UserInputError, match=f"{cls.name} option {option} = {value!r}: {allowed}"):
        cls(**{option: value})


@pytest.mark.parametrize("cls", BACKENDS)
def test_a_backend_with_built_models_pickles_without_them(cls) -> None:
    backend = cls(terrain_options={"nodes": 5})
    assert backend.model.nodes == 5  # built
    if isinstance(backend, NumpyRover):
        assert backend.jacobian_model is not None
    copy = pickle.loads(pickle.dumps(backend))
    assert all(getattr(copy, name) is None for name in cls.LAZY_MODELS)
    assert copy.model.nodes == 5 and repr(copy) == repr(backend)
