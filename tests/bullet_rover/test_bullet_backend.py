"""bullet-rover as a backend: the public conformance suite, batches, failures, and a missing pybullet."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import xarray as xr

from uqmob.contract import ok_mask
from uqmob.testing import parametrize_with_checks
from uqmob_bullet_rover.backend import BulletRover
from uqmob_numpy_rover.backend import NumpyRover

SHORT = {"duration_s": 0.3, "output_interval_s": 0.1, "dt_s": 0.01}


@parametrize_with_checks([BulletRover()])
def test_conformance(case, check) -> None:
    check(case)


def test_same_declarations_as_numpy_rover() -> None:
    bullet, numpy_rover = BulletRover(), NumpyRover()
    assert bullet.parameters() == numpy_rover.parameters()
    assert bullet.scenario_keys() == numpy_rover.scenario_keys()
    sand = {"soil": "toyoura-sand"}
    assert bullet.parameters(sand) == numpy_rover.parameters(sand)


def test_same_output_contract_as_numpy_rover() -> None:
    inputs = xr.Dataset({"cohesion": ("sample", [8000.0])})
    ours = BulletRover().simulate(inputs, SHORT)
    theirs = NumpyRover().simulate(inputs, SHORT)
    assert set(ours.data_vars) == set(theirs.data_vars)
    assert dict(ours.sizes) == dict(theirs.sizes)
    for name in theirs.data_vars:
        assert ours[name].dims == theirs[name].dims
        assert ours[name].attrs == theirs[name].attrs
    for name in theirs.coords:
        np.testing.assert_array_equal(ours[name].values, theirs[name].values)
    assert ours.attrs["backend"] == "bullet-rover"


def test_a_bad_sample_fails_alone_in_a_batch() -> None:
    inputs = xr.Dataset(
        {"cohesion": ("sample", [8000.0, -5.0, 7000.0]), "friction_angle": ("sample", [37.2, 37.2, 35.0])},
        coords={"sample": [3, 4, 5]},
    )
    out = BulletRover().simulate(inputs, SHORT)
    assert out["status"].values[0] == "ok" and out["status"].values[2] == "ok"
    assert out["status"].values[1] == "invalid input: cohesion = -5"
    assert ok_mask(out).values.tolist() == [True, False, True]
    assert np.isnan(out["x"].sel(sample=4)).all()
    # The good samples are exactly what they give when run alone.
    alone = BulletRover().simulate(inputs.isel(sample=[2]), SHORT)
    np.testing.assert_array_equal(out["x"].sel(sample=5).values, alone["x"].sel(sample=5).values)


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_without_pybullet_imports_and_says_what_is_missing() -> None:
    result = _python(
        """
        import sys
        sys.modules["pybullet"] = None  # as if it were not installed
        import xarray as xr
        import uqmob, uqmob.registry
        from uqmob.errors import UserInputError
        from uqmob_bullet_rover.backend import BulletRover
        rover = BulletRover()
        assert "cohesion" in rover.parameters()
        try:
            inputs = xr.Dataset({"cohesion": ("sample", [8000.0])})
            rover.simulate(inputs, {"duration_s": 0.1, "output_interval_s": 0.1})
        except UserInputError as exc:
            print(exc)
        """
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("bullet-rover needs pybullet: pip install pybullet")


def test_pybullet_banner_stays_out_of_the_output() -> None:
    result = _python(
        """
        import xarray as xr
        from uqmob_bullet_rover.backend import BulletRover
        inputs = xr.Dataset({"cohesion": ("sample", [8000.0])})
        out = BulletRover().simulate(inputs, {"duration_s": 0.1, "output_interval_s": 0.1, "dt_s": 0.01})
        print(out["status"].values[0])
        """
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout == "ok\n"
    assert "pybullet build time" not in result.stderr


def test_threads_running_samples_at_once_do_not_share_a_world() -> None:
    """Two threads (e.g. a multi-threaded Dask worker) each step their own Bullet world."""
    from concurrent.futures import ThreadPoolExecutor

    inputs = [xr.Dataset({"cohesion": ("sample", [c])}) for c in (6000.0, 10000.0)]
    alone = [BulletRover().simulate(x, SHORT) for x in inputs]
    with ThreadPoolExecutor(2) as pool:
        together = list(pool.map(lambda x: BulletRover().simulate(x, SHORT), inputs))
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a["x"].values, b["x"].values)
