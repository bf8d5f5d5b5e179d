"""Commands on parameter studies: run a sweep, plot maps and lines of its cube, export it."""
from __future__ import annotations

import contextlib
import sys

from .cluster_options import add_where_options, cluster_options, print_dashboard
from .common import UsageError, check_out_path, compile_note


def register_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="run a parameter study (TOML) and write its cube as netCDF")
    p.add_argument("study", help="study file, e.g. studies/default.toml")
    p.add_argument("--out", default=None, help="netCDF cube to write (default results/<study name>.nc); "
                   "a path ending in .zarr keeps the zarr store as the result (large grids)")
    add_where_options(p)
    p.add_argument("--keep-parts", action="store_true", help="keep the checkpoint store <out>.parts/ afterwards")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--force", action="store_true",
                   help="recompute every point even if the cube is up to date with the study")
    p.add_argument("--allow-large", action="store_true",
                   help="run a study of more than 10^7 points (refused otherwise)")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args) -> int:
    """The one rerun rule (sweeps/resume.py): resume, repair, reuse, or back up and replace."""
    from ..io.interrupts import quiet_after_interrupt
    from ..sweeps.lock import writer_lock
    from ..sweeps.resume import prepare_output
    from ..sweeps.size import check_size
    from ..sweeps.study import load_study
    from ..sweeps.sweep import is_zarr_result, run_sweep
    from ..sweeps.sweep_summary import stale_note, sweep_summary

    security = cluster_options(args)     # also --workers >= 1
    study = load_study(args.study)
    out = args.out or f"results/{study.name}.nc"
    check_out_path(out, "--out", directory_ok=is_zarr_result(out))
    check_size(study, out, args.allow_large)   # before anything is created
    note = stale_note(study, out)
    if note:
        print(note, file=sys.stderr)
    history = f"phonation-sweep sweep {args.study} --out {out}"
    with writer_lock(out, history):
        plan = prepare_output(study, out, force=args.force)
        if plan.up_to_date:
            print(f"{out}: up to date with {args.study} (spec {study.spec_hash}, same code, every checksum "
                  f"verified), reused; --force recomputes")
            print(f"{out}: {sweep_summary(out, checked=True)}")   # (just verified whole)
            return 0
        from ..solvers.threshold_search import _find_fast     # the flow inlet's compiled search

        compiling = compile_note(_find_fast)
        if compiling and not args.quiet:
            print(compiling, file=sys.stderr, flush=True)
        kwargs = dict(keep_parts=args.keep_parts, progress=not args.quiet, history=history,
                      allow_large=args.allow_large, redo=plan.redo)
        if args.serial:
            path = run_sweep(study, out, serial=True, **kwargs)
        elif args.scheduler:
            with quiet_after_interrupt():
                path = run_sweep(study, out, scheduler=args.scheduler, security=security, **kwargs)
        else:
            with quiet_after_interrupt(), _quiet_local_cluster(args.workers, args.dashboard) as client:
                path = run_sweep(study, out, client=client, **kwargs)   # workers never write: nothing to clean up
    print(f"{path}: {sweep_summary(path)}")
    return 0


@contextlib.contextmanager
def _quiet_local_cluster(workers: int, dashboard: str | None = None):
    """A dask LocalCluster, every listener on 127.0.0.1 and the dashboard only at ``dashboard``
    (then printed once), whose worker processes ignore Ctrl-C (they inherit SIGINT ignored), so
    an interrupt reaches only this process, which closes the cluster without worker tracebacks."""
    import logging

    from distributed import Client

    from ..io.interrupts import sigint_ignored
    from ..sweeps.cluster import local_cluster

    with sigint_ignored():
        cluster = local_cluster(workers, dashboard)
        client = Client(cluster, timeout="20s")
    if dashboard is not None:
        print_dashboard(cluster)
    stopping = False
    try:
        yield client
    except BaseException:
        # Ctrl-C (or a failure): stop the workers now.  They are this process's children, busy in
        # chunks whose results are discarded anyway (saved chunks are already in the store); left
        # running they would log heartbeat errors while the scheduler shuts down.  Whatever dask,
        # tornado or asyncio still log while the cluster closes is noise after an interrupt.
        stopping = True
        logging.disable(logging.CRITICAL)
        _kill_workers(cluster)
        raise
    finally:
        import io

        with sigint_ignored(), contextlib.redirect_stderr(io.StringIO() if stopping else sys.stderr):
            client.close()
            cluster.close()


