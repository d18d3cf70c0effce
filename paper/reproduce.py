"""`make paper`: reproduce the paper's Tables III-IV and Figs. 6-7, and go past it.

Runs the two paper studies (``studies/paper-case-a-lunar.toml``, ``studies/paper-case-b-toyoura.toml``)
through the study runner, a convergence study per case (:mod:`convergence`), the Sobol indices over time,
and the sensitivity of Table IV to the choices the paper leaves open; then writes
``docs/paper-reproduction.md`` and its figures under ``docs/figures/paper/``.

Usage::

    python paper/reproduce.py [--docs docs] [--work out/paper] [--workers 2] [--quick]

``--quick`` shrinks every study (a few seconds of driving, few runs) to check the pipeline in tests; its
numbers mean nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import tomli_w
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from convergence import ConvergencePlan, run_convergence, runs_needed
from published import CASES, FINAL_DIFFERENCE_M, TABLE_III, TABLE_IV

from uqmob.backend import nominal_inputs
from uqmob.contract import TIME, WHEEL
from uqmob.executors import make_executor
from uqmob.registry import load_backend
from uqmob.runner import StudyRun, run_study
from uqmob.study import parse_study

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "studies"
WHEEL_NAME = "front_left"
TABLE_IV_ROWS = (
    ("roll", "Roll", "deg"),
    ("yaw", "Yaw", "deg"),
    ("slip_ratio", "Slip ratio", "-"),
    ("slip_angle", "Slip angle", "deg"),
)
SOBOL_OUTPUTS = ("x", "y", "yaw", "slip_ratio", "slip_angle")

#: Choices the paper leaves open, each as (label, backend options, scenario overrides, parameter overrides).
OPEN_CHOICES: tuple[tuple[str, dict[str, Any], dict[str, Any], dict[str, float]], ...] = (
    ("defaults (ours)", {}, {}, {}),
    ("exit angle theta_r = 0 (Wong-Reece, lam = 0)", {"terrain_options": {"sinkage_ratio": 0.0}}, {}, {}),
    ("theta_m: a0 = 0.3, a1 = 0.25", {"terrain_options": {"theta_m_a0": 0.3, "theta_m_a1": 0.25}}, {}, {}),
    ("k_x, k_y depend on slip angle (JFR)", {"terrain_options": {"k_slip_dependent": True}}, {}, {}),
    ("no side-wall bulldozing", {"terrain_options": {"bulldozing": False}}, {}, {}),
    ("density term rho (no g), as printed", {"terrain_options": {"gravity": 1.0}}, {}, {}),
    ("centre of mass 0.05 m lower", {}, {"vehicle": {"com_height": 0.05}}, {}),
)


@dataclass
class CaseResult:
    """Everything the document needs about one paper case."""

    key: str
    study_run: StudyRun
    summary: dict[str, Any]
    convergence: xr.Dataset
    choices: list[dict[str, Any]] = field(default_factory=list)


def study_text(path: Path, quick: bool) -> str:
    """The study's text; in quick mode with a short traverse and few runs."""
    if not quick:
        return path.read_text()
    data = tomllib.loads(path.read_text())
    data["scenario"]["duration_s"] = 2.0
    for method in data["methods"]:
        if method["kind"] != "pce":
            method["samples"] = 12
    return tomli_w.dumps(data)


def run_case(key: str, work: Path, docs: Path, executor: Any, quick: bool) -> CaseResult:
    path = STUDIES / CASES[key]["study"]
    study = parse_study(study_text(path, quick), source=path.name, base_dir=path.parent)
    out = work / f"case-{key}"
    t0 = time.perf_counter()
    study_run = run_study(study, out, executor, report=True)
    print(f"case {key}: paper study done in {time.perf_counter() - t0:.1f} s", flush=True)
    summary = json.loads((out / "summary.json").read_text())
    figures = docs / "figures" / "paper"
    figures.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / "figures" / "paths.png", figures / f"case-{key}-paths.png")
    plan = (
        ConvergencePlan(budgets=(6, 12), replicates=2, orders=(1, 2), reference_samples=60)
        if quick
        else (ConvergencePlan())
    )
    scenario = {"duration_s": 2.0} if quick else None
    t0 = time.perf_counter()
    convergence = run_convergence(path, work / f"case-{key}-convergence", executor, plan, scenario)
    print(f"case {key}: convergence study done in {time.perf_counter() - t0:.1f} s", flush=True)
    result = CaseResult(key, study_run, summary, convergence)
    result.choices = open_choice_table(study_run, quick)
    return result


