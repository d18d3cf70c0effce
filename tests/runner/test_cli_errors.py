"""Broken studies and command lines: exit status 2, a message naming the bad key, no traceback.

Every case goes through the CLI's entry point in this process; one case of each kind also runs
the installed command in a subprocess (a few at a time, to keep the module quick).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
from runner_helpers import ishigami_study, run_cli, write_study

from uqmob.cli import main

GOOD = ishigami_study(methods=('\n[[methods]]\nname = "mc"\nkind = "monte-carlo"\nsamples = 8\n',))


def _edit(old: str, new: str, count: int = 1) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, count)


#: id -> (study text or None for no file, command, expected fragments of stderr)
CASES: dict[str, tuple[str | None, tuple[str, ...], tuple[str, ...]]] = {
    "toml-syntax": (GOOD + "\n[oops\n", ("validate",), ("not valid TOML",)),
    "unknown-table": (GOOD + '\n[studdy]\nname = "x"\n', ("validate",), ("[studdy]", "did you mean 'study'")),
    "misspelt-study-key": (
        _edit("seed = 11", "sede = 11"),
        ("validate",),
        ("[study].sede", "did you mean 'seed'"),
    ),
    "seed-not-integer": (_edit("seed = 11", 'seed = "eleven"'), ("validate",), ("[study].seed = 'eleven'",)),
    "unknown-backend": (
        _edit('backend = "ishigami"', 'backend = "ishigamy"'),
        ("validate",),
        ("[study].backend = 'ishigamy'", "did you mean 'ishigami'"),
    ),
    "backend-option": (
        _edit("[parameters.x1]", "[backend]\nspeed = 2\n\n[parameters.x1]"),
        ("validate",),
        ("[backend]", "speed"),
    ),
    "scenario-key": (
        _edit("[parameters.x1]", "[scenario]\nn_tme = 3\n\n[parameters.x1]"),
        ("validate",),
        ("[scenario].n_tme", "did you mean 'n_time'"),
    ),
    "undeclared-parameter": (
        _edit("[parameters.x3]", "[parameters.x33]"),
        ("validate",),
        ("[parameters.x33]", "did you mean 'x3'"),
    ),
    "distribution-name": (
        _edit('distribution = "uniform"', 'distribution = "unifrom"'),
        ("validate",),
        ("[parameters.x1].distribution = 'unifrom'", "did you mean 'uniform'"),
    ),
    "distribution-number": (
        _edit("upper = 3.141592653589793", "uper = 3.141592653589793"),
        ("validate",),
        ("[parameters.x1].uper = 3.14", "did you mean 'upper'"),
    ),
    "method-kind": (
        _edit('kind = "monte-carlo"', 'kind = "monte-karlo"'),
        ("validate",),
        ("methods[0].kind = 'monte-karlo'", "did you mean 'monte-carlo'"),
    ),
    "method-setting-type": (
        _edit("samples = 8", 'samples = "many"'),
        ("validate",),
        ("methods[0] (name 'mc')", "setting samples = 'many'"),
    ),
    "method-setting-range": (
        _edit("samples = 8", "samples = 1"),
        ("validate",),
        ("methods[0]", "samples = 1"),
    ),
    "method-misspelt-setting": (
        _edit("samples = 8", "sample = 8"),
        ("validate",),
        ("methods[0] (name 'mc')", "unknown setting 'sample'", "did you mean 'samples'"),
    ),
    "duplicate-method": (
        GOOD + '\n[[methods]]\nname = "mc"\nkind = "latin-hypercube"\nsamples = 8\n',
        ("validate",),
        ("methods[1] (name 'mc').name: duplicate",),
    ),
    "no-methods": (GOOD.split("[[methods]]")[0], ("validate",), ("[methods]: missing",)),
    "ellipse-probability": (
        GOOD + "\n[analysis]\nellipse_probabilities = [0.68, 1.5]\n",
        ("validate",),
        ("[analysis].ellipse_probabilities[1] = 1.5",),
    ),
    "measured-path": (
        GOOD + '\n[analysis]\nmeasured_path = "nowhere.csv"\n',
        ("validate",),
        ("[analysis].measured_path = 'nowhere.csv'", "no such file"),
    ),
    "unknown-output-at-run": (
        GOOD + '\n[analysis]\noutputs = ["yy"]\n',
        ("run", "--out", "{out}"),
        ("[analysis].outputs[0] = 'yy'", "did you mean 'y'"),
    ),
    "wheel-without-wheels": (
        GOOD + '\n[analysis]\nwheel = "front_left"\n',
        ("run", "--out", "{out}"),
        ("[analysis].wheel = 'front_left'",),
    ),
    "no-such-file": (None, ("validate",), ("cannot read the study file",)),
    "run-without-out": (GOOD, ("run",), ("--out",)),
    "unknown-executor": (GOOD, ("run", "--out", "{out}", "--executor", "threads"), ("--executor", "threads")),
    "zero-workers": (
        GOOD,
        ("run", "--out", "{out}", "--executor", "process", "--workers", "0"),
        ("--workers 0",),
    ),
    "scheduler-without-dask": (GOOD, ("run", "--out", "{out}", "--scheduler", "tcp://x:1"), ("--scheduler",)),
    "report-of-nothing": (None, ("report", "{out}"), ("no study results",)),
    "out-is-a-file": (GOOD, ("run", "--out", "{outfile}"), ("--out", "is not a folder")),
    "scheduler-not-an-address": (
        GOOD,
        ("run", "--out", "{out}", "--executor", "dask", "--scheduler", "notanaddress"),
        ("--scheduler 'notanaddress'", "cannot connect"),
    ),
    "no-outputs": (GOOD + "\n[analysis]\noutputs = []\n", ("validate",), ("[analysis].outputs",)),
}


#: A file error, a backend error, a run-time study error and a usage error, run end to end.
SUBPROCESS_CASES = ("toml-syntax", "unknown-backend", "unknown-output-at-run", "unknown-executor")


def _argv(case_id: str, folder) -> list[str]:
    text, command, _ = CASES[case_id]
    study = write_study(folder, text) if text is not None else folder / "missing.toml"
    if "{outfile}" in command:
        (folder / "out.txt").write_text("not a folder")
    args = [
        a.replace("{outfile}", str(folder / "out.txt")).replace("{out}", str(folder / "out")) for a in command
    ]
    if command[0] != "report":
        args.insert(1, str(study))
    return args


@pytest.mark.parametrize("case_id", list(CASES))
def test_broken_input_exits_2_with_a_message_naming_the_key(case_id, tmp_path, capsys):
    """The CLI's entry point, in this process: every case."""
    status = main(_argv(case_id, tmp_path))
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err
    for fragment in CASES[case_id][2]:
        assert fragment in err, f"{fragment!r} not in: {err}"


