"""The `survey` command: a thin layer over the engine (docs/cli.md).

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
from .engine.lock import StoreBusy, StoreLock, describe_holder, read_lease
from .engine.run import prepare, run_survey
from .engine.spec import SpecError, load_suite
from .engine.store import (
    BLOCK_MEANINGS,
    RESULTS_VERSION,
    StoreMismatch,
    read_block_status,
    results_version,
)

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
_PARTIAL_HELP = "analyse a store with pending points (labelled 'partial: n of m points')"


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
    parser.add_argument("--version", action="version", version=f"gear-survey {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="run or resume the survey of a spec (TOML)")
    run.add_argument("spec", help="survey spec, e.g. pipelines/quickstart.toml")
    run.add_argument("--store", help="zarr store path (default store/<name>.zarr)")
    run.add_argument(
        "--scheduler",
        default="auto",
        help="auto (default: in this process when predicted under 2 s of one core, else "
        "threads), threads (a pool of threads in this process, one per core), local (a "
        "local Dask cluster of processes), synchronous, tcp://HOST:PORT, slurm or pbs",
    )
    run.add_argument("--workers", type=int, help="worker processes, threads or jobs (default 2)")
    run.add_argument(
        "--overwrite", action="store_true", help="replace a store made from another spec"
    )
    run.add_argument(
        "--reuse",
        metavar="OLD_STORE",
        help="copy the points whose complete inputs equal done points of this earlier "
        "store; compute only the rest",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument(
        "--max-points",
        type=int,
        default=MAX_POINTS,
        help=f"refuse surveys with more design points (default {MAX_POINTS:,})",
    )
    run.add_argument(
        "--allow-large",
        action="store_true",
        help="run beyond the point limit and the free-disk estimate",
    )
    status = sub.add_parser("status", help="blocks and points done in a store")
    status.add_argument("store", help="zarr store path")
    verify = sub.add_parser(
        "verify", help="check every metadata file and every chunk of the finished blocks"
    )
    verify.add_argument("store", help="zarr store path")
    verify.add_argument(
        "--repair",
        action="store_true",
        help="restore damaged metadata and mark damaged blocks pending (then `survey run`)",
    )
    plot = sub.add_parser("plot", help="one figure of a store variable (PNG)")
    plot.add_argument("store", help="zarr store path")
    plot.add_argument("variable", help="output variable, e.g. sun_rotation_peak")
    plot.add_argument("--x", help="axis along the horizontal (default: the first long axis)")
    plot.add_argument("--y", help="second axis: a contour map over x and y")
    plot.add_argument("--hue", help="axis with one line per value")
    plot.add_argument(
        "--sel",
        action="append",
        default=[],
        metavar="AXIS=VALUE",
        help="fix an axis at its nearest value (SI), repeatable",
    )
    plot.add_argument("--out", help="PNG path (default: <store>.<variable>.png)")
    plot.add_argument("--partial", action="store_true", help=_PARTIAL_HELP)
    compare = sub.add_parser(
        "compare",
        help="STE and static deflection against a dynamic "
        "response over the same relief axis (twin-axes PNG, optima)",
    )
    compare.add_argument("static", help="store of a `static` survey")
    compare.add_argument("dynamic", help="store of a `perturbation` or `timedomain` survey")
    compare.add_argument("--axis", default="sun_tpm_amount", help="relief axis")
    compare.add_argument(
        "--variable",
        default="sun_rotation_peak",
        help="dynamic variable (a timedomain *_rms is maximised over mesh_frequency first)",
    )
    compare.add_argument("--out", help="PNG path (default: <dynamic store>.ste_vs_dynamic.png)")
    compare.add_argument("--partial", action="store_true", help=_PARTIAL_HELP)
    params = sub.add_parser(
        "parameters", help="every parameter: unit, default (or a system's value) and rule"
    )
    params.add_argument(
        "--system", help="a preset or system file (.toml): show the values it resolves to"
    )
    params.add_argument(
        "--markdown", action="store_true", help="the reference page (docs/parameters.md)"
    )
    design = sub.add_parser(
        "design",
        help="the robust relief of a spec's [design] table, checked in time domain",
        description="The robust relief of a spec's [design] table, then its time-domain "
        "judgement: each evaluated design (the refinement's, the unmodified gear, the "
        "neighbours) swept down through each protected resonance of (mode, mesh order) at "
        "both torque ends and amount tolerance ends, in chained segments, on --scheduler "
        "into the group evaluation/<k>/mode<N>_order<l> of <out>/design.zarr. Re-running "
        "the same command keeps a design store of the same spec and computes only the "
        "unfinished segments; a store of another spec is refused unless --overwrite.",
    )
    design.add_argument("spec", help="spec with a [design] table (docs/spec.md)")
    design.add_argument("--out", help="folder (default store/<name>.design)")
    design.add_argument(
        "--no-check", action="store_true", help="skip the time-domain check sweeps"
    )
    design.add_argument(
        "--scheduler",
        default="auto",
        help="where the check runs, as for `survey run` (default auto: in this process when "
        "predicted under 2 s of one core, else a local Dask cluster)",
    )
    design.add_argument(
        "--workers", type=int, help="worker processes, threads or jobs of the check (default 2)"
    )
    design.add_argument(
        "--overwrite", action="store_true", help="replace a design made from another spec"
    )
    design.add_argument("--no-progress", action="store_true", help="no progress bar")
    report = sub.add_parser("report", help="PNGs and a markdown summary of optima")
    report.add_argument("store", help="zarr store path")
    report.add_argument("--out", help="folder (default: <store>.report beside the store)")
    report.add_argument("--partial", action="store_true", help=_PARTIAL_HELP)
    return parser


def _plot(args) -> int:
    from .analysis.figures import plot_map, plot_response, plot_sweep, save
    from .analysis.report import DamagedStore, PartialStore, open_store

    try:
        ds = open_store(args.store, args.partial)
    except (FileNotFoundError, PartialStore, DamagedStore) as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.variable not in ds:
        print(
            f"survey: error: VARIABLE {args.variable!r} is not in the store: expected one of "
            f"{sorted(v for v in ds.data_vars if 'block' not in ds[v].dims)}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    selection = {}
    for item in args.sel:
        axis, _, value = item.partition("=")
        if axis not in ds.dims or not value:
            print(
                f"survey: error: --sel {item!r} is invalid: expected AXIS=VALUE with AXIS "
                f"one of {list(ds[args.variable].dims)}",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
        try:
            selection[axis] = float(value)
        except ValueError:
            print(
                f"survey: error: --sel {item!r} is invalid: expected a number (SI) after '='",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
    da = ds[args.variable].sel(selection, method="nearest") if selection else ds[args.variable]
    for name in (args.x, args.y, args.hue):
        if name is not None and name not in da.dims:
            print(
                f"survey: error: axis {name!r} is not a dimension of {args.variable!r}: "
                f"expected one of {list(da.dims)}",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
    x = args.x or next((d for d in da.dims if da.sizes[d] > 1 and d != args.hue), None)
    named = [(o, a) for o, a in (("--x", x), ("--y", args.y), ("--hue", args.hue)) if a]
    for i, (option, axis) in enumerate(named):
        other = next((o for o, a in named[:i] if a == axis), None)
        if other is not None:
            print(
                f"survey: error: {other} and {option} both name axis {axis!r}: expected "
                "distinct axes",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
    if x is None:
        print(
            f"survey: error: {args.variable!r} has no axis with more than one value: "
            "expected a survey with a grid axis to plot against",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    keep = [d for d in (x, args.y, args.hue) if d]
    if "mesh_frequency" in da.dims and "mesh_frequency" not in keep:
        # a sweep output drawn against another axis is its peak over the sweep (a
        # dynamic Harris map), never the sweep's first point
        long_name = "peak over the sweep of " + da.attrs.get("long_name", args.variable)
        da = da.max("mesh_frequency").assign_attrs(da.attrs, long_name=long_name)
    da = da.isel({d: 0 for d in da.dims if d not in keep})
    if (
        args.variable.endswith("_rms")
        and f"perturbation_{args.variable}" in ds
        and x == ("mesh_frequency")
    ):
        both = ds[[args.variable, f"perturbation_{args.variable}"]]
        both = both.sel(selection, method="nearest") if selection else both
        both = both.isel({d: 0 for d in both[args.variable].dims if d not in keep})
        fig = plot_sweep(both, args.variable, args.hue)
    elif args.y:
        fig = plot_map(da, x, args.y)
    else:
        fig = plot_response(da, x, args.hue)
    out = args.out or f"{str(args.store).rstrip('/')}.{args.variable}.png"
    save(fig, out)
    print(out)
    return EXIT_OK


def _compare(args) -> int:
    from .analysis.compare import ste_vs_dynamic
    from .analysis.figures import display, plot_ste_vs_dynamic, save
    from .analysis.report import DamagedStore, PartialStore, open_store

    try:
        static = open_store(args.static, args.partial)
        dynamic = open_store(args.dynamic, args.partial)
    except (FileNotFoundError, PartialStore, DamagedStore) as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    problems = [
        f"{label} store has no {name!r}"
        for label, ds, name in (
            ("static", static, "ste_rms"),
            ("dynamic", dynamic, args.variable),
            ("static", static, args.axis),
            ("dynamic", dynamic, args.axis),
        )
        if name not in ds.variables
    ]
    if problems:
        print(
            f"survey: error: {problems[0]}: expected a static store and a dynamic store "
            f"over --axis {args.axis!r}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    response = dynamic[args.variable]
    for sweep in ("mesh_frequency", "input_speed"):  # a sweep: its peak is the response
        if sweep in response.dims:
            response = response.max(sweep).assign_attrs(response.attrs)
    keep = {args.axis}
    static = static.isel({d: 0 for d in static.dims if d not in keep and d != "block"})
    response = response.isel({d: 0 for d in response.dims if d not in keep})
    table = ste_vs_dynamic(
        static, response.to_dataset(name=args.variable), args.axis, args.variable
    )
    for criterion in table.criterion.values:
        row = table.sel(criterion=criterion)
        amount, _ = display(row[f"optimal_{args.axis}"])
        print(
            f"{criterion:>24}: minimum at {args.axis} = {float(amount):.4g} "
            f"{'um' if static[args.axis].attrs.get('units') == 'm' else ''}"
        )
    out = args.out or f"{str(args.dynamic).rstrip('/')}.ste_vs_dynamic.png"
    save(plot_ste_vs_dynamic(static, response.rename(args.variable), args.axis), out)
    print(out)
    return EXIT_OK


def _report(args) -> int:
    from .analysis.report import DamagedStore, PartialStore, report

    try:
        out = report(args.store, args.out, args.partial)
    except (FileNotFoundError, PartialStore, DamagedStore) as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(out / "summary.md")
    return EXIT_OK


def _parameters(args) -> int:
    from .engine.reference import parameter_rows, parameters_markdown
    from .gears import ParameterError, SystemFileError, system_definition

    if args.markdown:
        print(parameters_markdown(), end="")
        return EXIT_OK
    quantities = None
    if args.system:
        try:
            quantities = system_definition(args.system).resolve().quantities
        except (SystemFileError, ParameterError) as err:
            print(f"survey: error: --system {args.system!r}: {err}", file=sys.stderr)
            return EXIT_BAD_INPUT
    rows = parameter_rows(quantities)
    header = {"name": "name", "unit": "unit", "value": "value" if args.system else "default"}
    header["rule"] = "rule"
    widths = {k: max(len(str(r[k])) for r in [header, *rows]) for k in ("name", "unit", "value")}
    for row in [header, *rows]:
        print("  ".join(str(row[k]).ljust(widths[k]) for k in widths) + "  " + row["rule"])
    return EXIT_OK


def _missing_store(path: str) -> bool:
    if Path(path).exists():
        return False
    print(
        f"survey: error: STORE {path!r} does not exist: expected a store written by `survey run`",
        file=sys.stderr,
    )
    return True


def _verify(args) -> int:
    from .engine.store import is_store_folder
    from .engine.verify import repair, verify

    if _missing_store(args.store):
        return EXIT_BAD_INPUT
    if not is_store_folder(Path(args.store)):
        print(f"survey: error: STORE {args.store!r} is not a gear-survey store", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.repair:  # under the store's lease: no run may write while it repairs
        try:
            with StoreLock(args.store, log=sys.stderr, option="STORE"):
                return _check(args, verify, repair)
        except StoreBusy as err:
            print(f"survey: error: {err}", file=sys.stderr)
            return EXIT_BAD_INPUT
    return _check(args, verify, repair)


def _check(args, verify, repair) -> int:
    damage = verify(args.store)
    _print_damage(damage)
    if damage.ok:
        print(_intact(damage))
        return EXIT_OK
    if not args.repair:
        print(f"damaged: run `survey verify {args.store} --repair`, then `survey run` again")
        return EXIT_FAILED
    left = repair(args.store, damage)
    if not left.ok:
        _print_damage(left)
        print("not repairable here: run `survey run SPEC --overwrite` to compute it again")
        return EXIT_FAILED
    print(
        f"repaired: {left.pending_blocks - damage.pending_blocks:,} blocks marked pending; "
        "`survey run` with the same spec recomputes exactly those"
    )
    return EXIT_OK


def _intact(damage) -> str:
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


def _print_damage(damage) -> None:
    for name in damage.metadata:
        print(f"  damaged metadata: {name or 'root group'} (zarr.json does not parse)")
    for name in damage.arrays:
        print(f"  damaged array: {name}")
    for name in damage.block_arrays:
        print(f"  damaged array (written by every block): {name}")
    for block, reasons in sorted(damage.blocks.items())[:50]:
        print(f"  block {block}: " + "; ".join(reasons))
    if len(damage.blocks) > 50:
        print(f"  ... {len(damage.blocks) - 50:,} more damaged blocks")


def _status(args) -> int:
    from .engine.storeread import require_attrs

    path = args.store
    if _missing_store(path):
        return EXIT_BAD_INPUT
    try:
        status, attrs = read_block_status(path)
    except Exception as err:  # noqa: BLE001 - any unreadable store is bad input here
        print(
            f"survey: error: STORE {path!r} cannot be read ({type(err).__name__}): expected a "
            f"gear-survey store; if it is one, `survey verify {path}` says what is damaged",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    require_attrs(path, attrs)
    lease = read_lease(path)
    if lease is not None and lease["active"]:
        print(f"run active: {describe_holder(lease)}")
    elif lease is not None:
        print(
            f"no run active: the lease of a run that ended badly ({describe_holder(lease)}) is "
            f"{lease['state']} ({lease['why']}); the next `survey run` takes it over"
        )
    else:
        print("no run active")
    version = results_version(attrs)
    print(
        f"results version {version}"
        + (
            ""
            if version == RESULTS_VERSION
            else f" (this release computes {RESULTS_VERSION}: it cannot be resumed, "
            "only computed again with --overwrite)"
        )
    )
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


def _reading(command, args, stores) -> int:
    """`command(args)`, with a store that breaks while it is read reported, not raised."""
    from .engine.storeread import UnreadableStore, reading

    try:
        with reading(*stores):
            return command(args)
    except UnreadableStore as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    readers = {"status": _status, "verify": _verify, "plot": _plot, "report": _report}
    if args.command in readers:
        return _reading(readers[args.command], args, [args.store])
    if args.command == "compare":
        return _reading(_compare, args, [args.static, args.dynamic])
    if args.command == "parameters":
        return _parameters(args)
    if args.command == "design":
        return _design(args)
    try:
        suite = load_suite(args.spec)
    except SpecError as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if suite:
        if args.reuse:
            print(
                "survey: error: --reuse does not apply to a suite: expected one spec",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
        if args.store:
            print(
                "survey: error: --store does not apply to a suite (each spec writes "
                "store/<name>.zarr): expected no --store",
                file=sys.stderr,
            )
            return EXIT_BAD_INPUT
        try:  # every spec and store is checked before the first one runs
            stores = {}
            for path in suite:
                spec, _, store, _ = prepare(
                    path, None, args.scheduler, args.workers, args.overwrite, _limits(args)
                )
                if store.resolve() in stores:
                    raise SpecError(
                        f"suite {args.spec!r}: {str(path)!r} and {str(stores[store.resolve()])!r} "
                        f"both write {str(store)!r} (name {spec.name!r}): expected distinct "
                        "names in a suite"
                    )
                stores[store.resolve()] = path
        except (SpecError, StoreMismatch) as err:
            print(f"survey: error: {err}", file=sys.stderr)
            return EXIT_BAD_INPUT
        codes = [_run(path, args) for path in suite]
        return max(codes)
    return _run(args.spec, args)


def _design(args) -> int:
    from .analysis.design import check_table, design, summary_table

    try:
        result = design(
            args.spec,
            out=args.out,
            check=False if args.no_check else None,
            workers=args.workers,
            scheduler=args.scheduler,
            overwrite=args.overwrite,
            progress=not args.no_progress,
        )
    except (SpecError, StoreMismatch, StoreBusy) as err:
        print(f"survey: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(summary_table(result))
    ok = True
    if result.check is not None:
        print()
        print(check_table(result.check))
        for run in result.check.attrs["runs"]:
            for message in run["messages"][:20]:
                print(f"  {message}", file=sys.stderr)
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


def _limits(args) -> SizeLimits:
    if args.max_points < 1:
        raise SpecError(f"--max-points {args.max_points!r} is invalid: expected an integer >= 1")
    return SizeLimits(max_points=args.max_points, allow_large=args.allow_large)


def _run(spec, args) -> int:
    try:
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
    except (SpecError, StoreMismatch, StoreBusy) as err:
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
        + (f"{summary.reused_points:,} points reused, " if args.reuse else "")
        + f"{summary.failed_blocks:,} failed, {summary.lost_blocks:,} lost; "
        f"{summary.store_failed_points:,} of {summary.n_points:,} points failed in the store; "
        f"{summary.seconds:.1f} s; store {summary.store}",
        file=sys.stderr,
    )
    print(
        f"next: survey report {summary.store}   (or xarray.open_zarr({str(summary.store)!r}))",
        file=sys.stderr,
    )
    return EXIT_OK if summary.ok else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
