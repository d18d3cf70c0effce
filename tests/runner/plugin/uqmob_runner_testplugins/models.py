"""Test backends registered through the ``uqmob.backends`` entry point like any plugin."""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from uqmob.backend import BaseBackend, ParameterInfo, ScenarioKey
from uqmob.contract import SAMPLE, STATUS, TIME, WHEEL
from uqmob_analytic.ishigami import Ishigami

WHEELS = ["front_left", "front_right", "rear_left", "rear_right"]


class SlowIshigami(Ishigami):
    """The Ishigami function, sleeping ``sleep_s`` per batch so a study can be killed mid-run."""

    name = "test-slow"
    description = "Ishigami that sleeps per batch (tests only)"

    def __init__(self, sleep_s: float = 0.0) -> None:
        self.sleep_s = float(sleep_s)

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        time.sleep(self.sleep_s)
        return super().simulate(inputs, scenario)


class WarmingIshigami(Ishigami):
    """The Ishigami function with a slow ``warm_up`` that records every call (in ``calls``)."""

    name = "test-warm"
    description = "Ishigami with a slow warm-up (tests only)"
    calls: list[dict[str, Any]] = []  # noqa: RUF012 - shared on purpose: the runner builds its own instance

    def __init__(self, warm_up_s: float = 0.5) -> None:
        self.warm_up_s = float(warm_up_s)

    def warm_up(self, scenario: Mapping[str, Any]) -> None:
        time.sleep(self.warm_up_s)
        WarmingIshigami.calls.append(dict(scenario))


class FlakyIshigami(Ishigami):
    """The Ishigami function failing in three ways for known regions of the inputs.

    - ``x1 > 2``: raises for the whole batch (the runner must isolate the failing samples);
    - ``x2 < -2.5``: returns NaN with status ``ok`` (a silent failure);
    - ``x3 > 2.8``: status ``"diverged"``.
    """

    name = "test-flaky"
    description = "Ishigami that fails for some samples (tests only)"

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        p = self.parameter_values(inputs, scenario)
        if np.any(p["x1"] > 2.0):
            raise ValueError("x1 > 2 is out of range")
        out = super().simulate(inputs, scenario)
        nan = p["x2"] < -2.5
        out["y"] = out["y"].where(~xr.DataArray(nan, dims=SAMPLE, coords={SAMPLE: out[SAMPLE]}))
        status = np.where(p["x3"] > 2.8, "diverged", "ok").astype(object)
        return out.assign({STATUS: (SAMPLE, status)})


class Drift(BaseBackend):
    """A 'rover' drifting in a straight line: known moments, position, orientation and wheel slip.

    ``x = t (1 + 0.1 a)``, ``y = 0.1 b t``, ``roll = 10 + a``, ``yaw = 2 b``,
    ``slip_ratio = 0.3 + 0.01 a (1 + w)``, ``slip_angle = -15 + b`` for wheel ``w = 0..3``;
    ``t`` in ``[0, duration_s]`` with ``n_time`` steps.
    """

    name = "test-drift"
    description = "straight-line drift with analytic statistics (tests only)"
    PARAMETERS = (
        ParameterInfo("a", "1", 0.0, "longitudinal factor"),
        ParameterInfo("b", "1", 0.0, "lateral factor"),
    )
    SCENARIO_KEYS = (
        ScenarioKey("duration_s", "length of the run", 1.0),
        ScenarioKey("n_time", "number of time steps", 11),
    )

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        self.check_inputs(inputs, scenario)
        sc = self.resolve_scenario(scenario)
        p = self.parameter_values(inputs, sc)
        a, b = p["a"][:, None], p["b"][:, None]
        t = np.linspace(0.0, float(sc["duration_s"]), int(sc["n_time"]))[None, :]
        w = np.arange(len(WHEELS))[None, None, :]
        n = inputs.sizes[SAMPLE]
        ones = np.ones_like(t)
        data = {
            "x": ((SAMPLE, TIME), t * (1 + 0.1 * a), {"units": "m", "long_name": "x position"}),
            "y": ((SAMPLE, TIME), 0.1 * b * t, {"units": "m", "long_name": "y position"}),
            "roll": ((SAMPLE, TIME), (10 + a) * ones, {"units": "degree", "long_name": "roll"}),
            "yaw": ((SAMPLE, TIME), 2 * b * ones, {"units": "degree", "long_name": "yaw"}),
            "slip_ratio": (
                (SAMPLE, TIME, WHEEL),
                (0.3 + 0.01 * a[..., None] * (1 + w)) * ones[..., None],
                {"units": "1", "long_name": "slip ratio"},
            ),
            "slip_angle": (
                (SAMPLE, TIME, WHEEL),
                np.broadcast_to((-15 + b)[..., None] * ones[..., None], (n, t.shape[1], len(WHEELS))).copy(),
                {"units": "degree", "long_name": "slip angle"},
            ),
            STATUS: (SAMPLE, np.full(n, "ok", dtype=object)),
        }
        sample = inputs[SAMPLE].values if SAMPLE in inputs.coords else np.arange(n)
        return xr.Dataset(data, coords={SAMPLE: sample, TIME: (TIME, t[0], {"units": "s"}), WHEEL: WHEELS})


