"""The `survey` command: a thin layer over the workflows, the engine and the analysis
(docs/cli.md).

`survey --version` prints the package version.

Exit codes: 0 success, 1 a failure during the survey, 2 bad input (the
message names the key, the value and what was expected; nothing is written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .engine.guards import MAX_POINTS, SizeLimits
from .engine.run import run_survey
from .engine.schedulers import AUTO_SECONDS, DEFAULT_WORKERS, SCHEDULERS
from .errors import InputError, LockError, ReportError, SpecError, StoreError, SurveyError

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
# The one place an error becomes an exit code (the first class that matches); the
# message is printed as `survey: error: <message>`, never a traceback.
EXIT_CODES = (
    (InputError, EXIT_BAD_INPUT),  # a spec, parameter, drawing or system file (SystemFileError)
    (StoreError, EXIT_BAD_INPUT),  # a store of another spec, unreadable or damaged
    (LockError, EXIT_BAD_INPUT),  # another run holds the store's lease
    (ReportError, EXIT_BAD_INPUT),  # a store that cannot be analysed as asked (partial)
    (SurveyError, EXIT_BAD_INPUT),
)
_SHOWN_MESSAGES = 20  # failure messages printed; the store's block_error keeps them all


def _exit_code(command, *args) -> int:
    """`command(*args)`, with an error of the package printed and turned into its code."""
    try:
        return command(*args)
    except SurveyError as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return next(code for kind, code in EXIT_CODES if isinstance(err, kind))


def _limits(args) -> SizeLimits:
    if args.max_points < 1:
        raise SpecError(f"--max-points {args.max_points!r} is invalid: expected an integer >= 1")
    return SizeLimits(max_points=args.max_points, allow_large=args.allow_large)


def _print_messages(messages) -> None:
    for message in messages[:_SHOWN_MESSAGES]:
        print(f"  {message}", file=sys.stderr)


def _run_one(spec, args) -> int:
    from .engine.store_summary import run_lines

    summary = run_survey(
        spec,
        store=args.store,
        scheduler=args.scheduler,
        workers=args.workers,
        overwrite=args.overwrite,
        progress=not args.no_progress,
        limits=_limits(args),
        reuse=args.reuse,
    )
    _print_messages(summary.messages)
    print(*run_lines(summary, _SHOWN_MESSAGES, bool(args.reuse)), sep="\n", file=sys.stderr)
    return EXIT_OK if summary.ok else EXIT_FAILED


def _run(args) -> int:
    from .workflows.suite import run_suite

    codes = run_suite(
        args.spec,
        lambda path: _exit_code(_run_one, path, args),  # a failed spec: the next one runs
        args.store,
        args.reuse,
        args.scheduler,
        args.workers,
        args.overwrite,
        _limits(args),
    )
    return _run_one(args.spec, args) if codes is None else max(codes)


def _design(args) -> int:
    from .workflows.design import design
    from .workflows.design_report import check_table, summary_table

    result = design(
        args.spec,
        out=args.out,
        check=False if args.no_check else None,
        workers=args.workers,
        scheduler=args.scheduler,
        overwrite=args.overwrite,
        progress=not args.no_progress,
    )
    print(summary_table(result))
    ok = True
    if result.check is not None:
        print()
        print(check_table(result.check))
        for run in result.check.attrs["runs"]:
            _print_messages(run["messages"])
            print(
                f"check evaluation {run['evaluation']} mode {run['mode']} order "
                f"{run['mesh_order']}: {run['computed_blocks']:,} blocks computed, "
                f"{run['resumed_blocks']:,} resumed; {run['failed_points']:,} points failed "
                f"in the store; store {run['store']}",
                file=sys.stderr,
            )
            ok = ok and run["ok"]
    print(f"design written to {result.folder}/design.md", file=sys.stderr)
    return EXIT_OK if ok else EXIT_FAILED


def _status(args) -> int:
    from .engine.store_summary import status_lines

    print("\n".join(status_lines(args.store)))
    return EXIT_OK


def _verify(args) -> int:
    from .engine.store_summary import verify_lines

    lines, ok = verify_lines(args.store, args.repair)
    print("\n".join(lines))
    return EXIT_OK if ok else EXIT_FAILED


def _plot(args) -> int:
    from .analysis.figures import save
    from .analysis.plot import plot_variable
    from .engine.store.read import open_store

    ds = open_store(args.store, args.partial, whole=True)
    fig = plot_variable(ds, args.variable, args.x, args.y, args.hue, args.sel)
    out = args.out or f"{str(args.store).rstrip('/')}.{args.variable}.png"
    save(fig, out)
    print(out)
    return EXIT_OK


def _compare(args) -> int:
    from .analysis.compare import compare_stores
    from .analysis.figures import display, plot_ste_vs_dynamic, save
    from .engine.store.read import open_store

    static, dynamic = (
        open_store(s, args.partial, whole=True) for s in (args.static, args.dynamic)
    )
    static, response, table = compare_stores(static, dynamic, args.axis, args.variable)
    unit = "um" if static[args.axis].attrs.get("units") == "m" else ""
    for criterion in table.criterion.values:
        amount, _ = display(table.sel(criterion=criterion)[f"optimal_{args.axis}"])
        print(f"{criterion:>24}: minimum at {args.axis} = {float(amount):.4g} {unit}")
    out = args.out or f"{str(args.dynamic).rstrip('/')}.ste_vs_dynamic.png"
    save(plot_ste_vs_dynamic(static, response.rename(args.variable), args.axis), out)
    print(out)
    return EXIT_OK


def _report(args) -> int:
    from .analysis.report import report

    print(report(args.store, args.out, args.partial) / "summary.md")
    return EXIT_OK


def _parameters(args) -> int:
    from .engine.reference import parameters_listing, parameters_markdown
    from .gears import system_definition

    if args.markdown:
        print(parameters_markdown(), end="")
        return EXIT_OK
    quantities = None
    if args.system:
        try:
            quantities = system_definition(args.system).resolve().quantities
        except InputError as err:  # the option named before what the system file lacks
            raise InputError(f"--system {args.system!r}: {err}") from None
    print(parameters_listing(quantities), end="")
    return EXIT_OK


def _reading(args) -> int:
    """The command of `args` on its stores, each first checked to exist, with a store
    that breaks while it is read reported as UnreadableStore, not raised."""
    from .engine.store.read import reading

    stores = [getattr(args, name) for name in args.stores]
    for path in stores:
        if not Path(path).exists():
            raise StoreError(
                f"STORE {path!r} does not exist: expected a store written by `survey run`"
            )
    with reading(*stores):
        return args.handler(args)


_PARTIAL = ("--partial", {"action": "store_true",
                           "help": "analyse a store with pending points (labelled 'partial: n "
                           "of m points')"})  # fmt: skip
_STORE = ("store", {"help": "zarr store path"})
# Where surveys run, declared once for every command that runs them.
_RUNS = (
    ("--scheduler", {"default": "auto", "help": "where the surveys run: auto (default: in this "
                     f"process when predicted under {AUTO_SECONDS:g} s of one core, else a "
                     "pool of threads in this process, one per core; local is a Dask "
                     f"cluster of processes), {', '.join(s for s in SCHEDULERS if s != 'auto')} "
                     "or tcp://HOST:PORT"}),
    ("--workers", {"type": int, "help": "worker processes, threads or jobs (default "
                   f"{DEFAULT_WORKERS})"}),
    ("--overwrite", {"action": "store_true",
                     "help": "replace a store (or design) made from another spec"}),
    ("--no-progress", {"action": "store_true", "help": "no progress bar"}),
)  # fmt: skip
_DESIGN = (
    "The robust relief of a spec's [design] table, then its time-domain judgement: each "
    "evaluated design (the refinement's, the unmodified gear, the neighbours) swept down "
    "through each protected resonance of (mode, mesh order) at both torque ends and amount "
    "tolerance ends, in chained segments, on --scheduler into the group "
    "evaluation/<k>/mode<N>_order<l> of <out>/design.zarr. Re-running the same command "
    "keeps a design store of the same spec and computes only the unfinished segments; a "
    "store of another spec is refused unless --overwrite."
)
# The subcommands: (name, handler, the arguments naming stores it reads, help, parser
# keywords, the shared arguments it takes, its own arguments).
_COMMANDS = (
    ("run", _run, (), "run or resume the survey of a spec (TOML)", {}, _RUNS, (
        ("spec", {"help": "survey spec or suite, e.g. pipelines/quickstart.toml"}),
        ("--store", {"help": "zarr store path (default store/<name>.zarr)"}),
        ("--reuse", {"metavar": "OLD_STORE", "help": "copy the points whose complete inputs "
                     "equal done points of this earlier store; compute only the rest"}),
        ("--max-points", {"type": int, "default": MAX_POINTS, "help": "refuse surveys with "
                          f"more design points (default {MAX_POINTS:,})"}),
        ("--allow-large", {"action": "store_true",
                           "help": "run beyond the point limit and the free-disk estimate"}),
    )),
    ("status", _status, ("store",), "blocks and points done in a store", {}, (), (_STORE,)),
    ("verify", _verify, ("store",), "check every metadata file and every chunk of the "
     "finished blocks", {}, (), (_STORE, ("--repair", {"action": "store_true", "help":
     "restore damaged metadata and mark damaged blocks pending (then `survey run`)"}))),
    ("plot", _plot, ("store",), "one figure of a store variable (PNG)", {}, (), (
        _STORE,
        ("variable", {"help": "output variable, e.g. sun_rotation_peak"}),
        ("--x", {"help": "axis along the horizontal (default: the first long axis)"}),
        ("--y", {"help": "second axis: a contour map over x and y"}),
        ("--hue", {"help": "axis with one line per value"}),
        ("--sel", {"action": "append", "default": [], "metavar": "AXIS=VALUE",
                   "help": "fix an axis at its nearest value, in SI or with a unit "
                   "('sun_tpm_amount=15 um'), repeatable"}),
        ("--out", {"help": "PNG path (default: <store>.<variable>.png)"}),
        _PARTIAL,
    )),
    ("compare", _compare, ("static", "dynamic"), "STE and static deflection against a "
     "dynamic response over the same relief axis (twin-axes PNG, optima)", {}, (), (
        ("static", {"help": "store of a `static` survey"}),
        ("dynamic", {"help": "store of a `perturbation` or `timedomain` survey"}),
        ("--axis", {"default": "sun_tpm_amount", "help": "relief axis"}),
        ("--variable", {"default": "sun_rotation_peak", "help": "dynamic variable (a "
                        "timedomain *_rms is maximised over mesh_frequency first)"}),
        ("--out", {"help": "PNG path (default: <dynamic store>.ste_vs_dynamic.png)"}),
        _PARTIAL,
    )),
    ("parameters", _parameters, (), "every parameter: unit, default (or a system's value) "
     "and rule", {}, (), (
        ("--system", {"help": "a preset or system file (.toml): show the values it "
                      "resolves to"}),
        ("--markdown", {"action": "store_true",
                        "help": "the reference page (docs/parameters.md)"}),
    )),
    ("design", _design, (), "the robust relief of a spec's [design] table, checked in time "
     "domain", {"description": _DESIGN}, _RUNS, (
        ("spec", {"help": "spec with a [design] table (docs/spec.md)"}),
        ("--out", {"help": "folder (default store/<name>.design)"}),
        ("--no-check", {"action": "store_true", "help": "skip the time-domain check sweeps"}),
    )),
    ("report", _report, ("store",), "PNGs and a markdown summary of optima", {}, (), (
        _STORE,
        ("--out", {"help": "folder (default: <store>.report beside the store)"}),
        _PARTIAL,
    )),
)  # fmt: skip


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse exits 2 too; keep its message short and named
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"survey: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    """`survey` and its subcommands, from `_COMMANDS`."""
    parser = _Parser(
        prog="survey",
        description="Planetary-gear TPM vibration surveys "
        "(Bahk & Parker 2013) on a Dask task graph, results in zarr.",
    )
    parser.add_argument("--version", action="version", version=f"gear-survey {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    shared = _Parser(add_help=False)  # the parent of every command that runs surveys
    for flag, options in _RUNS:
        shared.add_argument(flag, **options)
    for name, handler, stores, what, keywords, runs, arguments in _COMMANDS:
        command = sub.add_parser(name, help=what, parents=[shared] if runs else [], **keywords)
        for flag, options in arguments:
            command.add_argument(flag, **options)
        command.set_defaults(handler=handler, stores=stores)
    return parser


def main(argv=None) -> int:
    """Run `survey` with arguments `argv` (default sys.argv); returns the exit code."""
    args = _parser().parse_args(argv)
    return _exit_code(_reading if args.stores else args.handler, args)


if __name__ == "__main__":
    sys.exit(main())