def _kill_workers(cluster) -> None:
    """Kill the worker processes of our own LocalCluster, by pid (their nannies live in this process)."""
    import psutil   # a dependency of distributed

    for nanny in list(cluster.workers.values()):
        pid = getattr(nanny, "pid", None)
        if pid:
            try:
                psutil.Process(pid).kill()
            except psutil.Error:
                pass


def register_plot(sub) -> None:
    p = sub.add_parser("plot", help="figures from saved files")
    kinds = p.add_subparsers(dest="plot_kind", required=True)
    m = kinds.add_parser("map", help="stability map of a cube variable over two axes (PNG)")
    m.add_argument("cube", help="netCDF cube written by 'phonation-sweep sweep'")
    m.add_argument("--x", default=None, help="dimension on the horizontal axis (default: the second-to-last with 2+ values)")
    m.add_argument("--y", default=None, help="dimension on the vertical axis (default: the last with 2+ values)")
    m.add_argument("--var", default="U0_crit",
                   help="variable to map; 'auto' maps the cube's main variables (threshold, else run measures)")
    m.add_argument("--sel", action="append", metavar="NAME=VALUE",
                   help="fix another dimension (nearest value; SI or with unit, e.g. gap=0.25mm); "
                        "dimensions not given are taken at the preset's value if on the axis, else the first")
    m.add_argument("--out", default=None, help="PNG to write (default: <cube>_<var>_<x>_<y>.png)")
    m.set_defaults(func=_cmd_plot_map)
    ln = kinds.add_parser("line", help="a cube variable against one axis, one line per --hue value (PNG)")
    ln.add_argument("cube", help="netCDF cube written by 'phonation-sweep sweep'")
    ln.add_argument("--x", required=True, help="dimension on the horizontal axis")
    ln.add_argument("--var", required=True, help="numeric variable on the vertical axis, e.g. U0_crit or F0")
    ln.add_argument("--hue", default=None, help="dimension drawn as one line per value (default: a single line)")
    ln.add_argument("--sel", action="append", metavar="NAME=VALUE",
                    help="fix another dimension (nearest value; SI or with unit); others at their first value")
    ln.add_argument("--out", default=None, help="PNG to write (default: <cube>_<var>_vs_<x>[_by_<hue>].png)")
    ln.set_defaults(func=_cmd_plot_line)
    vr = kinds.add_parser("vrp", help="voice range profile of a study along the drive: SPL and F0 against "
                          "lung (or subglottal) pressure, and SPL against F0 (PNG)")
    vr.add_argument("cube", help="netCDF cube of a study with [nonlinear] runs along the drive and the measures "
                    "SPL and F0, e.g. 'phonation-sweep sweep studies/vrp.toml'")
    vr.add_argument("--hue", default=None, help="axis drawn as one curve per value (default: the first with 2+ values)")
    vr.add_argument("--sel", action="append", metavar="NAME=VALUE",
                    help="fix another axis (nearest value; SI or with unit); others at the study's base value")
    vr.add_argument("--out", default=None, help="PNG to write (default: <cube>_vrp[_by_<hue>].png)")
    vr.set_defaults(func=_cmd_plot_vrp)
    from .sensitivity_plots import register_sensitivity_plots
    register_sensitivity_plots(kinds)


