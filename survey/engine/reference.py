"""The parameter reference, generated from the schema: the `survey parameters`
table (optionally with the values a system resolves to) and docs/parameters.md."""

from __future__ import annotations

import math

from ..gears.schema import DERIVED, PARAMETERS, REQUIRED, Parameter
from ..gears.units import scale

__all__ = ["ROLE_TITLES", "parameter_rows", "parameters_listing", "parameters_markdown"]

ROLE_TITLES = {
    "model": "Gear system (model)",
    "drawing": "Drawing data (systems are derived from it)",
    "derived": "Derived quantities (stored with the results, never inputs)",
    "method": "Survey method settings",
}


def _shown(p: Parameter, value, factor: float = 1.0) -> str:
    """`value` as text, numbers times `factor` (SI to the display unit)."""
    if value is None:
        return "none"
    if value in (DERIVED, REQUIRED):
        return str(value)
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, tuple | list):
        return "[" + ", ".join(f"{v * factor:.6g}" for v in value) + "]"
    if isinstance(value, float) and math.isnan(value):
        return "HPSTC" if p.name.endswith("_tpm_start") else "not known (not needed)"
    if isinstance(value, float):
        return f"{value * factor:.6g}"
    return str(value)


def parameter_rows(quantities: dict | None = None, display: bool = False) -> list[dict]:
    """One row per parameter: name, role, unit, value (resolved) or default, rule,
    description; with `display`, the unit and value in the schema's display unit (the
    rule stays in SI, as the schema states it)."""
    rows = []
    for name, p in PARAMETERS.items():
        if quantities is not None and p.role != "method":
            value = quantities.get(name, math.nan if p.kind == "float" else None)
        else:
            value = p.default
        unit = p.display_unit if display else p.unit
        rows.append(
            {
                "name": name,
                "role": p.role,
                "unit": unit,
                "value": _shown(p, value, scale(p.unit, unit) if p.kind in _NUMBERS else 1.0),
                "rule": p.rule,
                "description": p.description,
            }
        )
    return rows


_NUMBERS = ("float", "angles")  # kinds with a unit to convert (an int is a count)


def parameters_listing(quantities: dict | None = None) -> str:
    """`survey parameters`: every parameter's name, display unit, value (the system's,
    given `quantities`) or default in that unit, and rule, one line each."""
    rows = parameter_rows(quantities, display=True)
    header = {
        "name": "name",
        "unit": "unit",
        "value": "default" if quantities is None else "value",
    }
    header["rule"] = "rule (SI)"
    widths = {k: max(len(str(r[k])) for r in [header, *rows]) for k in ("name", "unit", "value")}
    lines = ["  ".join(str(row[k]).ljust(widths[k]) for k in widths) + "  " + row["rule"]
             for row in [header, *rows]]  # fmt: skip
    return "\n".join(lines) + "\n"


def parameters_markdown() -> str:
    """docs/parameters.md: every parameter of the schema, grouped by role."""
    lines = [
        "# Parameter reference",
        "",
        "Generated from the parameter schema (`survey/gears/schema.py`) by",
        "`survey parameters --markdown`; a test keeps it current. Every name works in a",
        "spec's `[parameters]` or `[grid]` (method settings and system parameters) and,",
        "for model and drawing parameters, in a system file. Units are SI; a value may",
        'also be a string with a unit, e.g. `"75 um"`, `"30 deg"`, `"1.13 kN*m"`. The',
        "display unit is the one `survey parameters`, the figures and the reports show.",
        "Default `derived`: derived from the drawing data unless stated; `required`: must",
        "be stated; `none`: only where the method needs it.",
    ]
    rows = parameter_rows()
    for role, title in ROLE_TITLES.items():
        lines += ["", f"## {title}", "", "| name | unit | display | default | rule | meaning |"]
        lines.append("|---|---|---|---|---|---|")
        for row in rows:
            if row["role"] == role:
                shown = PARAMETERS[row["name"]].display_unit
                cells = [f"`{row['name']}`", row["unit"], shown, row["value"], row["rule"]]
                cells.append(row["description"])
                lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines) + "\n"
