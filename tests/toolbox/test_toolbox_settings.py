"""Study files with the new method kinds: bad settings are named with the file, key, value and
what is allowed, all at once; good ones validate."""

from __future__ import annotations

import pytest

from uqmob.errors import StudyError
from uqmob.study import parse_study

HEAD = """
[study]
name = "kinds"
backend = "ishigami"
seed = 1
[parameters.x1]
distribution = "uniform"
lower = -3.0
upper = 3.0
"""


def test_good_settings_of_every_new_kind_validate():
    study = parse_study(
        HEAD
        + """
[[methods]]
name = "saltelli"
kind = "sobol-sampling"
samples = 64
design = "monte-carlo"
[[methods]]
name = "gp"
kind = "kriging"
samples = 20
kernel = "squared-exponential"
trend = "constant"
components = 3
[[methods]]
name = "pce"
kind = "pce"
sobol_bootstrap = 0
""",
        source="kinds.toml",
    )
    methods = study.make_methods()
    assert methods["saltelli"].n_runs == 64 * 3 and methods["gp"].n_runs == 20


def test_bad_settings_are_all_reported_with_file_key_value_and_what_is_allowed():
    with pytest.raises(StudyError) as info:
        parse_study(
            HEAD
            + """
[[methods]]
name = "saltelli"
kind = "sobol-sampling"
design = "latin-hypercube"
[[methods]]
name = "gp"
kind = "kriging"
samples = 20
kernel = "rbf"
restart = 2
[[methods]]
name = "pce"
kind = "pce"
sobol_bootstrap = -1
""",
            source="kinds.toml",
        )
    message = str(info.value)
    for expected in (
        "kinds.toml: methods[0] (name 'saltelli'): sobol-sampling: setting design = 'latin-hypercube': "
        "must be one of sobol, monte-carlo",
        "sobol-sampling: setting 'samples' is required: an integer >= 2 (the base sample size N)",
        "kriging: setting kernel = 'rbf': must be one of matern-5/2, matern-3/2, squared-exponential",
        "kriging: unknown setting 'restart' (did you mean 'restarts'?)",
        "pce: setting sobol_bootstrap = -1: must be an integer >= 0 (0: no Sobol intervals)",
    ):
        assert expected in message, message
