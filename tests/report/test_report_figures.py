"""The report's figures and a non-rover report: every output drawn, files fit for print, no rover notes.

One small Ishigami study (Monte Carlo and an order-3 PCE on 40 runs, 4 time steps) run through
the real runner; the figures are read back from disk (PNG resolution with Pillow, PDF header)
and rebuilt as matplotlib figures to read their axis titles.
"""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
from PIL import Image

from uqmob.methods import make_method
from uqmob.parameters import ParameterSpace
from uqmob.report import figures, style
from uqmob.runner import run_study
from uqmob.study import load_study

PI = "3.141592653589793"
STUDY = f"""
[study]
name = "ishigami-figures"
backend = "ishigami"
seed = 2

[scenario]
n_time = 4

[parameters.x1]
distribution = "uniform"
lower = -{PI}
upper = {PI}

[parameters.x2]
distribution = "uniform"
lower = -{PI}
upper = {PI}

[parameters.x3]
distribution = "uniform"
lower = -{PI}
upper = {PI}

[[methods]]
name = "mc"
kind = "monte-carlo"
samples = 40

[[methods]]
name = "pce"
kind = "pce"
order = 3
samples = 40
design = "latin-hypercube"

[analysis]
outputs = ["y", "y_t"]
"""

#: Words that belong to a rover study's report only.
ROVER_WORDS = ("rover", "wheel", "slip", "path", "ellipse", "terrain", "soil", "table iv", "figs.", "omitted")


@pytest.fixture(scope="module")
def ishigami_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("figures")
    (folder / "study.toml").write_text(STUDY)
    return run_study(load_study(folder / "study.toml"), folder / "out")


def titles(figs) -> set[str]:
    return {ax.get_title() for fig in figs for ax in fig.axes if ax.get_visible()}


def test_every_requested_output_is_in_the_distribution_and_sobol_figures(ishigami_run):
    requested = {"y", "y_t"}
    assert requested <= titles(figures.distribution_figures(ishigami_run))
    pce = ishigami_run.methods["pce"]
    assert requested <= titles(figures.sobol_figures("pce", pce, ishigami_run.study))
    assert figures.sobol_figures("mc", ishigami_run.methods["mc"], ishigami_run.study) == []  # no indices


def test_every_figure_is_a_png_of_at_least_200_dpi_and_a_pdf(ishigami_run):
    out = ishigami_run.out_dir
    report = (out / "report.md").read_text()
    linked = re.findall(r"!\[[^]]*\]\((figures/[^)]+\.png)\)", report)
    ours = [link for link in linked if not Path(link).name.startswith("interactions_")]
    assert {Path(p).stem for p in ours} == {"distribution", "sobol_pce"}
    for link in ours:
        png = out / link
        with Image.open(png) as image:
            dpi = image.info["dpi"]
            assert min(dpi) >= 199.5, (png, dpi)  # pHYs stores dots per metre: 300 dpi reads 299.9994
            # a page-wide figure is 7 in wide: at 300 dpi about 2100 pixels
            assert image.size[0] >= 7 * 200 * 0.9
        pdf = png.with_suffix(".pdf")
        assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 5_000


def test_a_non_rover_report_has_no_rover_notes_and_the_final_distribution(ishigami_run):
    report = (ishigami_run.out_dir / "report.md").read_text()
    lowered = report.lower()
    assert [w for w in ROVER_WORDS if w in lowered] == []
    assert "## Distribution" in report
    # quantiles of every output and method, with the bootstrap interval rows of Monte Carlo
    rows = [line for line in report.splitlines() if line.startswith(("| y |", "| y_t |"))]
    assert any("| mc | 40 runs |" in r for r in rows)
    assert any("| pce | 100000 surrogate samples |" in r for r in rows)
    assert sum("| mc | 95 % lower |" in r for r in rows) == 2
    assert "| output | units | method | from | 5% | 25% | 50% | 75% | 95% |" in report
    # no folder without a figure in it
    folder = ishigami_run.out_dir / "figures"
    assert not folder.exists() or any(folder.iterdir())


