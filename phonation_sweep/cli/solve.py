"""Commands that run a solver on one parameter set: simulate, threshold, root locus, orbits."""
from __future__ import annotations

import argparse
import numpy as np

from ..physics.families import SEED_FAMILY, family_of, is_family
from ..physics.params import U0_MEANING
from .common import (UsageError, _jsonable, add_model_args, check_out_path, compile_note, print_json,
                     resolve_params)


def register_simulate(sub) -> None:
    p = sub.add_parser("simulate", help="nonlinear time integration, written as netCDF")
    add_model_args(p)
    p.add_argument("--U0", type=float, default=None,
                   help=f"{U0_MEANING} [m/s] (inlets flow and cavity; exactly one of --U0 / --P-lung)")
    p.add_argument("--U0-end", type=float, default=None, help="ramp U0 linearly to this value [m/s] (default: constant U0)")
    p.add_argument("--P-lung", type=float, default=None,
                   help="lung pressure [Pa] (inlet pressure: --set inlet=pressure)")
    p.add_argument("--P-lung-end", type=float, default=None, help="ramp P_lung linearly to this value [Pa] (default: constant P_lung)")
    p.add_argument("--duration", type=float, default=0.2, help="simulated time [s]")
    p.add_argument("--initial", default="rest", choices=("rest", "equilibrium"),
                   help="start at rest (flow switched on suddenly) or at the static equilibrium")
    p.add_argument("--perturbation", type=float, default=1e-6,
                   help="lift displacement added to the equilibrium start [m]")
    p.add_argument("--output-every", type=int, default=1, help="store every N-th time step")
    p.add_argument("--out", default="results/sim.nc", help="netCDF file to write (replaced if it exists)")
    p.add_argument("--figures", action="store_true", help="also write the seed's Fig. 4 and 5 as PNG")
    p.set_defaults(func=_cmd_simulate)


def _cmd_simulate(args) -> int:
    from ..io.output import write_run_atomic
    from ..solvers.simulate import simulate

    from pathlib import Path
    if Path(args.out).is_dir():
        raise UsageError(f"--out {args.out!r} is a directory: give a file name such as {args.out.rstrip('/')}/sim.nc")
    check_out_path(args.out)
    params = resolve_params(args)
    family = family_of(params)
    if family != SEED_FAMILY and (args.U0 is not None or args.U0_end is not None):
        raise UsageError(f"--U0 is not allowed with preset {args.preset} (family {family}): it is driven by the "
                         "subglottal pressure: give --P-lung [Pa] (= P_sub; default its parameter Ps)")
    inlet = params.airways.inlet if family == SEED_FAMILY else "pressure"
    if family == SEED_FAMILY and (args.U0 is None) == (args.P_lung is None):
        raise UsageError("give exactly one of --U0 [m/s] (inlet flow or cavity) and --P-lung [Pa] (inlet pressure)")
    if inlet == "pressure" and args.U0 is not None:
        raise UsageError(f"--U0 {args.U0:g} is not allowed with inlet = pressure: give --P-lung [Pa] "
                         "(or --set inlet=flow / cavity)")
    if inlet != "pressure" and args.P_lung is not None:
        raise UsageError(f"--P-lung {args.P_lung:g} is not allowed with inlet = {inlet}: it drives only "
                         "--set inlet=pressure (or give --U0 [m/s])")
    from ..solvers.adaptive import integrate_adaptive     # the error-controlled integrator

    model = params          # a family's parameters go to simulate as they are
    if family == SEED_FAMILY:      # bad input is refused before the compile note
        from ..physics.model import Model
        from ..solvers.simulate import check_inputs
        model = Model.from_params(params)       # built once: simulate takes the model
        check_inputs(model, args.U0, args.duration, U0_end=args.U0_end,
                     initial=args.initial, perturbation=args.perturbation, output_every=args.output_every,
                     P_lung=args.P_lung, P_lung_end=args.P_lung_end)
    compiling = compile_note(integrate_adaptive)
    if compiling:
        import sys
        print(compiling, file=sys.stderr, flush=True)
    ds = simulate(model, args.U0, args.duration, U0_end=args.U0_end, initial=args.initial,
                  perturbation=args.perturbation, output_every=args.output_every, progress=True,
                  P_lung=args.P_lung, P_lung_end=args.P_lung_end)
    write_run_atomic(ds, args.out)
    why = f" ({ds.attrs['message']})" if ds.attrs.get("message") else ""
    status = ds.attrs["status"]
    if status == "ok":      # the run's validity (analysis/validity.py): an ok run outside it is out_of_validity
        from ..analysis.measures import vibration_measures
        from ..analysis.validity import reported_status
        v = vibration_measures(ds, praat=False)["validity"]   # validity reads no Praat measure
        status = reported_status(status, v)
        failed = [k for k, c in v["checks"].items() if not c["ok"]]
        if failed:
            why = f" ({', '.join(failed)}; 'phonation-sweep measures {args.out}' gives the reasons)"
    print(f"{args.out}: status {status}{why}, {ds.sizes['time']} samples, {int(ds.attrs['n_impacts'])} impacts")
    if args.figures:
        from pathlib import Path

        from ..figures.plots import vibration_figures
        for path in vibration_figures(ds, Path(args.out).with_suffix("")):
            print(path)
    return 0 if ds.attrs["status"] == "ok" else 1


