"""The `survey` command: a thin layer over the engine (SPEC section 2).

Exit codes: 0 success, 1 a failure during the survey, 2 bad input (the
message names the key, the value and what was expected; nothing is written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .engine.run import run_survey
from .engine.spec import SpecError
from .engine.store import BLOCK_MEANINGS, StoreMismatch, read_block_status

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse exits 2 too; keep its message short and named
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"survey: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="survey",
        description="Planetary-gear TPM vibration surveys "
        "(Bahk & Parker 2013) on a Dask task graph, results in zarr.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run or resume the survey of a spec (TOML)")
    run.add_argument("spec", help="survey spec, e.g. pipelines/quickstart.toml")
    run.add_argument("--store", help="zarr store path (default store/<name>.zarr)")
    run.add_argument(
        "--scheduler",
        default="local",
        help="local (default: local Dask cluster), threads, synchronous, "
        "tcp://HOST:PORT, slurm or pbs",
    )
    run.add_argument("--workers", type=int, help="worker processes, threads or jobs (default 2)")
    run.add_argument(
        "--overwrite", action="store_true", help="replace a store made from another spec"
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    status = sub.add_parser("status", help="blocks and points done in a store")
    status.add_argument("store", help="zarr store path")
    return parser


def _status(path: str) -> int:
    if not Path(path).exists():
        print(
            f"survey: error: STORE {path!r} does not exist: expected a store written by "
            "`survey run`",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    try:
        status, attrs = read_block_status(path)
    except Exception as err:  # noqa: BLE001 - any unreadable store is bad input here
        print(f"survey: error: STORE {path!r} is not a gear-survey store: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    names = BLOCK_MEANINGS.split()
    counts = {name: int((status == code).sum()) for code, name in enumerate(names)}
    print(
        f"survey {attrs.get('spec_name')!r} ({attrs.get('method')}, system "
        f"{attrs.get('system')}, {attrs.get('stiffness_model')} stiffness)"
    )
    print(
        f"points: {attrs.get('n_points'):,}; blocks: {status.size:,} total, "
        + ", ".join(f"{n:,} {name.replace('_', ' ')}" for name, n in counts.items())
    )
    complete = counts["done"] + counts["done_with_failed_points"]
    print(
        "complete"
        if complete == status.size
        else f"incomplete: {status.size - complete:,} blocks to compute (re-run the same command)"
    )
    return EXIT_OK


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "status":
        return _status(args.store)
    try:
        summary = run_survey(
            args.spec,
            store=args.store,
            scheduler=args.scheduler,
            workers=args.workers,
            overwrite=args.overwrite,
            progress=not args.no_progress,
        )
    except (SpecError, StoreMismatch) as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for message in summary.messages[:20]:
        print(f"  {message}", file=sys.stderr)
    if len(summary.messages) > 20:
        print(
            f"  ... {len(summary.messages) - 20} more in the store's block_error", file=sys.stderr
        )
    print(
        f"{summary.computed_blocks:,} blocks computed, {summary.resumed_blocks:,} resumed, "
        f"{summary.failed_blocks:,} failed, {summary.lost_blocks:,} lost; "
        f"{summary.store_failed_points:,} of {summary.n_points:,} points failed in the store; "
        f"{summary.seconds:.1f} s; store {summary.store}",
        file=sys.stderr,
    )
    return EXIT_OK if summary.ok else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