@pytest.fixture(scope="module")
def subprocess_outcomes(tmp_path_factory):
    def one(case_id):
        return run_cli(*_argv(case_id, tmp_path_factory.mktemp(case_id)))

    with ThreadPoolExecutor(max_workers=3) as pool:
        return dict(zip(SUBPROCESS_CASES, pool.map(one, SUBPROCESS_CASES), strict=True))


@pytest.mark.slow
@pytest.mark.parametrize("case_id", SUBPROCESS_CASES)
def test_the_installed_command_exits_2_without_a_traceback(case_id, subprocess_outcomes):
    result = subprocess_outcomes[case_id]
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert "Traceback" not in result.stderr
    for fragment in CASES[case_id][2]:
        assert fragment in result.stderr, f"{fragment!r} not in: {result.stderr}"


def test_every_problem_is_reported_at_once(tmp_path, capsys):
    text = _edit("seed = 11", "sede = 11")
    text = text.replace('kind = "monte-carlo"', 'kind = "monte-karlo"')
    text += "\n[analysis]\nellipse_probabilities = [0.0]\nwheeel = 1\n"
    assert main(["validate", str(write_study(tmp_path, text))]) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith(str(tmp_path))]
    assert len(lines) == 5, err
    for fragment in (
        "[study].sede",
        "[study].seed: missing",
        "methods[0].kind",
        "[analysis].wheeel",
        "[analysis].ellipse_probabilities[0] = 0.0",
    ):
        assert any(fragment in line for line in lines), fragment
    assert all(line.startswith(str(tmp_path / "study.toml") + ": ") for line in lines)


def test_an_unreadable_cache_file_is_one_warning_line_and_the_run_succeeds(tmp_path, capsys):
    study = write_study(tmp_path, GOOD)
    assert main(["run", str(study), "--out", str(tmp_path / "out"), "--quiet", "--no-report"]) == 0
    (tmp_path / "out" / "runs" / "junk.nc").write_text("not netCDF")
    result = run_cli("run", study, "--out", tmp_path / "out", "--quiet", "--no-report")  # as a user sees it
    assert result.returncode == 0, result.stderr
    err = result.stderr
    (line,) = [x for x in err.splitlines() if "junk.nc" in x]
    assert line == "uqmob: warning: runs/junk.nc is unreadable (ValueError); its runs will be redone"
    assert "warnings.warn" not in err and "Traceback" not in err


def test_validate_says_when_outputs_are_checked(tmp_path, capsys):
    study = write_study(tmp_path, GOOD + '\n[analysis]\noutputs = ["y"]\n')
    assert main(["validate", str(study)]) == 0
    assert "[analysis].outputs are checked against the backend's outputs" in capsys.readouterr().out