def register_threshold(sub) -> None:
    p = sub.add_parser("threshold", help="phonation threshold from the linearised model")
    add_model_args(p)
    p.add_argument("--U0-min", type=float, default=0.01, help="lower end of the search [m/s]")
    p.add_argument("--U0-max", type=float, default=10.0, help="upper end of the search [m/s]")
    p.add_argument("--P-lung-min", type=float, default=10.0,
                   help="lower end of the lung-pressure search [Pa] (inlet pressure)")
    p.add_argument("--P-lung-max", type=float, default=3000.0,
                   help="upper end of the lung-pressure search [Pa] (inlet pressure)")
    p.add_argument("--tol", type=float, default=1e-4,
                   help="bisection tolerance on U0 [m/s] (on P_lung: 100 x tol Pa)")
    p.add_argument("--criticality", default="lyapunov", choices=("lyapunov", "ramp", "none"),
                   help="how to decide super/subcritical onset (lyapunov: first Lyapunov coefficient)")
    p.add_argument("--sensitivities", nargs="?", const="all", default=None, metavar="NAME,...",
                   help="also the local sensitivities dU0_crit/dtheta, df_crit, dP_sub_crit and elasticities "
                        "(implicit differentiation): of the named parameters, or of all without a value; "
                        "for a model family's preset of P_sub_crit (dP_sub_crit, df_crit, elasticity_P_sub_crit)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_threshold)


def _cmd_threshold(args) -> int:
    from ..solvers.threshold import find_threshold

    params = resolve_params(args)
    from .common import check_sensitivity_names
    check_sensitivity_names(params, args.sensitivities, "--sensitivities")
    res = find_threshold(params, U0_range=(args.U0_min, args.U0_max), tol=args.tol,
                         criticality=args.criticality, P_lung_range=(args.P_lung_min, args.P_lung_max),
                         sensitivities=args.sensitivities)
    family = is_family(params)
    if family:        # P_sub_crit and its own range P_sub_range: no U0 or airways fields
        from ..solvers.family_threshold import family_threshold_dict
        d = family_threshold_dict(res)
    else:
        d = res.to_dict()
    if "sensitivities" in d["extra"]:
        d["sensitivities"] = d["extra"].pop("sensitivities")
    if not family and params.airways.inlet != "pressure":
        d.pop("P_lung_crit", None)
    if args.json:
        print_json(d)
    else:
        units = {"U0_crit": "m/s", "f_crit": "Hz", "P_sub_crit": "Pa", "P_lung_crit": "Pa",
                 "lyapunov": "1/s (scaled, sign only)",
                 "U0_onset": "m/s", "U0_offset": "m/s", "U0_range": "m/s", "V_eq": "[rad, m]", "P_sub_range": "Pa"}
        for k, v in d.items():
            if k == "sensitivities":
                from .sensitivity import print_sensitivity_table
                failed = res.status == "ok" and res.kind in ("flutter", "divergence")
                print_sensitivity_table(v, "failed: see message" if failed else "no threshold")
                continue
            if k == "extra":
                for kk in ("amplitude_ratio_w2_w1", "phase_lag_w2_behind_w1_deg", "U0_offset_below",
                           "P_onset", "P_offset"):
                    if kk in v:
                        print(f"{kk:>28s}  {v[kk]:.4g}  {'Pa' if kk.startswith('P_') else ''}".rstrip())
                if "branch" in v:
                    print(f"{'branch':>28s}  {v['branch']}")
                continue
            if isinstance(v, (list, tuple)) and v and all(isinstance(x, float) and np.isnan(x) for x in v):
                continue      # a range that does not apply (P_lung_range of the flow inlet)
            if isinstance(v, float) and np.isnan(v):
                print(f"{k:>28s}  —")     # not applicable or not found (the message says why)
                continue
            text = f"{v:.6g}" if isinstance(v, float) else str(_jsonable(v))
            print(f"{k:>28s}  {text}  {units.get(k, '')}".rstrip())
    return 0 if res.status != "failed" else 1


def register_locus(sub) -> None:
    p = sub.add_parser("locus", help="root locus and U0_crit against eta (PNG figures)")
    add_model_args(p)
    p.add_argument("--out", default="results/root_locus.png", help="root-locus PNG")
    p.add_argument("--eta-out", default="results/U0crit_vs_eta.png", help="U0_crit(eta) PNG")
    p.set_defaults(func=_cmd_locus)


def _cmd_locus(args) -> int:
    from ..physics.model import Model
    from ..figures.stability_plots import root_locus_figure, threshold_vs_eta_figure

    check_out_path(args.out)
    check_out_path(args.eta_out, "--eta-out")
    params = resolve_params(args)
    print(root_locus_figure(Model.from_params(params), args.out))
    print(threshold_vs_eta_figure(params, args.eta_out))
    return 0


def register_bifurcation(sub) -> None:
    p = sub.add_parser("bifurcation", help="continue the periodic orbits from the Hopf point (netCDF branch)")
    add_model_args(p)
    p.add_argument("--U0-min", type=float, default=0.3, help="lower end of the continuation [m/s]")
    p.add_argument("--U0-max", type=float, default=3.0, help="upper end of the continuation [m/s]")
    p.add_argument("--P-lung-min", type=float, default=None,
                   help="lower end of the continuation in P_lung [Pa] (inlet = pressure)")
    p.add_argument("--P-lung-max", type=float, default=None,
                   help="upper end of the continuation in P_lung [Pa] (inlet = pressure)")
    p.add_argument("--max-orbits", type=int, default=80, help="largest number of orbits per piece")
    p.add_argument("--out", required=True, help="netCDF file for the branch")
    p.add_argument("--json", action="store_true", help="print the special points as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_cmd_bifurcation)
    # 'plot bifurcation' joins the existing 'plot' command
    plot = sub.choices.get("plot")
    if plot is not None:
        kinds = next(a for a in plot._actions if isinstance(a, argparse._SubParsersAction))
        b = kinds.add_parser("bifurcation", help="amplitude and F0 of a branch against U0 (PNG)")
        b.add_argument("branch", help="netCDF branch written by 'phonation-sweep bifurcation'")
        b.add_argument("--out", default=None, help="PNG to write (default <branch>.png)")
        b.set_defaults(func=_cmd_plot_bifurcation)


def _cmd_bifurcation(args) -> int:
    from ..solvers.branch_output import branch_dataset, special_table
    from ..solvers.continuation import bifurcation_branch
    from ..physics.model import Model
    from ..solvers.orbits import OrbitProblem
    from ..io.output import write_netcdf_atomic
    from ..solvers.threshold import find_threshold

    lo, hi = args.U0_min, args.U0_max
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi <= 100):
        raise UsageError(f"--U0-min {lo:g} / --U0-max {hi:g} m/s is an empty or invalid range: "
                         "need 0 < U0_min < U0_max <= 100")
    if args.max_orbits < 3:
        raise UsageError(f"--max-orbits {args.max_orbits} is out of range: must be >= 3")
    params = resolve_params(args)
    model = Model.from_params(params)
    given_P = args.P_lung_min is not None or args.P_lung_max is not None
    if model.inlet == "pressure":   # continuation in the lung pressure
        from ..solvers.airways import P_LUNG_RANGE
        lo = P_LUNG_RANGE[0] if args.P_lung_min is None else args.P_lung_min
        hi = P_LUNG_RANGE[1] if args.P_lung_max is None else args.P_lung_max
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi <= 1e5):
            raise UsageError(f"--P-lung-min {lo:g} / --P-lung-max {hi:g} Pa is an empty or invalid range: "
                             "need 0 < P_lung_min < P_lung_max <= 1e5")
        th = find_threshold(model, P_lung_range=(lo, hi))
        prob, flags = OrbitProblem(model, param="P_lung"), f"--P-lung-min {lo} --P-lung-max {hi}"
    elif given_P:
        raise UsageError(f"--P-lung-min/--P-lung-max are not allowed with inlet = {model.inlet!r}: "
                         "they drive only inlet = pressure (give --U0-min/--U0-max)")
    else:
        th = find_threshold(model, U0_range=(lo, hi))
        prob, flags = OrbitProblem(model), f"--U0-min {lo} --U0-max {hi}"
    br = bifurcation_branch(prob, th, lo, hi, max_points=args.max_orbits, progress=not args.quiet)
    ds = branch_dataset(br, params, history=f"phonation-sweep bifurcation {flags}")
    write_netcdf_atomic(ds, args.out)
    sp = special_table(ds)
    if args.json:
        print_json({"out": str(args.out), "n_orbits": len(br.orbits), "message": br.message,
                    "special_points": sp})
    else:
        print(f"{args.out}: {len(br.orbits)} orbits ({br.message})")
        for d in sp:
            print(f"  {d['kind']:>16s}  {prob.param} = {d[prob.param]:.5g} {'Pa' if prob.param == 'P_lung' else 'm/s'}  F0 = {d['F0']:.5g} Hz  "
                  f"amplitude = {d['amplitude'] * 1e3:.4g} mm" + ("  (near the closure corner: unreliable)"
                                                             if d["near_corner"] else ""))
    return 0


def _cmd_plot_bifurcation(args) -> int:
    from ..figures.bifurcation_plots import write_bifurcation_figure

    print(write_bifurcation_figure(args.branch, args.out))
    return 0
