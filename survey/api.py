"""The Python interface: run a survey from a dict, TOML text or a spec file and get
the store back as an xarray Dataset (docs/python.md).

Every check of `survey run` applies: bad input raises SpecError, StoreMismatch or
StoreBusy with the message the command line prints, before anything is written; so do
arguments of the wrong type (`workers="2"`, `store=123`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import warnings
from pathlib import Path

from .engine.run import run_survey
from .engine.store.read import open_store as _open_store
from .errors import SpecError
from .spec.model import Spec, load_spec

__all__ = ["as_spec", "open_store", "run"]

_MAX_MESSAGES = 20  # in the summary attr; the store's block_error keeps them all


def as_spec(spec) -> Spec:
    """A Spec from a Spec, a dict, TOML text or the path of a spec file.

    A string holding a newline or an '=' is TOML text; any other string is a path.
    System files of a dict or text spec are relative to the working directory, those
    of a spec file relative to its folder.
    """
    if isinstance(spec, Spec):
        return spec
    if isinstance(spec, dict):
        return Spec.from_dict(spec)
    if isinstance(spec, str) and ("\n" in spec or "=" in spec):
        return Spec.from_toml(spec)
    if isinstance(spec, str | Path):
        return load_spec(spec)
    raise SpecError(
        f"spec {spec!r} is invalid: expected a dict, TOML text, a spec file path or a Spec"
    )


def open_store(path, partial: bool = False):
    """The store at `path` as an xarray Dataset (lazy, as `xarray.open_zarr` gives it).

    Raises FileNotFoundError for a missing store and PartialStore for one with pending
    points unless `partial` (then attrs["partial"] says how many are done); DamagedStore
    for a damaged one, at once or, for a chunk of values that does not match its
    block's checksum record, as that chunk is loaded.
    """
    return _open_store(path, partial)


def run(
    spec, store=None, scheduler=None, workers=None, overwrite=False, progress=True, reuse=None
):
    """Run (or resume) a survey and return its store as an xarray Dataset.

    Parameters
    ----------
    spec : dict, str or Path or Spec
        The survey (docs/spec.md): a dict with the keys of a spec file, TOML text or
        the path of a spec file.
    store : str or Path, optional
        Store path (default store/<name>.zarr in the working directory).
    scheduler : str, optional
        As `survey run --scheduler` (default "auto").
    workers : int, optional
        Worker processes, threads or jobs (default 2).
    overwrite : bool
        Replace a store made from another spec.
    progress : bool
        Show a progress bar (a widget in Jupyter).
    reuse : str or Path, optional
        An earlier store: its done points whose complete inputs equal points of this
        survey are copied, only the rest is computed (as `survey run --reuse`).

    Returns
    -------
    xarray.Dataset
        The store, lazily loaded. attrs["run_summary"] is this run's summary as JSON
        (blocks computed, resumed, failed, lost; failed points; seconds [s]; the first
        messages; "ok"). A survey with failed points warns (RuntimeWarning): they are
        NaN with `point_status` 2, as `survey run` exits 1.
    """
    for name, value in (("overwrite", overwrite), ("progress", progress)):
        if not isinstance(value, bool):
            raise SpecError(f"{name} = {value!r} is invalid: expected True or False")
    if reuse is not None and not isinstance(reuse, str | Path | os.PathLike):
        raise SpecError(f"reuse = {reuse!r} is invalid: expected the path of a store")
    summary = run_survey(
        as_spec(spec),
        store=store,
        scheduler=scheduler or "auto",
        workers=workers,
        overwrite=overwrite,
        progress=progress,
        reuse=reuse,
    )
    ds = _open_store(summary.store, partial=True)
    record = dataclasses.asdict(summary)
    record.update(store=str(summary.store), ok=summary.ok)
    record["messages"] = summary.messages[:_MAX_MESSAGES]
    ds.attrs["run_summary"] = json.dumps(record)
    if not summary.ok:
        warnings.warn(
            f"{summary.store_failed_points:,} of {summary.n_points:,} points failed and "
            f"{summary.store_unfinished_blocks:,} blocks are unfinished in {summary.store} "
            "(NaN, point_status 2; messages in block_error)",
            RuntimeWarning,
            stacklevel=2,
        )
    return ds
