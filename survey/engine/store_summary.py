"""What `survey run`, `survey status` and `survey verify` say of a store, as lines of
text: what a run did to it; its blocks, lease and results version; what verify found
damaged or intact, and what a repair left."""

from __future__ import annotations

import sys
from pathlib import Path

from survey.errors import StoreError, UnreadableStore

from .lock import StoreLock, describe_holder, read_lease
from .store.format import BLOCK_MEANINGS, RESULTS_VERSION, require_attrs, results_version
from .store.read import is_store_folder, read_block_status
from .store.verify import Damage, repair, verify

__all__ = ["damage_lines", "intact_line", "run_lines", "status_lines", "verify_lines"]

_SHOWN_BLOCKS = 50  # damaged blocks listed one a line; the rest counted


def status_lines(path) -> list[str]:
    """The status of store `path`: whether a run is active, the results version, the
    survey, the blocks by status and whether it is complete. UnreadableStore for a
    store that cannot be read."""
    try:
        status, attrs = read_block_status(path)
    except Exception as err:  # noqa: BLE001 - any unreadable store is bad input here
        raise UnreadableStore(
            f"STORE {path!r} cannot be read ({type(err).__name__}): expected a "
            f"gear-survey store; if it is one, `survey verify {path}` says what is damaged"
        ) from None
    require_attrs(path, attrs)
    lines = [_lease_line(path), _version_line(results_version(attrs))]
    names = BLOCK_MEANINGS.split()
    counts = {name: int((status == code).sum()) for code, name in enumerate(names)}
    lines.append(
        f"survey {attrs.get('spec_name')!r} ({attrs.get('method')}, system "
        f"{attrs.get('system')}, {attrs.get('stiffness_model')} stiffness)"
    )
    lines.append(
        f"points: {attrs.get('n_points'):,}; blocks: {status.size:,} total, "
        + ", ".join(f"{n:,} {name.replace('_', ' ')}" for name, n in counts.items())
    )
    complete = counts["done"] + counts["done_with_failed_points"]
    lines.append(
        "complete"
        if complete == status.size
        else f"incomplete: {status.size - complete:,} blocks to compute (re-run the same command)"
    )
    return lines


def _lease_line(path) -> str:
    lease = read_lease(path)
    if lease is not None and lease["active"]:
        return f"run active: {describe_holder(lease)}"
    if lease is not None:
        return (
            f"no run active: the lease of a run that ended badly ({describe_holder(lease)}) is "
            f"{lease['state']} ({lease['why']}); the next `survey run` takes it over"
        )
    return "no run active"


def _version_line(version) -> str:
    if version == RESULTS_VERSION:
        return f"results version {version}"
    return (
        f"results version {version} (this release computes {RESULTS_VERSION}: it cannot be "
        "resumed, only computed again with --overwrite)"
    )


def intact_line(damage: Damage) -> str:
    """What verify says of an undamaged store: finished, pending or unfinished."""
    version = f"results version {damage.results_version}" + (
        ""
        if damage.results_version == RESULTS_VERSION
        else f" (this release computes {RESULTS_VERSION}: only --overwrite continues it)"
    )
    if not damage.template_complete:
        return (
            "unfinished: the run that made it stopped before its template was written "
            f"({version}); `survey run` with the same spec starts it again"
        )
    pending = (
        f"; {damage.pending_blocks:,} blocks pending: `survey run` with the same spec resumes them"
        if damage.pending_blocks
        else ""
    )
    return f"intact: {damage.checked_blocks:,} finished blocks checked{pending}; {version}"


def damage_lines(damage: Damage) -> list[str]:
    """What verify found damaged, one line each (the first blocks, then a count)."""
    lines = [f"  damaged metadata: {n or 'root group'} (zarr.json does not parse)"
             for n in damage.metadata]  # fmt: skip
    lines += [f"  damaged array: {name}" for name in damage.arrays]
    lines += [f"  damaged array (written by every block): {n}" for n in damage.block_arrays]
    for block, reasons in sorted(damage.blocks.items())[:_SHOWN_BLOCKS]:
        lines.append(f"  block {block}: " + "; ".join(reasons))
    if len(damage.blocks) > _SHOWN_BLOCKS:
        lines.append(f"  ... {len(damage.blocks) - _SHOWN_BLOCKS:,} more damaged blocks")
    return lines


def verify_lines(path, repairing: bool = False) -> tuple[list[str], bool]:
    """(what `survey verify` says, whether the store is intact or repaired) of store
    `path`: every metadata file and every chunk of its finished blocks checked and,
    when `repairing`, under the store's lease (no run may write while it repairs),
    damaged metadata restored and damaged blocks marked pending. StoreError for a
    folder that is not a gear-survey store, StoreBusy while a run holds its lease."""
    if not is_store_folder(Path(path)):
        raise StoreError(f"STORE {path!r} is not a gear-survey store")
    if not repairing:
        return _verified(path, False)
    with StoreLock(path, log=sys.stderr, option="STORE"):
        return _verified(path, True)


def _verified(path, repairing: bool) -> tuple[list[str], bool]:
    damage = verify(path)
    lines = damage_lines(damage)
    if damage.ok:
        return [*lines, intact_line(damage)], True
    if not repairing:
        return [
            *lines,
            f"damaged: run `survey verify {path} --repair`, then `survey run` again",
        ], False
    left = repair(path, damage)
    if not left.ok:
        lines += damage_lines(left)
        return [
            *lines,
            "not repairable here: run `survey run SPEC --overwrite` to compute it again",
        ], False
    return [
        *lines,
        f"repaired: {left.pending_blocks - damage.pending_blocks:,} blocks marked "
        "pending; `survey run` with the same spec recomputes exactly those",
    ], True


def run_lines(summary, shown: int, reused: bool) -> list[str]:
    """What `survey run` says after its `shown` first failure messages: how many more
    the store keeps, the blocks computed, resumed (points reused when `reused`), failed
    and lost, the failed points, the time and where to look next."""
    lines = []
    if len(summary.messages) > shown:
        lines.append(f"  ... {len(summary.messages) - shown} more in the store's block_error")
    lines.append(
        f"{summary.computed_blocks:,} blocks computed, {summary.resumed_blocks:,} resumed, "
        + (f"{summary.reused_points:,} points reused, " if reused else "")
        + f"{summary.failed_blocks:,} failed, {summary.lost_blocks:,} lost; "
        f"{summary.store_failed_points:,} of {summary.n_points:,} points failed in the store; "
        f"{summary.seconds:.1f} s; store {summary.store}"
    )
    lines.append(
        f"next: survey report {summary.store}   (or xarray.open_zarr({str(summary.store)!r}))"
    )
    return lines
