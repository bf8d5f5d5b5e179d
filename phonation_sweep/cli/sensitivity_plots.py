"""Sensitivity figures from the command line: ``plot sensitivities`` (tornado at one point),
``plot screening`` (Morris / Sobol bars) and ``plot map CUBE --var dominant_parameter``."""
from __future__ import annotations

from ..physics.families import is_family
from .common import UsageError, check_out_path


def register_sensitivity_plots(kinds) -> None:
    """``plot sensitivities`` (tornado at one point) and ``plot screening`` (bars of an indices file)."""
    from .common import add_model_args
    t = kinds.add_parser("sensitivities", help="tornado chart of the threshold's elasticities at one parameter point (PNG)")
    add_model_args(t)
    t.add_argument("--names", default="all", help="comma-separated parameters (default: all that act with the inlet)")
    t.add_argument("--out", default="results/sensitivities.png", help="PNG to write")
    t.set_defaults(func=_cmd_plot_sensitivities)
    s = kinds.add_parser("screening", help="Morris mu* or Sobol S1/ST bars with confidence intervals (PNG)")
    s.add_argument("indices", help="netCDF written by 'phonation-sweep sensitivity'")
    s.add_argument("--out", default=None, help="PNG to write (default: <indices>.png)")
    s.set_defaults(func=_cmd_plot_screening)


def _cmd_plot_sensitivities(args) -> int:
    from ..figures.sensitivity_plots import write_tornado
    from ..solvers.threshold import find_threshold
    from .common import resolve_params

    from .common import check_sensitivity_names
    check_out_path(args.out)
    params = resolve_params(args)
    check_sensitivity_names(params, args.names, "--names")
    res = find_threshold(params, criticality="none", sensitivities=args.names)
    if not res.extra.get("sensitivities"):
        if res.status == "ok" and res.kind in ("flutter", "divergence"):    # a threshold whose derivatives failed
            raise UsageError(f"the {res.kind} threshold at this point has no sensitivities: {res.message}")
        raise UsageError(f"no threshold at this point ({res.status}: {res.message}): nothing to differentiate")
    if is_family(params):
        title = f"{params.name} ({params.family}): P_sub_crit = {res.P_sub_crit:.4g} Pa ({res.kind})"
    else:
        title = f"{params.name}, {params.airways.inlet} inlet: U0_crit = {res.U0_crit:.4g} m/s ({res.kind})"
    print(write_tornado(res.extra["sensitivities"], args.out, title))
    return 0


def _cmd_plot_screening(args) -> int:
    from pathlib import Path

    from ..figures.sensitivity_plots import write_screening
    from ..io.output import open_netcdf
    if not Path(args.indices).is_file():
        raise UsageError(f"{args.indices!r} does not exist (write it with 'phonation-sweep sensitivity')")
    if args.out:
        check_out_path(args.out)
    with open_netcdf(args.indices, "sensitivity file") as ds:
        if not is_indices_file(ds):
            what = "a sweep cube" if "status" in ds.data_vars or "U0_crit" in ds.data_vars else "not an indices file"
            raise UsageError(f"plot screening: {args.indices} is {what}, not the indices of 'phonation-sweep "
                             "sensitivity' (a netCDF with Morris mu*/Sobol S1, ST per output and parameter)"
                             + ("; draw a cube with 'plot map'" if what == "a sweep cube" else ""))
    print(write_screening(args.indices, args.out))


def is_indices_file(ds) -> bool:
    """Whether a dataset is the indices file of ``phonation-sweep sensitivity`` (its method attribute
    and the output x parameter layout), not a cube."""
    return (ds.attrs.get("method") in ("morris", "sobol") and "output" in ds.dims and "parameter" in ds.dims
            and ("mu_star" in ds.data_vars or "ST" in ds.data_vars))


def refuse_indices_file(path, ds, command: str) -> None:
    """UsageError where ``command`` (which draws a sweep cube) is given an indices file (``ds``
    its dataset, or None: opened here)."""
    if ds is None:
        from ..io.output import open_netcdf
        with open_netcdf(path, "cube file") as ds:
            return refuse_indices_file(path, ds, command)
    if is_indices_file(ds):
        raise UsageError(f"{command}: {path} is the indices file of a {ds.attrs['method']} screening "
                         f"('phonation-sweep sensitivity'), not a sweep cube: draw it with "
                         f"'phonation-sweep plot screening {path}'")


def plot_dominant(args) -> int:
    """``plot map CUBE --var dominant_parameter``: the cube's last two axes unless --x/--y."""
    from pathlib import Path

    from ..figures.sensitivity_plots import write_dominant_map
    from ..sweeps.sweep import is_zarr_result
    from ..sweeps.verify import open_verified   # checked against its checksums, netCDF or .zarr
    if not Path(args.cube).exists():
        raise UsageError(f"cube {args.cube!r} does not exist (write it with 'phonation-sweep sweep')")
    if not is_zarr_result(args.cube):   # an indices file is netCDF: refused before the checksum check
        refuse_indices_file(args.cube, None, "plot map")
    with open_verified(args.cube, "cube file") as ds:
        axes = [d for d in ds["U0_crit"].dims if ds.sizes[d] > 1] if "U0_crit" in ds else []
        from ..sweeps.sensitivity_columns import sensitivity_variables
        if not sensitivity_variables(list(ds.data_vars)):
            raise UsageError(f"--var dominant_parameter: {args.cube} has no dU0_crit_d<name> variables "
                             "(add [threshold] sensitivities = [...] to the study)")
    x = args.x or (axes[-2] if len(axes) >= 2 else None)
    y = args.y or (axes[-1] if axes else None)
    if x is None or y is None:
        raise UsageError("--var dominant_parameter: give --x and --y (the cube has no two axes with 2+ values)")
    print(write_dominant_map(args.cube, x, y, sel=args.sel or [], out=args.out))
    return 0
