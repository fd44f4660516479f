"""A suite: a TOML file holding only `suite = [spec paths]`, its surveys run in order,
each into its own store/<name>.zarr (docs/cli.md)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..engine.guards import SizeLimits
from ..engine.run import prepare
from ..errors import SpecError
from ..spec.model import load_suite

__all__ = ["check_suite", "run_suite"]


def check_suite(
    suite: str | Path,
    specs: list[Path],
    scheduler: str = "auto",
    workers: int | None = None,
    overwrite: bool = False,
    limits: SizeLimits | None = None,
) -> None:
    """Every check of `survey run` on every spec of `suite` and its store, before the
    first one runs; SpecError when two specs would write the same store."""
    stores = {}
    for path in specs:
        spec, _, store, _ = prepare(path, None, scheduler, workers, overwrite, limits)
        if store.resolve() in stores:
            raise SpecError(
                f"suite {str(suite)!r}: {str(path)!r} and {str(stores[store.resolve()])!r} "
                f"both write {str(store)!r} (name {spec.name!r}): expected distinct "
                "names in a suite"
            )
        stores[store.resolve()] = path


def run_suite(
    suite: str | Path,
    run: Callable[[Path], int],
    store=None,
    reuse=None,
    scheduler: str = "auto",
    workers: int | None = None,
    overwrite: bool = False,
    limits: SizeLimits | None = None,
) -> list[int] | None:
    """Run each spec of suite file `suite` in order with `run(spec path)` once all of
    them are checked (`check_suite`); their results in order, or None when `suite` is
    a single spec.

    A suite writes each spec's default store, so neither `store` nor `reuse` applies:
    SpecError when either is given, as for a bad suite or spec (nothing written).
    """
    specs = load_suite(suite)
    if specs is None:
        return None
    if reuse:
        raise SpecError("--reuse does not apply to a suite: expected one spec")
    if store:
        raise SpecError(
            "--store does not apply to a suite (each spec writes store/<name>.zarr): "
            "expected no --store"
        )
    check_suite(suite, specs, scheduler, workers, overwrite, limits)
    return [run(path) for path in specs]
