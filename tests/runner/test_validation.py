"""Study validation in this process: what is checked, and how problems are worded."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from runner_helpers import ishigami_study, write_study

from uqmob.cli import main
from uqmob.errors import StudyError
from uqmob.study import load_study, parse_study

DOCS = Path(__file__).parents[2] / "docs" / "study-files.md"


def _problems(text: str, **kwargs) -> list[str]:
    with pytest.raises(StudyError) as info:
        parse_study(text, "s.toml", **kwargs)
    return info.value.problems


def test_a_valid_study_keeps_its_text_hash_and_settings():
    text = ishigami_study(methods=('\n[[methods]]\nname = "p"\nkind = "pce"\norder = 3\ndesign = "sobol"\n',))
    study = parse_study(text, "s.toml")
    assert study.text == text and len(study.sha256) == 64
    assert study.methods[0].settings() == {"order": 3, "design": "sobol"}
    assert study.analysis.ellipse_probabilities == (0.68, 0.95) and study.analysis.outputs is None
    assert study.parameters["x1"]["units"] == "rad"  # filled in from the backend
    assert study.make_methods()["p"].n_runs == 40  # 2 x 20 terms


def test_units_that_disagree_with_the_backend_are_rejected():
    text = ishigami_study().replace('distribution = "uniform"', 'distribution = "uniform"\nunits = "deg"', 1)
    (line,) = _problems(text)
    assert line == "s.toml: [parameters.x1].units = 'deg': backend 'ishigami' takes x1 in 'rad'"


def test_problems_of_several_parameters_and_methods_are_all_listed():
    text = ishigami_study(
        methods=(
            '\n[[methods]]\nname = "a"\nkind = "pce"\norder = 0\n',
            '\n[[methods]]\nname = "b"\nkind = "latin-hypercube"\n',
        )
    )
    method_problems = [
        "s.toml: methods[0] (name 'a'): pce: setting order = 0: must be an integer >= 1",
        "s.toml: methods[1] (name 'b'): latin-hypercube: setting 'samples' is required: an integer >= 2",
    ]
    assert _problems(text) == method_problems
    # bad parameters no longer hide the methods' problems: those are checked on the valid ones
    text = text.replace("upper = 3.141592653589793", "upper = -4.0", 2)
    problems = _problems(text)
    assert len(problems) == 4 and problems[2:] == method_problems
    assert all(p.startswith("s.toml: [parameters.x") and "].lower = " in p for p in problems[:2])
    assert all("must be < upper" in p for p in problems[:2])
    # ... or on placeholders when no parameter is valid
    text = text.replace("upper = 3.141592653589793", "upper = -4.0")
    assert _problems(text)[3:] == method_problems


def test_a_structure_error_does_not_hide_backend_and_method_problems():
    text = ishigami_study(methods=('\n[[methods]]\nname = "a"\nkind = "pce"\norder = 0\n',))
    text = text.replace("seed = 11", "seed = 11\n[scenario]\nn_tme = 3\n[analysis]\nwheeel = 1\n")
    text = text.replace("[parameters.x3]", "[parameters.x33]")
    problems = _problems(text)
    assert len(problems) == 4, problems
    for fragment in ("[analysis].wheeel", "[scenario].n_tme", "[parameters.x33]", "methods[0] (name 'a')"):
        assert sum(fragment in p for p in problems) == 1, (fragment, problems)


def test_an_absurd_number_of_samples_is_rejected_naming_the_key():
    text = ishigami_study(
        methods=('\n[[methods]]\nname = "m"\nkind = "monte-carlo"\nsamples = 100000000000\n',)
    )
    assert _problems(text) == ["s.toml: methods[0].samples = 100000000000: at most 10000000 runs per method"]


def test_backend_options_are_checked_by_name_with_a_suggestion(plugins):
    text = ishigami_study(backend="test-slow", extra="[backend]\nsleep = 1.0")
    assert _problems(text) == [
        "s.toml: [backend].sleep = 1.0: unknown option (did you mean 'sleep_s'?); allowed: sleep_s"
    ]


def test_a_backends_own_option_checks_read_as_key_paths():
    """Values the constructor rejects, and a bad option of the terrain model inside an option."""
    path = Path(__file__).parents[2] / "studies" / "demo-lunar-quick.toml"
    text = path.read_text() + "\n[backend]\ngravity = -1.0\n"
    assert _problems(text) == ["s.toml: [backend].gravity = -1.0: must be a positive number"]
    text = path.read_text() + "\n[backend]\nterrain_options = {nods = 3}\n"
    (problem,) = _problems(text)
    assert problem.startswith(
        "s.toml: [backend.terrain_options].nods: unknown ishigami-wheel option (did you mean 'nodes'?)"
    )
    text = path.read_text() + "\n[backend]\njacobian_options = {nodes = 0}\n"
    (problem,) = _problems(text)
    assert problem.startswith("s.toml: [backend.jacobian_options].nodes = 0: must be an integer")
    for entry, expected in (
        ('terrain_model = "ishigami-whel"', "[backend].terrain_model = 'ishigami-whel': unknown terrain"),
        ('engine = "numbaa"', "[backend].engine = 'numbaa': unknown engine (did you mean 'numba'?)"),
        ("terrain_options = 3", "[backend].terrain_options = 3: must be a table of options"),
    ):
        (problem,) = _problems(path.read_text() + f"\n[backend]\n{entry}\n")
        assert problem.startswith(f"s.toml: {expected}"), problem


def test_measured_path_needs_x_and_y_columns(tmp_path):
    (tmp_path / "path.csv").write_text("time,xx,y\n0,0,0\n")
    text = ishigami_study() + '\n[analysis]\nmeasured_path = "path.csv"\n'
    with pytest.raises(StudyError, match=r"lacks column\(s\) x \(did you mean 'xx'\?\)"):
        load_study(write_study(tmp_path, text))
    assert _problems(text.replace("path.csv", "../nowhere.csv"))[0].startswith(
        "s.toml: [analysis].measured_path = '../nowhere.csv': no such file"
    )
    # a stored study re-read elsewhere need not find the file
    assert parse_study(text, "s.toml", check_files=False).analysis.measured_path.name == "path.csv"


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("", "the file is empty"),
        ("time,x,y\n", "header but no rows"),
        ("x,y\n0,0\n1,abc\n", "row 2: y = 'abc' is not a finite number"),
        ("x,y\n0,0\n1,\n", "row 2: y = '' is not a finite number"),
        ("x,y\nnan,0\n", "row 1: x = 'nan' is not a finite number"),
        ("time,x,y\n0,0,0\n2,1,1\n1,2,2\n", "row 3: time does not increase"),
        (None, "is a folder, not a CSV file"),
    ],
    ids=["empty", "header-only", "text", "blank", "nan", "time-order", "folder"],
)
def test_measured_path_is_checked_in_full_at_load(tmp_path, content, fragment):
    target = tmp_path / "path.csv"
    if content is None:
        target.mkdir()
    else:
        target.write_text(content)
    text = ishigami_study() + '\n[analysis]\nmeasured_path = "path.csv"\n'
    with pytest.raises(StudyError) as info:
        load_study(write_study(tmp_path, text))
    (line,) = info.value.problems
    assert "[analysis].measured_path = 'path.csv': " in line and fragment in line, line


def test_a_good_measured_path_validates(tmp_path):
    (tmp_path / "path.csv").write_text("time, x, y\n0, 0.0, 0.0\n1, 0.5, 0.1\n")
    text = ishigami_study() + '\n[analysis]\nmeasured_path = "path.csv"\n'
    assert load_study(write_study(tmp_path, text)).analysis.measured_path == tmp_path / "path.csv"


def test_backend_checks_can_be_skipped_for_a_stored_study():
    text = ishigami_study(backend="gone-backend")
    assert "unknown backend 'gone-backend'" in _problems(text)[0]
    assert parse_study(text, "s.toml", check_backend=False).backend == "gone-backend"


def test_nothing_in_a_study_file_is_executed(tmp_path):
    marker = tmp_path / "executed"
    text = ishigami_study(extra=f"description = \"__import__('pathlib').Path('{marker}').touch()\"")
    study = parse_study(text, "s.toml")
    assert study.description.startswith("__import__") and not marker.exists()


def test_the_complete_example_in_the_docs_validates(tmp_path):
    block = re.search(r"## A complete example\n\n```toml\n(.*?)```", DOCS.read_text(), flags=re.S)
    assert block is not None
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "case-a-path.csv").write_text("x,y\n0.0,0.0\n")
    study = load_study(write_study(tmp_path, block.group(1)))
    assert [m.name for m in study.methods] == ["smc", "lhsmc", "srsm"]


def test_backends_command_lists_installed_backends(capsys):
    assert main(["backends"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^ishigami\s+Ishigami test function .*\[uqmob ", out, flags=re.M)


def test_validate_prints_the_runs_it_would_do(tmp_path, capsys):
    path = write_study(tmp_path, ishigami_study())
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(
        f"{path}: valid: study 'ish' on backend 'ishigami'; 40 runs: mc (monte-carlo, 40 runs)"
    )


def test_run_command_shows_progress_and_then_reuses_every_run(tmp_path, capsys):
    path = write_study(tmp_path, ishigami_study())
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--no-report"]) == 0
    first = capsys.readouterr()
    assert "mc: 40 runs (0 failed, 0 reused from the cache)" in first.out
    assert "40/40" in first.err  # the progress bar, on stderr
    assert not (out / "report.md").exists() and (out / "summary.json").exists()
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    second = capsys.readouterr()
    assert "mc: 40 runs (0 failed, 40 reused from the cache)" in second.out
    assert "40/40" not in second.err and (out / "report.md").exists()


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('a = "seven"', "ishigami: a = 'seven': must be a finite number"),
        ("b = nan", "ishigami: b = nan: must be a finite number"),
        ("n_time = -3", "ishigami: n_time = -3: must be an integer >= 1"),
        ("n_time = 0", "ishigami: n_time = 0: must be an integer >= 1"),
        ("n_time = 2.5", "ishigami: n_time = 2.5: must be an integer >= 1"),
        ("n_time = true", "ishigami: n_time = True: must be an integer >= 1"),
    ],
)
def test_ishigami_scenario_values_are_checked(line, message):
    (problem,) = _problems(ishigami_study(extra=f"[scenario]\n{line}"))
    assert problem == f"s.toml: [scenario]: {message}"


def test_analysis_names_are_checked_before_anything_runs_where_the_backend_declares_its_outputs():
    """numpy-rover offers output_template: a misspelt output or wheel fails validate, not a batch."""
    path = Path(__file__).parents[2] / "studies" / "demo-lunar-quick.toml"
    text = path.read_text().replace('wheel = "front_left"', 'wheel = "frontleft"')
    text = text.replace('"slip_angle"]', '"sinkge"]')
    found = _problems(text)
    assert any(
        p.startswith("s.toml: [analysis].outputs[5] = 'sinkge': backend 'numpy-rover' has no such output")
        and "(did you mean 'sinkage'?)" in p
        for p in found
    ), found
    assert any("[analysis].wheel = 'frontleft': not a wheel" in p and "'front_left'" in p for p in found), (
        found
    )
