"""docs/outputs.md, generated from the output schema (`survey/engine/outputs.py`): every
output variable of each method with its units, display unit, extra dimensions,
duty-cycle rule and definition (its long_name).

Regenerate: python -m survey.engine.outputs_reference > docs/outputs.md
"""

from __future__ import annotations

from .outputs import method_outputs, method_waveforms

METHOD_NAMES = ("modes", "perturbation", "timedomain", "static")

__all__ = ["outputs_markdown"]

_HEAD = """# Outputs

Generated from the output schema, `survey/engine/outputs.py` (`python -m
survey.engine.outputs_reference > docs/outputs.md`; a test keeps it current). Every
output has the grid axes as its dimensions, in spec order, then the extra dimensions
listed; its `units` and `long_name` attrs are the columns below. Stores hold SI
values; figures and reports show them in the display unit. With a `[duty_cycle]`,
each output also runs along `load_case`, and one with a duty-cycle rule is combined
into `duty_<output>` (docs/spec.md, Duty cycle). Waveforms (`history = true`) are
listed after the outputs. Definitions of the engineering quantities
(mesh force, K_v, K_gamma, DTE, mesh orders): docs/model.md. The variables beside
the outputs (the resolved gear system, point and block status): docs/store.md.
"""

_OPTIMISE = """
With `optimise` (docs/spec.md) a perturbation store holds `natural_frequency`,
`optimal_<amount>` [m] for each optimised relief amount (the exact optimum of the
objective), and for every peak output R above `optimal_<R>` [m] (R at that design)
and `unmodified_<R>` [m] (R with the optimised amounts 0).
"""


def outputs_markdown() -> str:
    lines = [_HEAD]
    for name in METHOD_NAMES:
        lines += [f"## `{name}`", ""]
        lines.append("| output | units | display | extra dims | duty cycle | definition |")
        lines.append("|---|---|---|---|---|---|")
        for out in method_outputs(name) + method_waveforms(name):
            dims = ", ".join(f"`{d}`" for d in out.extra_dims)
            kind = " (text)" if out.dtype == "str" else ""
            cells = [f"`{out.name}`", out.units + kind, out.display_unit, dims]
            cells += [(out.duty or "") if name == "timedomain" else "", out.long_name]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        if name == "perturbation":
            lines.append(_OPTIMISE)
    return "\n".join(lines).rstrip() + "\n"


if __name__ == "__main__":
    print(outputs_markdown(), end="")
