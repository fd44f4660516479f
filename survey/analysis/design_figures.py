"""Figures of a relief design (`survey design`): the worst case over the start grid,
along each relieved amount at the recommended starts, and the time-domain check
sweeps."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from ..gears.schema import PARAMETERS
from ..gears.units import scale
from .figures import plt, save

__all__ = ["figures"]

# Display units of the schema: relief amounts and the responses (deflections, the output
# schema's um as well) in _UM, relief starts in _DEG; a value / UM is in _UM.
_UM = PARAMETERS["sun_tpm_amount"].display_unit
_DEG = PARAMETERS["sun_tpm_start"].display_unit
UM, DEG = 1 / scale("m", _UM), 1 / scale("rad", _DEG)


_TITLE_WIDTH = 72  # characters a line of a medium title holds on a 7 in wide figure


def _title(result, what: str) -> str:
    """`what` and the design's settings, wrapped to fit the figure's width."""
    p = result.problem
    pairs = ", ".join(f"{m} (order {o})" for m, o in p.targets)
    settings = (
        f"system {result.spec.system}, damping ratio {p.system.damping_ratio:g}, "
        f"relief {p.table.relief}, modes {pairs}, torques "
        f"{', '.join(f'{t:g}' for t in p.torques)} N m"
    )
    return "\n".join(
        textwrap.fill(line, _TITLE_WIDTH, break_long_words=False) for line in (what, settings)
    )


def _by_start(result, ax) -> None:
    """One relieved gear: the worst case and minimax amount along its starts; both: a
    map of the worst case over sun start x ring start."""
    r = result.robust
    ylabel = f"worst {result.problem.table.objective} [{_UM}]"
    if len(r.meshes) == 2:
        sun, ring = r.starts["sun"] / DEG, r.starts["ring"] / DEG
        mesh = ax.pcolormesh(ring, sun, r.worst_by_start / UM, shading="nearest", cmap="viridis")
        ax.figure.colorbar(mesh, ax=ax, label=ylabel)
        ax.plot(r.start["ring"] / DEG, r.start["sun"] / DEG, "o", color="w", mec="k",
                label="perturbation optimum")  # fmt: skip
        worse = r.worst_by_start > r.unmodified_worst
        if np.any(worse):  # starts whose best design is still worse than no relief
            rr, ss = np.meshgrid(ring, sun)
            ax.plot(rr[worse], ss[worse], "x", color="C3", ms=3,
                    label="worse than unmodified")  # fmt: skip
        ax.set_xlabel(f"ring relief start roll angle [{_DEG}]")
        ax.set_ylabel(f"sun relief start roll angle [{_DEG}]")
        ax.legend(fontsize="small")
        return
    (m,) = r.meshes
    ax.plot(r.starts[m] / DEG, r.worst_by_start / UM, color="C0",
            label="worst case at each start's minimax amount")  # fmt: skip
    ax.axhline(r.unmodified_worst / UM, color="k", ls="--", label="unmodified")
    worse = r.worst_by_start > r.unmodified_worst
    if np.any(worse):  # a start whose best design is still worse than no relief
        ax.plot(r.starts[m][worse] / DEG, r.worst_by_start[worse] / UM, "x", color="C3",
                label="worse than unmodified")  # fmt: skip
    ax.axvspan(*(np.array(r.start_band[m]) / DEG), color="C0", alpha=0.15, label="band")
    ax.plot(r.start[m] / DEG, r.worst / UM, "o", color="C0", label="perturbation optimum")
    rec = result.recommended
    if rec[f"{m}_tpm_amount"] != r.amount[m]:
        ax.plot(rec[f"{m}_tpm_start"] / DEG, result.recommended_worst / UM, "*", color="C2",
                ms=10, label="recommended (time-domain refined)")  # fmt: skip
    if np.isfinite(r.grid_worst):
        ax.plot(
            r.grid_start[m] / DEG,
            r.grid_worst / UM,
            "s",
            color="C3",
            mfc="none",
            label="best of equivalent grid",
        )
    ax.set_xlabel(f"{m} relief start roll angle [{_DEG}]")
    ax.set_ylabel(ylabel)
    twin = ax.twinx()
    twin.plot(r.starts[m] / DEG, r.amounts[m] / UM, color="C1", lw=0.8)
    twin.set_ylabel(f"minimax {m} relief amount [{_UM}]", color="C1")
    ax.legend(fontsize="small")


def _by_amount(result, ax) -> None:
    """The worst case along each relieved amount at the recommended starts (the other
    amount at its best), with its band."""
    r = result.robust
    for i, m in enumerate(r.meshes):
        other = " (other amount at its best)" if len(r.meshes) == 2 else ""
        ax.plot(r.curve_amounts[m] / UM, r.curve_worst[m] / UM, color=f"C{i}",
                label=f"{m} amount, start {r.start[m] / DEG:.3f} {_DEG}{other}")  # fmt: skip
        ax.axvspan(*(np.array(r.amount_band[m]) / UM), color=f"C{i}", alpha=0.15)
        ax.plot(r.amount[m] / UM, r.worst / UM, "o", color=f"C{i}")
    ax.axhline(r.unmodified_worst / UM, color="k", ls="--", label="unmodified")
    for i, m in enumerate(r.meshes):  # amounts whose worst case exceeds the unmodified gear's
        worse = r.curve_worst[m] > r.unmodified_worst
        if np.any(worse):
            label = "worse than unmodified" if i == 0 else None
            ax.plot(r.curve_amounts[m][worse] / UM, r.curve_worst[m][worse] / UM, ".",
                    color="C3", ms=2, label=label)  # fmt: skip
    rec = result.recommended
    for i, m in enumerate(r.meshes):
        if rec[f"{m}_tpm_amount"] != r.amount[m]:
            ax.axvline(rec[f"{m}_tpm_amount"] / UM, color=f"C{i}", ls=":",
                       label=f"recommended {m} amount (time-domain refined)")  # fmt: skip
    ax.set_xlabel(f"{' or '.join(r.meshes)} relief amount [{_UM}] (shaded: band)")
    ax.set_ylabel(f"worst {result.problem.table.objective} [{_UM}]")
    ax.legend(fontsize="small")


def _check(result, mode, order, ax) -> None:
    """The sweeps of each checked design through (mode, order), at its worst variant;
    a design worse than the unmodified gear is marked."""
    c = result.check
    unmodified = float(c["timedomain_worst"].sel(case="unmodified"))
    f = c["mesh_frequency"].sel(mode=mode, mesh_order=order)
    for i, case in enumerate(c["case"].values):
        curves = c["sun_rotation_order_amplitude"].sel(case=case, mode=mode, mesh_order=order)
        worst = curves.isel(variant=int(curves.max("point").fillna(-np.inf).argmax("variant")))
        marked = float(c["timedomain_worst"].sel(case=case)) > unmodified
        variant = str(worst["variant"].values)
        if all(float(c[f"{m}_tpm_amount"].sel(case=case)) == 0 for m in result.robust.meshes):
            variant = variant.split(",")[0]  # no relief, no amount tolerance: the torque
        label = f"{case} ({variant})" + (", WORSE THAN UNMODIFIED" if marked else "")
        ax.plot(f, worst / UM, color=f"C{i}", ls="--" if marked else "-", label=label)
        predicted = float(c["perturbation_order_peak"].sel(case=case, mode=mode,
                                                           mesh_order=order).max())  # fmt: skip
        ax.axhline(predicted / UM, color=f"C{i}", ls=":", lw=0.8)
    ax.set_xlabel("mesh frequency [Hz] (downward sweep)")
    ax.set_ylabel(f"sun rotation, mesh order {order} [{_UM}]")
    ax.legend(fontsize="x-small", title="worst variant; dotted: perturbation peak")


def figures(result, folder: Path) -> list[str]:
    """Write the design's PNGs into `folder`; returns their file names."""
    names = []
    drawings = [
        ("design_worst_by_start.png", _by_start, "worst case against the relief start"),
        ("design_worst_by_amount.png", _by_amount, "worst case against the relief amount"),
    ]
    if result.robust is None:
        return []  # nothing excited: no figures of numbers at round-off
    if result.check is not None:
        for mode, order in result.problem.targets:
            drawings.append(
                (
                    f"design_check_mode{mode}_order{order}.png",
                    lambda r, ax, m=mode, o=order: _check(r, m, o, ax),
                    f"time-domain check, mode {mode} at mesh order {order}",
                )
            )
    for name, draw, what in drawings:
        fig, ax = plt.subplots(figsize=(7.0, 4.4))
        draw(result, ax)
        ax.set_title(_title(result, what), fontsize="medium")
        ax.grid(alpha=0.3)
        save(fig, Path(folder) / name)
        names.append(name)
    return names
