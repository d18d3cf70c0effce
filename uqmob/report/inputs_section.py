"""The report's section on inputs beyond ``[parameters]``: random fields and inputs given as draws.

For each random field (``[parameters.NAME] field = {...}``) its
:meth:`~uqmob.fields.RandomField.describe` line (kernel, modes, variance captured, eigen-solver),
and for each PCE method the Sobol total indices grouped per field (all modes of a field as one
group, :mod:`uqmob.fields.grouped`). For ``[parameters_from_samples]`` the file, the number of
draws, and how each method uses them. Nothing when the study has neither.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from uqmob.store import atomic_write


def grouped_table(study_run: Any) -> pd.DataFrame | None:
    """One row per (PCE method, output, group): the group's total Sobol index at the last step."""
    from uqmob.fields.grouped import GROUP, grouped_total_indices
    from uqmob.summary import final_value

    fields = getattr(study_run.study, "fields", None) or {}
    rows = []
    for name, run in study_run.methods.items():
        totals = grouped_total_indices(run.result, fields)
        if totals is None:
            continue
        for output in totals.data_vars:
            values = final_value(totals[output].transpose(GROUP, ...))
            for group, value in values.items():
                rows.append(
                    {
                        "method": name,
                        "output": str(output),
                        "group": group + (" (field)" if group in fields else ""),
                        "total index": value if not isinstance(value, dict) else str(value),
                    }
                )
    return pd.DataFrame(rows) if rows else None


def section_lines(study_run: Any, out: Path, tables_dir: str) -> list[str]:
    """The section's markdown lines (empty without fields or drawn inputs)."""
    study = study_run.study
    fields = getattr(study, "fields", None) or {}
    samples = getattr(study, "samples", None)
    if not fields and samples is None:
        return []
    lines = ["## Random fields and inputs given as draws", ""]
    for name, described in fields.items():
        lines += [
            f"- field {described['describe']}; modes `{name}_mode_1` ... `{name}_mode_{described['n_modes']}`"
        ]
    if samples is not None:
        lines += [f"- {samples.describe()}"]
        lines += [
            "- Sobol indices of drawn inputs are those of their independent standard variables (the Nataf "
            "transform of the fitted copula, in the order of the inputs), not of the dependent inputs"
        ]
    lines += [""]
    table = grouped_table(study_run) if fields else None
    if table is not None:
        csv = out / tables_dir / "sobol_grouped.csv"
        atomic_write(csv, lambda tmp: table.to_csv(tmp, index=False))
        from uqmob.report.markdown import markdown_table

        lines += [
            "### Sobol total indices grouped per field",
            "",
            markdown_table(table),
            "",
            "Each field's KL modes as one group: the share of the variance in every expansion term that "
            "touches one of them (not the sum of the modes' own totals). "
            f"(CSV: `{tables_dir}/{csv.name}`)",
            "",
        ]
    return lines


__all__ = ["grouped_table", "section_lines"]