#: Halving the step may move an open-choice row's final position by less than this [m] ...
STEP_TOLERANCE_M = 1e-3
#: ... or the step reaches this fraction of the study's.
MIN_STEP_FRACTION = 1.0 / 16.0


def scenario_dt(backend: Any, scenario: dict[str, Any]) -> float:
    """The integration step the backend resolves ``scenario`` to [s]."""
    value = backend.resolve_scenario(scenario)["dt_s"]
    if value == "auto":  # the rovers' default: the search starts from this step (docs/rover.md)
        return float(backend.auto_start_step())
    return float(value)


def open_choice_table(study_run: StudyRun, quick: bool) -> list[dict[str, Any]]:
    """Nominal-input Table IV quantities under each open modelling choice."""
    study = study_run.study
    rows = []
    for label, options, scenario_overrides, params in OPEN_CHOICES:
        merged = {**dict(study.backend_options), **options}
        backend = load_backend(study.backend, merged)
        scenario = {**dict(study.scenario), **scenario_overrides}
        if quick:
            scenario["duration_s"] = 2.0
        means = {name: p["mean"] for name, p in study.parameters.items() if "mean" in p}
        inputs = nominal_inputs(backend, 1, scenario).assign(
            {name: ("sample", [float(v)]) for name, v in {**means, **params}.items()}
        )
        # A choice that makes the dynamics stiffer or more sensitive can leave the study's step
        # unconverged: halve it until halving moves the final position by under 1 mm (down to a
        # sixteenth), and report the row at the step reached, with what the last halving changed.
        dt = scenario_dt(backend, scenario)
        coarse = backend.simulate(inputs, {**scenario, "dt_s": dt}).isel(sample=0, time=-1)
        while True:
            fine = backend.simulate(inputs, {**scenario, "dt_s": dt / 2.0}).isel(sample=0, time=-1)
            moved = math.hypot(float(fine["x"] - coarse["x"]), float(fine["y"] - coarse["y"]))
            # a run that did not reach the end (a rover marked stuck did: its numbers stand)
            failed = not all(math.isfinite(float(run["x"])) for run in (coarse, fine))
            smallest = dt / 2.0 < MIN_STEP_FRACTION * scenario_dt(backend, scenario)
            if failed or moved < STEP_TOLERANCE_M or smallest:  # a failed run: keep the last one that ran
                break
            dt, coarse = dt / 2.0, fine
        out = coarse
        row = {"choice": label, "status": str(out["status"].values), "dt_s": dt}
        row["step_change_mm"] = 1e3 * moved
        for var, _, _ in TABLE_IV_ROWS:
            da = out[var]
            row[var] = float(da.sel({WHEEL: WHEEL_NAME}) if WHEEL in da.dims else da)
        row["x"], row["y"] = float(out["x"]), float(out["y"])
        rows.append(row)
    return rows


# -- the document --------------------------------------------------------------------------------------


def fmt(value: float, digits: int = 3) -> str:
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}g}"


