"""Cost of the local sensitivities of every parameter against one threshold, in the same process.

For the default preset (flow inlet) and the cavity inlet: the wall time of find_threshold (the
default criticality = lyapunov, tol 1e-4 m/s, after warm-up) and of threshold_sensitivities at
its result for all parameters, central (the default) and forward differences; the ratio is the
number the issue's target (<= 3x one threshold) refers to.  Each is timed twice, best of n: on the
CPU-time clock of this process (``time.process_time``: what the work costs, the ratio quoted) and
on the wall clock (which, on a loaded machine, also counts the time the process waits for a core,
more of it for the longer task).  Beside it, the time spent assembling the perturbed models
(``physics.perturbed.perturbed_model`` at theta +- h and their steady pressures at rest in one call,
as the sensitivities build them, timed on its own).  Say the load (uptime) with it; ``--json`` prints the rows (``scripts/sensitivity_tables.py``
writes them into docs/sensitivity.md).  The ratios are for a parameter point whose models are
built already (warm: the perturbed geometries and structures in ``Model.from_params``' caches, as
from the second call on) and *cold* (caches emptied first, the threshold with its own model build:
the cost at a point not met before)."""
import json
import os
import sys
import time

from phonation_sweep.physics.model import Model
from phonation_sweep.physics.perturbed import complete_static_psub, perturbed_model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.sensitivity import threshold_sensitivities
from phonation_sweep.solvers.sensitivity_common import STENCILS, step_size
from phonation_sweep.solvers.threshold import find_threshold

from shared import clear_model_caches   # benchmarks/shared.py (the script's directory)

INLETS = (("flow", 30), ("cavity", 5))


def _best(fn, n, clock=time.process_time):
    """Best of n times [s] on ``clock`` (the least disturbed by other load)."""
    return _best_pair(fn, None, n, clock)[0]


def _best_pair(f, g, n, clock):
    """(best of n times of f, of g) [s] on ``clock``, the runs of f and g alternating so that a
    change of the machine's load falls on both alike."""
    out = ([], [])
    for _ in range(n):
        for fn, times in zip((f, g), out):
            if fn is not None:
                t0 = clock()
                fn()
                times.append(clock() - t0)
    return tuple(min(t) if t else None for t in out)


def _builds(model, names, difference):
    """Assemble every perturbed model the sensitivities of ``names`` take (the main stencil), as they
    do: the steady pressures at rest of all of them in one call (``complete_static_psub``)."""
    rel = 1e-4 if difference == "forward" else 1e-3
    pending = []
    for name in names:
        theta, h = float(model.params.get(name)), step_size(model.params, name, rel)
        for k in STENCILS[difference]:
            if k:
                try:
                    perturbed_model(model, name, theta + k * h, pending)
                except ValueError:      # out of range (R_supra = 0 - h): the sensitivities step the other way
                    pass
    complete_static_psub(pending)


def _cold(fn):
    """fn() with the channel geometry and structure caches of ``Model.from_params`` emptied first, as
    at a parameter point not met before (a study's next point, a first call): ``shared.clear_model_caches``,
    as the former method's point of the other benchmarks (``shared.reference_threshold``) starts."""
    clear_model_caches()
    fn()


def _largest_difference(sens, central) -> float:
    """The largest relative difference of dU0_crit, df_crit, dP_sub_crit from the central ones where
    |elasticity| > 0.01 (0 for the central differences themselves)."""
    return max((abs(sens[n][k] / e[k] - 1) for n, e in central.items() if abs(e["elasticity_U0_crit"]) > 0.01
                for k in ("dU0_crit", "df_crit", "dP_sub_crit")), default=0.0)


def measure(inlets=INLETS) -> dict:
    """{"load_before", "load_after", "rows": [{inlet, difference, threshold_s, sensitivities_s,
    builds_s, n_parameters, ratio, threshold_wall_s, sensitivities_wall_s, ratio_wall,
    max_rel_diff_from_central, threshold_cold_s, sensitivities_cold_s, ratio_cold}]} (best-of-n CPU
    times of this process, and wall times; *cold*: with the geometry and structure caches emptied,
    the threshold including its Model.from_params)."""
    load0 = os.getloadavg()[0]
    rows = []
    for inlet, n in inlets:
        model = Model.from_params(get_preset("sidlof2005").with_overrides({"inlet": inlet}))
        res = find_threshold(model)
        central = threshold_sensitivities(model, res)
        for diff in ("central", "forward"):
            sens = threshold_sensitivities(model, res, difference=diff)
            t = {c: _best_pair(lambda: find_threshold(model),
                               lambda: threshold_sensitivities(model, res, difference=diff), n, c)
                 for c in (time.process_time, time.perf_counter)}
            t_b = _best(lambda: _builds(model, list(sens), diff), n)
            cold = _best_pair(lambda: _cold(lambda: find_threshold(Model.from_params(model.params))),
                              lambda: _cold(lambda: threshold_sensitivities(model, res, difference=diff)), n,
                              time.process_time)
            (thr, sen), (thr_w, sen_w) = t[time.process_time], t[time.perf_counter]
            rows.append({"inlet": inlet, "difference": diff, "threshold_s": thr, "sensitivities_s": sen,
                         "builds_s": t_b, "n_parameters": len(sens), "ratio": sen / thr,
                         "threshold_wall_s": thr_w, "sensitivities_wall_s": sen_w, "ratio_wall": sen_w / thr_w,
                         "max_rel_diff_from_central": _largest_difference(sens, central),
                         "threshold_cold_s": cold[0], "sensitivities_cold_s": cold[1], "ratio_cold": cold[1] / cold[0]})
    return {"load_before": load0, "load_after": os.getloadavg()[0], "rows": rows}


def main():
    m = measure()
    if "--json" in sys.argv[1:]:
        print(json.dumps(m))
        return
    print(f"load average: {m['load_before']:.2f} before, {m['load_after']:.2f} after (1 min)")
    for r in m["rows"]:
        print(f"{r['inlet']:>6s} {r['difference']:>7s}: one threshold {r['threshold_s'] * 1e3:6.1f} ms CPU, sensitivities "
              f"of {r['n_parameters']} parameters {r['sensitivities_s'] * 1e3:6.1f} ms CPU = {r['ratio']:4.1f}x one "
              f"threshold (target <= 3x: {'met' if r['ratio'] <= 3 else 'NOT met'}; wall {r['ratio_wall']:4.1f}x); of it, "
              f"model assemblies {r['builds_s'] * 1e3:5.1f} ms ({r['builds_s'] / r['sensitivities_s']:.0%}); largest "
              f"difference from central {r['max_rel_diff_from_central']:.1%}; cold (caches emptied) "
              f"{r['threshold_cold_s'] * 1e3:.1f} ms against {r['sensitivities_cold_s'] * 1e3:.1f} ms = {r['ratio_cold']:.1f}x")


if __name__ == "__main__":
    main()
