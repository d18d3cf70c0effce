"""The numbers the paper publishes, to print beside ours (Ishigami, Kewlani & Iagnemma, ICRA 2010)."""

from __future__ import annotations

#: Table III: computation time [s] on a 1.66 GHz laptop, by case and method.
TABLE_III: dict[str, dict[str, float]] = {
    "a": {"smc": 17526.1, "lhsmc": 3507.2, "srsm": 245.8},
    "b": {"smc": 79994.1, "lhsmc": 16232.5, "srsm": 1125.9},
}

#: Table IV: (mean, 2 sigma) of roll [deg], yaw [deg], slip ratio [1] and slip angle [deg] of the
#: front-left wheel, by case.
TABLE_IV: dict[str, dict[str, tuple[float, float]]] = {
    "a": {
        "roll": (10.1, 0.00),
        "yaw": (-0.17, 0.17),
        "slip_ratio": (0.43, 0.03),
        "slip_angle": (-18.8, 3.93),
    },
    "b": {"roll": (13.3, 0.01), "yaw": (9.58, 0.09), "slip_ratio": (0.29, 0.08), "slip_angle": (-14.5, 4.20)},
}

#: Section V.C: distance between the SRSM and SMC final mean positions [m].
FINAL_DIFFERENCE_M: dict[str, float] = {"a": 0.001, "b": 0.002}

CASES: dict[str, dict[str, str]] = {
    "a": {"title": "Case A: lunar regolith simulant", "study": "paper-case-a-lunar.toml", "figure": "6"},
    "b": {"title": "Case B: Toyoura sand", "study": "paper-case-b-toyoura.toml", "figure": "7"},
}