def _cmd_plot_map(args) -> int:
    """One map (or with --var auto, one per main variable); axes not given are the first two with
    at least two values; a cube with only one such axis gets line plots instead."""
    from ..figures.line_plots import write_line
    from ..figures.maps import default_axes, is_categorical, main_variables, write_map
    from ..sweeps.verify import open_verified

    from pathlib import Path

    if args.out:
        check_out_path(args.out)
    if not Path(args.cube).exists():
        raise UsageError(f"cube {args.cube!r} does not exist (write it with 'phonation-sweep sweep')")
    if args.var == "dominant_parameter":      # derived from dU0_crit_d<name> (sensitivity_plots.py)
        from .sensitivity_plots import plot_dominant
        return plot_dominant(args)
    from ..sweeps.sweep import is_zarr_result
    from .sensitivity_plots import refuse_indices_file
    if not is_zarr_result(args.cube):   # an indices file is netCDF: refused before the checksum check
        refuse_indices_file(args.cube, None, "plot map")
    with open_verified(args.cube, "cube file") as ds:
        names = main_variables(ds) if args.var == "auto" else [args.var]
        if args.var == "auto" and len(default_axes(ds, names[0])) < 2:     # line plots: numbers only
            names = [v for v in names if not is_categorical(ds[v])]
        if args.var == "auto" and args.out:
            raise UsageError("--out cannot be used with --var auto (one PNG per variable)")
        plan = []
        for var in names:
            if var not in ds.data_vars:
                raise UsageError(f"--var {var!r} is not in the cube: variables are "
                                 f"{', '.join(str(v) for v in ds.data_vars)}")
            axes = default_axes(ds, var)[-2:]   # the last two, as a study lists them
            x = args.x or next((d for d in axes if d != args.y), None)
            y = args.y or next((d for d in axes[::-1] if d != x), None)
            plan.append((var, x, y))
    for var, x, y in plan:
        if y is None and args.x is None and args.y is None and x is not None:
            print(write_line(args.cube, x, var, sel=args.sel or [], out=args.out), "(one axis: a line plot)")
        elif x is None or y is None:
            raise UsageError(f"--var {var}: give --x and --y (the cube has no two axes with 2+ values)")
        else:
            print(write_map(args.cube, x, y, var, sel=args.sel or [], out=args.out))
    return 0


def _cmd_plot_line(args) -> int:
    from ..figures.line_plots import write_line

    if args.out:
        check_out_path(args.out)
    print(write_line(args.cube, args.x, args.var, args.hue, sel=args.sel or [], out=args.out))
    return 0


def _cmd_plot_vrp(args) -> int:
    from ..figures.vrp_plots import write_vrp

    if args.out:
        check_out_path(args.out)
    print(write_vrp(args.cube, args.hue, sel=args.sel or [], out=args.out))
    return 0


def register_export(sub) -> None:
    p = sub.add_parser("export", help="a cube as a tidy CSV table (one row per point, units in the header)")
    p.add_argument("cube", help="netCDF cube written by 'phonation-sweep sweep'")
    p.add_argument("--csv", required=True, metavar="FILE", help="CSV file to write")
    p.set_defaults(func=_cmd_export)


def _cmd_export(args) -> int:
    from ..sweeps.export import export_csv

    check_out_path(args.csv, "--csv")
    path, n = export_csv(args.cube, args.csv)
    print(f"{path}: {n} rows")
    return 0


def register_verify(sub) -> None:
    p = sub.add_parser("verify", help="check every chunk of a cube (.nc or .zarr) against its checksums "
                                      "(exit 0 intact, 1 damaged)")
    p.add_argument("cube", help="cube written by 'phonation-sweep sweep' (netCDF or .zarr)")
    p.set_defaults(func=_cmd_verify)


def _cmd_verify(args) -> int:
    """One line per damaged piece and a verdict; exit 0 if intact, 1 if damaged or unverifiable."""
    from pathlib import Path

    from ..sweeps.verify import CubeUnverifiable, repair_hint, verify_cube

    if not Path(args.cube).exists():
        raise UsageError(f"cube {args.cube!r} does not exist")
    try:
        damage = verify_cube(args.cube)
    except CubeUnverifiable as exc:
        print(f"{exc}", file=sys.stderr)
        return 1
    if not damage:
        print(f"{args.cube}: intact (every chunk of every variable, the message table and the coordinates "
              f"match their checksums)")
        return 0
    for d in damage:
        print(f"{args.cube}: {d.text()}")
    from ..sweeps.sweep import open_cube_attrs

    chunks = len({d.chunk for d in damage if d.chunk >= 0})
    print(f"{args.cube}: damaged ({len(damage)} piece{'s' * (len(damage) != 1)} in {chunks} chunk"
          f"{'s' * (chunks != 1)}): {repair_hint(args.cube, open_cube_attrs(args.cube).get('history', ''))}",
          file=sys.stderr)
    return 1