def table_iii(cases: list[CaseResult]) -> list[str]:
    lines = [
        "| method | runs | case A: ours [s] | case A: paper [s] | case B: ours [s] | case B: paper [s] |",
        "|---|---|---|---|---|---|",
    ]
    names = list(cases[0].summary["methods"])
    for name in names:
        cells = [name, str(cases[0].summary["methods"][name]["runs"])]
        for case in cases:
            m = case.summary["methods"][name]
            smc = case.summary["methods"]["smc"]
            speed = smc["simulation_time_s"] / m["simulation_time_s"]
            paper = TABLE_III[case.key][name]
            paper_speed = TABLE_III[case.key]["smc"] / paper
            cells += [f"{m['simulation_time_s']:.1f} (x{speed:.0f})", f"{paper:.1f} (x{paper_speed:.0f})"]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def table_iv(cases: list[CaseResult]) -> list[str]:
    lines = [
        "| quantity | method | case A: ours mean ± 2σ | case A: paper "
        "| case B: ours mean ± 2σ | case B: paper |",
        "|---|---|---|---|---|---|",
    ]
    for var, label, units in TABLE_IV_ROWS:
        for method in ("smc", "srsm"):
            cells = [f"{label} [{units}]" + (f" ({WHEEL_NAME})" if var.startswith("slip") else ""), method]
            for case in cases:
                final = case.summary["methods"][method]["final"][var]
                mean, std = final["mean"], final["std"]
                if isinstance(mean, dict):
                    mean, std = mean[WHEEL_NAME], std[WHEEL_NAME]
                pm, p2s = TABLE_IV[case.key][var]
                cells += [f"{mean:.3g} ± {2 * std:.2g}", f"{pm} ± {p2s}"]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def final_difference(case: CaseResult) -> dict[str, float]:
    """Distance between SRSM and SMC final mean positions, and two standard errors of the SMC mean."""
    smc, srsm = case.summary["methods"]["smc"]["final"], case.summary["methods"]["srsm"]["final"]
    dist = math.hypot(srsm["x"]["mean"] - smc["x"]["mean"], srsm["y"]["mean"] - smc["y"]["mean"])
    n = case.summary["methods"]["smc"]["runs"] - case.summary["methods"]["smc"]["failed_runs"]
    two_se = 2 * math.hypot(smc["x"]["std"], smc["y"]["std"]) / math.sqrt(n)
    return {"distance_m": dist, "two_se_m": two_se, "bound_m": max(0.003, two_se)}