class EnvironmentSensitive(Ishigami):
    """The Ishigami function that fails every run while the environment variable
    ``UQMOB_TEST_OUT_OF_MEMORY`` is set: an environmental failure, not the inputs' fault."""

    name = "test-environment"
    description = "Ishigami failing while UQMOB_TEST_OUT_OF_MEMORY is set (tests only)"

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        import os

        if os.environ.get("UQMOB_TEST_OUT_OF_MEMORY"):
            raise MemoryError("out of memory (simulated)")
        return super().simulate(inputs, scenario)


class Recording(Ishigami):
    """The Ishigami function recording, in ``record_dir``, every ``simulate`` call: which process
    made it, when it started and ended, and of what kind (by ``n_time``: 2 the worker set-up's
    example run, 4 a warm-up probe, else a batch of the study).

    Its ``warm_up`` (in the runner's process) waits until ``wait_for_workers`` processes have
    made their example run -- the workers get ready while the runner warms up -- and, when the
    runner offers ``simulate_many``, runs the probes through it at two "steps" and records whether
    each came back equal to its own ``simulate``.
    """

    name = "test-recording"
    description = "Ishigami recording its runs per process (tests only)"
    EXAMPLE_N_TIME = 2
    PROBE_N_TIME = 4

    def __init__(self, record_dir: str = "", wait_for_workers: int = 0) -> None:
        self.record_dir = str(record_dir)
        self.wait_for_workers = int(wait_for_workers)

    def example_scenario(self) -> dict[str, Any]:
        return {"n_time": self.EXAMPLE_N_TIME}

    def _record(self, name: str, data: dict[str, Any]) -> None:
        import json
        import os
        import uuid
        from pathlib import Path

        if self.record_dir:
            path = Path(self.record_dir) / f"{name}-{os.getpid()}-{uuid.uuid4().hex}.json"
            path.write_text(json.dumps({"pid": os.getpid(), **data}))

    def records(self, kind: str) -> list[dict[str, Any]]:
        import json
        from pathlib import Path

        return [json.loads(p.read_text()) for p in sorted(Path(self.record_dir).glob(f"{kind}-*.json"))]

    def simulate(self, inputs: xr.Dataset, scenario: Mapping[str, Any]) -> xr.Dataset:
        started = time.time()
        out = super().simulate(inputs, scenario)
        n_time = int(self.resolve_scenario(scenario)["n_time"])
        kind = {self.EXAMPLE_N_TIME: "example", self.PROBE_N_TIME: "probe"}.get(n_time, "batch")
        self._record(kind, {"start": started, "end": time.time(), "samples": int(inputs.sizes[SAMPLE])})
        return out

    def warm_up(
        self, scenario: Mapping[str, Any], inputs: xr.Dataset | None = None, simulate_many: Any = None
    ) -> None:
        import os

        deadline = time.monotonic() + 120.0
        while len({r["pid"] for r in self.records("example")}) < self.wait_for_workers:
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
        seen = len({r["pid"] for r in self.records("example")})
        equal = None
        if simulate_many is not None and inputs is not None:
            probes = [({**scenario, "n_time": self.PROBE_N_TIME, "a": a}) for a in (7.0, 3.5)]
            got = simulate_many([(inputs, sc) for sc in probes])
            mine = [Ishigami.simulate(self, inputs, sc) for sc in probes]  # not recorded as probes
            equal = all(g["y"].equals(m["y"]) for g, m in zip(got, mine, strict=True))
        self._record("main", {"workers_ready": seen, "probes_equal": equal, "main_pid": os.getpid()})
