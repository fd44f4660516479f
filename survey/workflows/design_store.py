"""The design store (design.zarr): the robust objective with the recommendation in its
root attrs, written before the check; the check and refinement groups after it."""

from __future__ import annotations

import shutil
from pathlib import Path

import xarray as xr

from ..engine.store.format import RESULTS_VERSION, parse_json, results_version
from ..engine.store.read import read_attrs
from ..engine.store.write import set_attrs, version_refusal, write_dataset
from ..errors import StoreMismatch
from ..gears.schema import PARAMETERS
from ..spec.model import Spec
from .design_check import CHECK_GROUP
from .design_result import DESIGN_STORE, REFINE_GROUP, DesignResult

__all__ = [
    "clear",
    "design_is_stored",
    "objective_store",
    "write_check",
    "write_design",
    "write_recommendation",
]


def _prefix(mesh: str) -> str:
    """Name prefix of a gear's design attrs, as for the [design] keys ("" for the sun)."""
    return "" if mesh == "sun" else f"{mesh}_"


def objective_store(result: DesignResult) -> xr.Dataset:
    """The robust objective over the start grid and along each amount (design.zarr):
    attrs `recommended_*` (the recommendation, `worst` its perturbation worst case) and
    `optimum_*` (the perturbation optimum, `optimum_worst`); with nothing excited only
    attrs, `excited` 0 and no relief recommended."""
    r, p = result.robust, result.problem
    attrs = {
        "spec_text": result.spec.text,
        "spec_hash": result.spec.hash,
        "results_version": RESULTS_VERSION,
        "relief": p.table.relief,
        "excited": int(p.excited),
        "protected_modes": list(p.modes),
        "protected_mesh_orders": list(p.mesh_orders),
        "unexcited_modes": list(p.unexcited_modes),
        "skipped": [f"mode {m} order {o}: {why}" for m, o, why in p.skipped],
    }
    if r is None:
        return xr.Dataset(attrs=attrs)
    attrs.update(
        worst=result.recommended_worst,
        optimum_worst=r.worst,
        unmodified_worst=r.unmodified_worst,
        grid_worst=r.grid_worst,
    )
    for m in r.meshes:
        attrs[f"recommended_{m}_tpm_amount"] = result.recommended[f"{m}_tpm_amount"]
        attrs[f"recommended_{m}_tpm_start"] = result.recommended[f"{m}_tpm_start"]
        attrs[f"optimum_{m}_tpm_amount"] = r.amount[m]
        attrs[f"optimum_{m}_tpm_start"] = r.start[m]
        attrs[f"grid_{m}_tpm_amount"] = r.grid_amount.get(m, float("nan"))
        attrs[f"grid_{m}_tpm_start"] = r.grid_start.get(m, float("nan"))
        attrs[f"{_prefix(m)}amount_band"] = list(r.amount_band[m])
        attrs[f"{_prefix(m)}start_band"] = list(r.start_band[m])
        attrs[f"{_prefix(m)}relief_length"] = result.relief_length.get(m, float("nan"))
    starts = tuple(f"{m}_tpm_start" for m in r.meshes)
    data = {
        "worst_case": (
            starts,
            r.worst_by_start,
            {"units": "m", "long_name": "worst weighted objective, minimax amounts"},
        )
    }
    for m in r.meshes:
        data[f"minimax_{m}_tpm_amount"] = (
            starts,
            r.amounts[m],
            {"units": "m", "long_name": f"{m} relief amount minimising the worst case"},
        )
        data["worst_case_by_amount" if m == "sun" else f"worst_case_by_{m}_amount"] = (
            f"{m}_tpm_amount",
            r.curve_worst[m],
            {
                "units": "m",
                "long_name": f"worst weighted objective along the {m} amount at the "
                "recommended starts (the other amount at its best)",
            },
        )
    coords = {f"{m}_tpm_start": r.starts[m] for m in r.meshes}
    coords.update({f"{m}_tpm_amount": r.curve_amounts[m] for m in r.meshes})
    return xr.Dataset(
        data,
        coords={  # units and meaning as the parameter schema declares them
            name: (
                name,
                values,
                {"units": PARAMETERS[name].unit, "long_name": PARAMETERS[name].description},
            )
            for name, values in coords.items()
        },  # fmt: skip
        attrs=attrs,
    )


# Root attrs a design store gets first (`objective_store`), before any of its data.
_DESIGN_ATTRS = {"spec_text", "relief", "worst"}


def design_is_stored(store: Path, spec: Spec, overwrite: bool) -> bool:
    """Whether `store` holds this spec's design (kept, its check resumed). False when
    it must be written: absent, unfinished (no `spec_hash`, the attr written last) or
    `overwrite`; StoreMismatch when it holds another spec's design. Reads only."""
    attrs = read_attrs(store)
    if attrs is None:
        return False
    found = attrs.get("spec_hash")
    if found is None or overwrite:
        return False
    if found == spec.hash and results_version(attrs) != RESULTS_VERSION:
        # its check (time-domain sweeps) would resume from segments of other numbers
        raise StoreMismatch(version_refusal(f"--out {str(store.parent)!r}", attrs))
    if found != spec.hash:
        raise StoreMismatch(
            f"--out {str(store.parent)!r} holds the design of another spec (hash "
            f"{found[:12]}, this spec {spec.hash[:12]}): expected the same spec to resume "
            "its check, or --overwrite to replace it"
        )
    return True


def clear(folder: Path) -> None:
    """Remove what `survey design` wrote into `folder` (the store, design.md, figures);
    StoreMismatch, with nothing removed, when `design.zarr` is not a design store that
    gear-survey wrote (its root attrs hold the spec and the relief) or is a symlink."""
    store = folder / DESIGN_STORE
    if store.is_symlink() or store.exists():
        attrs = (parse_json(store / "zarr.json") or {}).get("attributes")
        if store.is_symlink() or not isinstance(attrs, dict) or not _DESIGN_ATTRS <= set(attrs):
            raise StoreMismatch(
                f"--out {str(folder)!r} holds {DESIGN_STORE!r}, which is "
                + ("a symbolic link" if store.is_symlink() else "not a design gear-survey wrote")
                + " (it is not deleted, even with --overwrite): expected a new --out folder"
            )
        shutil.rmtree(store)
    for path in [folder / "design.md", *folder.glob("design_*.png")]:
        path.unlink(missing_ok=True)


def write_design(result: DesignResult, store: Path) -> None:
    """The design store's root: the robust objective; `spec_hash` last, so that a
    store without it is an unfinished one."""
    data = objective_store(result)
    spec_hash = data.attrs.pop("spec_hash")
    write_dataset(data, store)
    set_attrs(store, {"spec_hash": spec_hash})


def write_recommendation(result: DesignResult, store: Path) -> None:
    """The root attrs of the recommendation after the time-domain judgement."""
    attrs = objective_store(result).attrs
    set_attrs(store, {k: v for k, v in attrs.items() if k != "spec_hash"})


def write_check(result: DesignResult, store: Path) -> None:
    """The recommendation after the time-domain judgement (root attrs), the checked
    designs (group `check`) and the refinement's evaluations (group `refine`)."""
    write_recommendation(result, store)
    stored = result.check.drop_attrs(deep=False)
    write_dataset(stored, store, CHECK_GROUP)
    write_dataset(result.refinement, store, REFINE_GROUP)