def test_the_report_s_quantiles_are_the_samples_and_the_surrogate_s(ishigami_run):
    import csv

    with open(ishigami_run.out_dir / "tables" / "distribution.csv", newline="") as handle:
        rows = {(r["output"], r["method"], r["from"]): r for r in csv.DictReader(handle)}
    mc = ishigami_run.methods["mc"].result
    expected = np.quantile(mc.samples["y"].values, [0.05, 0.25, 0.5, 0.75, 0.95])
    got = [float(rows[("y", "mc", "40 runs")][c]) for c in ("5%", "25%", "50%", "75%", "95%")]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    lower = [float(rows[("y", "mc", "95 % lower")][c]) for c in ("5%", "50%", "95%")]
    upper = [float(rows[("y", "mc", "95 % upper")][c]) for c in ("5%", "50%", "95%")]
    assert all(lo <= q <= hi for lo, q, hi in zip(lower, expected[[0, 2, 4]], upper, strict=True))
    # the PCE's from 10^5 surrogate draws: near the Ishigami median, here from 10^6 direct draws
    from uqmob_analytic.functions import ishigami

    x = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(3, 1_000_000))
    median = float(np.median(ishigami(x)))
    pce_median = float(rows[("y", "pce", "100000 surrogate samples")]["50%"])
    assert pce_median == pytest.approx(median, abs=0.8)  # an order-3 PCE on 40 runs is rough


def test_many_outputs_go_on_several_pages_never_a_silent_cap():
    """Ten outputs of a PCE: two Sobol pages (6 + 4 panels), every output titled once."""
    space = ParameterSpace.from_mapping(
        {p: {"distribution": "normal", "mean": 0.0, "std": 1.0} for p in ("a", "b")}
    )
    method = make_method("pce", space, order=2)
    design = method.design(seed=0)
    time = xr.DataArray(np.linspace(0.0, 1.0, 5), dims="time")
    outputs = xr.Dataset(
        {
            f"out_{k}": ((k + 1) * design["a"] + design["b"] ** 2 * time).assign_attrs(units="m")
            for k in range(10)
        }
    )
    run = SimpleNamespace(result=method.analyze(design, outputs), kind="pce", n_runs=design.sizes["sample"])
    study = SimpleNamespace(analysis=SimpleNamespace(wheel=None))
    pages = figures.sobol_figures("pce", run, study)
    assert len(pages) == 2 and [len([a for a in p.axes if a.get_visible()]) for p in pages] == [6, 4]
    drawn = [ax.get_title() for fig in pages for ax in fig.axes if ax.get_visible()]
    assert sorted(drawn) == sorted(f"out_{k}" for k in range(10))
    # every panel has its own legend, naming both parameters and both kinds of index
    for fig in pages:
        for ax in fig.axes:
            if ax.get_visible():
                labels = [t.get_text() for t in ax.get_legend().get_texts()]
                assert {"a", "b", "first order (filled)", "total (open)"} <= set(labels)
    assert [style.page_name("sobol_pce", i) for i in range(len(pages))] == ["sobol_pce", "sobol_pce-2"]


def test_the_style_is_colour_blind_safe_and_print_sized():
    assert style.OKABE_ITO[:3] == ("#0072B2", "#D55E00", "#009E73")
    assert style.DPI >= 200 and set(style.FORMATS) == {"png", "pdf"}
    assert style.PAGE_WIDTH_IN == 7.0 and style.RC["font.size"] >= 7


@pytest.mark.slow  # writes a whole second report (figures at 300 dpi and PDF)
def test_the_study_s_warnings_open_the_report(ishigami_run, tmp_path):
    """``StudyRun.warnings`` (failed or dropped runs) come first, before anything but the title."""
    import dataclasses

    from uqmob.report import write_report

    text = "3 of 40 runs of 'mc' failed (cohesion < 0); the statistics use the other 37"
    # StudyRun.warnings is computed from the runs (none failed here): the same run with one warning
    fields = {f.name: getattr(ishigami_run, f.name) for f in dataclasses.fields(ishigami_run)}
    copy = SimpleNamespace(**{**fields, "out_dir": tmp_path, "warnings": [text]})
    lines = write_report(copy).read_text().splitlines()
    assert lines[0] == "# Study report: ishigami-figures"
    first = next(line for line in lines[1:] if line.strip())
    assert first == f"> **Warning:** {text}"