def convergence_figure(cases: list[CaseResult], path: Path) -> None:
    panels = (
        ("mean_position_m", "error of final mean position [m]"),
        ("std_y_rel", "relative error of final std(y)"),
        ("semi_major_rel", "relative error of 95% semi-major axis"),
    )
    fig, axes = plt.subplots(len(cases), len(panels), figsize=(14, 4.2 * len(cases)), squeeze=False)
    for row, case in zip(axes, cases, strict=True):
        ds = case.convergence
        for ax, (q, label) in zip(row, panels, strict=True):
            for family in ds["family"].values:
                err = ds[q].sel(family=family)
                ok = np.isfinite(err.values)
                style = "o" if str(family).startswith("pce") else "o-"
                ax.loglog(ds["runs"].values[ok], np.maximum(err.values[ok], 1e-12), style, label=str(family))
            if q == "mean_position_m":
                ax.axhline(
                    ds.attrs["reference_standard_error_m"],
                    color="0.6",
                    ls=":",
                    label="sample-mean SE of the reference",
                )
            ax.set_xlabel("model runs")
            ax.set_ylabel(label)
            ax.set_title(CASES[case.key]["title"], fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
        row[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def sobol_figure(case: CaseResult, path: Path) -> None:
    result = case.study_run.methods["srsm"].result
    first, total = result.sobol_first(), result.sobol_total()
    outputs = [o for o in SOBOL_OUTPUTS if o in first]
    fig, axes = plt.subplots(1, len(outputs), figsize=(3.6 * len(outputs), 3.4), squeeze=False)
    for ax, name in zip(axes[0], outputs, strict=True):
        f, t = first[name], total[name]
        if WHEEL in f.dims:
            f, t = f.sel({WHEEL: WHEEL_NAME}), t.sel({WHEEL: WHEEL_NAME})
        for param in f["parameter"].values:
            line = ax.plot(f[TIME], f.sel(parameter=param), label=f"{param} first")[0]
            ax.plot(t[TIME], t.sel(parameter=param), ls="--", color=line.get_color(), label=f"{param} total")
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("time [s]")
        ax.set_title(name + (f" ({WHEEL_NAME})" if name.startswith("slip") else ""), fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel("Sobol index (SRSM, order 2)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(CASES[case.key]["title"], fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def final_sobol_rows(case: CaseResult) -> list[str]:
    sobol = case.summary["methods"]["srsm"].get("sobol", {})
    lines = []
    for name in SOBOL_OUTPUTS:
        if name not in sobol.get("first", {}):
            continue
        first, total = sobol["first"][name], sobol["total"][name]
        for param in first:
            f, t = first[param], total[param]
            if isinstance(f, dict):
                f, t = f.get(WHEEL_NAME), t.get(WHEEL_NAME)
            lines.append(f"| {case.key.upper()} | {name} | {param} | {fmt(f)} | {fmt(t)} |")
    return lines


def write_document(cases: list[CaseResult], docs: Path, elapsed_s: float, quick: bool) -> Path:
    figures = docs / "figures" / "paper"
    convergence_figure(cases, figures / "convergence.png")
    for case in cases:
        sobol_figure(case, figures / f"case-{case.key}-sobol.png")
    lines = [
        "# Reproducing the paper, and going past it",
        "",
        "Written by `make paper` (`paper/reproduce.py`) on "
        f"{time.strftime('%Y-%m-%d')} in {elapsed_s / 60:.1f} minutes on this 2-core machine; "
        "do not edit by hand."
        + (" **Quick mode: tiny studies, the numbers mean nothing.**" if quick else ""),
        "",
        "Studies: `studies/paper-case-a-lunar.toml` and `studies/paper-case-b-toyoura.toml` (Table I inputs,",
        "10 deg side slope, 0 deg steering, wheels at 0.3 rad/s, 60 s), backend `numpy-rover` with its",
        "default wheel–soil model `ishigami-wheel` (`docs/terramechanics.md`, `docs/rover.md`).",
        "",
        "## Table III: runs and computation time",
        "",
        "Our time is the summed compute time of the runs (independent of the executor); in brackets the",
        "speed-up against SMC. The paper's times are for its own simulator on a 1.66 GHz laptop.",
        "",
        *table_iii(cases),
        "",
        "Our batched numpy rover runs a whole Monte Carlo as one vectorised simulation, so the time per run",
        "falls with the batch size: the speed-up of SRSM over SMC is smaller than the ratio of run counts.",
        "The convergence study below is the fairer form of this table: the runs each method needs",
        "for equal accuracy.",
        "",
        "## Table IV: orientation and wheel slip at the end of the traverse",
        "",
        *table_iv(cases),
        "",
        "## Figs. 6 and 7: mean paths with 68% and 95% confidence ellipses",
        "",
    ]
    for case in cases:
        d = final_difference(case)
        verdict = "within" if d["distance_m"] <= d["bound_m"] else "**outside**"
        lines += [
            f"### {CASES[case.key]['title']} (Fig. {CASES[case.key]['figure']})",
            "",
            f"![paths, case {case.key.upper()}](figures/paper/case-{case.key}-paths.png)",
            "",
            f"SRSM vs SMC final mean position: {d['distance_m'] * 1000:.2f} mm apart (paper: "
            f"{FINAL_DIFFERENCE_M[case.key] * 1000:.0f} mm); two standard errors of the SMC mean are "
            f"{d['two_se_m'] * 1000:.2f} mm, so the difference is {verdict} the bound of "
            f"max(3 mm, 2 SE) = {d['bound_m'] * 1000:.2f} mm.",
            "",
        ]
    lines += [
        "## Convergence: error against a large Monte Carlo reference, by number of runs",
        "",
        "Each case: a reference of 2000 Monte Carlo runs; Monte Carlo and Latin hypercube at each budget",
        "with independent seeds (RMS error over the replicates); PCE of orders 1–4 on the SRSM design",
        "(2 × terms runs). The plain sample mean of the reference has a standard error of a few mm (the",
        "dotted line), larger than the errors being compared, so the reference values are those of an",
        "order-6 PCE regression on the same 2000 runs: for these smooth outputs its error is far smaller",
        "(its leave-one-out error is given per case, and its mean agrees with the plain sample mean",
        "within the sample's standard error).",
        "",
        "![convergence](figures/paper/convergence.png)",
        "",
    ]
    for case in cases:
        ds = case.convergence
        lines += [
            f"### {CASES[case.key]['title']}",
            "",
            f"Reference: {ds.attrs['reference_runs']} Monte Carlo runs (standard error of their sample mean "
            f"position {ds.attrs['reference_standard_error_m'] * 1000:.2f} mm), summarised by an order-"
            f"{ds.attrs['reference_order']} PCE with leave-one-out error "
            f"{ds.attrs['reference_loo_error']:.1e}; "
            f"its final mean position is {ds.attrs['reference_sample_vs_pce_m'] * 1000:.2f} mm from the "
            f"sample mean. {ds.attrs['replicates']} replicates per budget; {ds.attrs['total_runs']} runs "
            f"in all ({ds.attrs['failed_runs']} failed).",
            "",
            "| method | runs | mean position error [mm] | std(x) rel. error | std(y) rel. error |"
            " 95% semi-major rel. error | 95% semi-minor rel. error |",
            "|---|---|---|---|---|---|---|",
        ]
        for family in ds["family"].values:
            for n in ds["runs"].values:
                e = ds.sel(family=family, runs=n)
                if not np.isfinite(float(e["mean_position_m"])):
                    continue
                lines.append(
                    f"| {family} | {int(n)} | {float(e['mean_position_m']) * 1000:.3g} "
                    f"| {fmt(float(e['std_x_rel']))} "
                    f"| {fmt(float(e['std_y_rel']))} | {fmt(float(e['semi_major_rel']))} "
                    f"| {fmt(float(e['semi_minor_rel']))} |"
                )
        lines.append("")
        lines += convergence_verdict(case)
    lines += [
        "## Sensitivity: which parameter drives the lateral deviation",
        "",
        "First (solid) and total (dashed) Sobol indices over time from the order-2 SRSM expansion.",
        "",
    ]
    for case in cases:
        lines += [f"![Sobol indices, case {case.key.upper()}](figures/paper/case-{case.key}-sobol.png)", ""]
    lines += ["| case | output | parameter | first | total |", "|---|---|---|---|---|"]
    for case in cases:
        lines += final_sobol_rows(case)
    lines += ["", *discussion(cases)]
    path = docs / "paper-reproduction.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def convergence_verdict(case: CaseResult) -> list[str]:
    """Does PCE at 12 runs beat LHS at 100 runs on the final position's mean and std? Say it plainly."""
    ds = case.convergence
    out = []
    try:
        pce = ds.sel(family="pce order 2", runs=12)
        lhs = ds.sel(family="latin-hypercube", runs=100)
    except KeyError:
        return ["_The budgets needed for the PCE-vs-LHS verdict were not run (quick mode)._", ""]
    for q, label in (("mean_position_m", "mean position"), ("std_x_rel", "std(x)"), ("std_y_rel", "std(y)")):
        p, l_ = float(pce[q]), float(lhs[q])
        word = "beats" if p <= l_ else "does **not** beat"
        scale, unit = (1000.0, " mm") if q == "mean_position_m" else (1.0, " relative")
        out.append(
            f"- {label}: PCE order 2 at 12 runs ({fmt(p * scale)}{unit}) {word} LHS at 100 runs "
            f"({fmt(l_ * scale)}{unit})."
        )
    need = runs_needed(ds, "std_y_rel", 0.02, ["monte-carlo", "latin-hypercube"])
    most = int(ds["runs"].max())
    out.append(
        "- Runs needed for a 2% RMS error of std(y): "
        + ", ".join(f"{k}: {v if v is not None else f'> {most}'}" for k, v in need.items())
        + "."
    )
    out.append("")
    return out


def discussion(cases: list[CaseResult]) -> list[str]:
    lines = [
        "## Where our numbers differ from the paper's, and why",
        "",
        "The paper does not give everything its simulator needs. `docs/terramechanics.md` and",
        "`docs/rover.md` list every choice we made; the ones that move Table IV most are tested here by",
        "rerunning the nominal inputs (Table I means) with one choice changed at a time:",
        "",
        "| case | choice | roll [deg] | yaw [deg] | slip ratio (FL) | slip angle (FL) [deg] "
        "| final x [m] | final y [m] | dt [s] | halving dt moves it [mm] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        for row in case.choices:
            if not math.isfinite(row["x"]):
                failed = f"run failed: {row['status']}"
                lines.append(f"| {case.key.upper()} | {row['choice']} | {failed} | | | | | | | |")
                continue
            stuck = " (status: stuck)" if row["status"].startswith("stuck") else ""
            lines.append(
                f"| {case.key.upper()} | {row['choice']}{stuck} | {row['roll']:.3g} | {row['yaw']:.3g} | "
                f"{row['slip_ratio']:.3g} | {row['slip_angle']:.3g} | {row['x']:.3g} | {row['y']:.3g} | "
                f"{row['dt_s']:.4g} | {row['step_change_mm']:.2g} |"
            )
    lines += [
        "",
        "Each row is computed at the study's step (0.02 s) or, where halving that step moved the final",
        "position by a millimetre or more, at the step halved until it did not, down to a sixteenth",
        "(column dt); the last column is what the last halving changed. A choice that needs a finer step",
        "changes the dynamics' stiffness, and its row at 0.02 s would show the step's error, not the",
        "choice's effect. Where the last column is still over a millimetre the row has not converged at",
        "any step tried and shows a trend only: with the exit angle at zero the wheels spin at full slip",
        "and the rover slides backwards down the slope, a motion that stays sensitive to the step; such a",
        "run is marked `(status: stuck)`: it ran to the end, but its wheels made no headway.",
        "",
        "Notes:",
        "",
        "- Roll is set by the slope (10 deg) plus the difference in sinkage between the downhill and",
        "  uphill wheels; the paper's 13.3 deg on Toyoura sand implies much deeper downhill sinkage than",
        "  our model gives.",
        "- The paper's yaw of 9.58 deg on Toyoura sand means its rover turned uphill; ours stays close",
        "  to its heading because our rover is left-right symmetric in everything but the slope. A turn",
        "  needs an asymmetry the paper does not describe (wheel control, mass distribution, steering).",
        "- Slip angles: our model's lateral shear builds up only over the short contact patch",
        "  (k_y = 0.031 m is several times the patch length), so the side force needs a large slip angle",
        "  to hold the rover on the slope; the table above shows how bulldozing, slip-dependent moduli",
        "  and the density term change it.",
        "- Table I's lunar cohesion (8.0 kPa) is ten times the 0.8 kPa of the source model (JFR 2007);",
        "  we use the paper's number, as the study files say.",
        "",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--docs", type=Path, default=ROOT / "docs")
    parser.add_argument("--work", type=Path, default=ROOT / "out" / "paper")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--executor", default="process", choices=("serial", "process", "dask"))
    parser.add_argument("--quick", action="store_true", help="tiny studies, to test the pipeline")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    with make_executor(args.executor, workers=args.workers) as executor:
        cases = [run_case(key, args.work, args.docs, executor, args.quick) for key in CASES]
    path = write_document(cases, args.docs, time.perf_counter() - t0, args.quick)
    print(f"wrote {path} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
