"""Simulated seconds per CPU second at U0 = 2.8 m/s (preset sidlof2005) on the three inlets: the
error-controlled Dormand-Prince integrator (the default, numerics rtol) beside the former fixed RK4
step (rtol = 0, dt = 2e-5 s: issue 17's "today") in the same process, and the ratio against a
straightforward NumPy implementation of the fixed step.  Goals (issue 17): flow >= 5, cavity and
pressure >= 4 simulated s per CPU s.  The load average is printed with the figures (and is part
of the JSON that ``scripts/performance_report.py`` renders into its ``performance`` block).

    python benchmarks/bench_simulate.py [duration_s] [--json out.json] [--no-numpy]
"""
import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from numpy_reference import numpy_integrate
from phonation_sweep.physics.model import Model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.simulate import simulate

#: interleaved repetitions of the CPU-time comparison (best of)
REPEAT = 3
#: (name, overrides, U0 [m/s] or None, P_lung [Pa] or None, goal [simulated s per CPU s])
CASES = (("flow", {}, 2.8, None, 5.0),
         ("cavity", {"inlet": "cavity", "V_sub": 5e-5}, 2.8, None, 4.0),
         ("pressure", {"inlet": "pressure", "L_supra": 680.0}, None, 2400.0, 4.0))
FIXED, ADAPTIVE = "fixed RK4 (rtol = 0)", "Dormand-Prince (default)"


def _timed(model, U0, P_lung, T):
    """(run of T s, its CPU time [s]); a run that does not finish ok is never timed."""
    c0 = time.process_time()
    ds = simulate(model, U0, T, P_lung=P_lung) if P_lung is not None else simulate(model, U0, T)
    cpu = time.process_time() - c0
    if ds.attrs["status"] != "ok":
        raise SystemExit(f"status {ds.attrs['status']} ({ds.attrs['message']}): no timing")
    return ds, cpu


def measure_inlet(p, name, over, U0, P_lung, goal, T) -> dict:
    """One inlet's figures: simulated s per CPU s of both integrators (best of ``REPEAT``
    interleaved runs of T s), their ratio, the default's counts and the load around the runs."""
    models = {FIXED: Model.from_params(p.with_overrides({**over, "rtol": 0.0})),
              ADAPTIVE: Model.from_params(p.with_overrides(over))}
    for m in models.values():
        _timed(m, U0, P_lung, 0.01)                 # compile / load the cache
    load0 = os.getloadavg()[0]
    best, runs = {k: np.inf for k in models}, {}
    for _ in range(REPEAT):
        for k, m in models.items():
            runs[k], c = _timed(m, U0, P_lung, T)
            best[k] = min(best[k], c)
    a = runs[ADAPTIVE].attrs
    drive = f"P_lung = {P_lung:g} Pa" if P_lung is not None else f"U0 = {U0:g} m/s"
    return {"inlet": name, "drive": drive, "duration": T, "goal": goal, "rtol": float(a["param_rtol"]),
            "rate_fixed": T / best[FIXED], "rate_now": T / best[ADAPTIVE], "ratio": best[FIXED] / best[ADAPTIVE],
            "n_accepted": int(a["n_steps_accepted"]), "n_rejected": int(a["n_steps_rejected"]),
            "n_stiff": int(a["n_steps_stiff"]), "n_eval": int(a["n_rate_evaluations"]),
            "samples": int(runs[ADAPTIVE].sizes["time"]), "load": [load0, os.getloadavg()[0]]}


def line(r: dict) -> str:
    """The printed line of one inlet's figures."""
    met = "met" if r["rate_now"] >= r["goal"] else "NOT met"
    return (f"{r['inlet']:9s}: fixed RK4 {r['rate_fixed']:.2f} simulated s per CPU s; Dormand-Prince rtol = "
            f"{r['rtol']:g}: {r['rate_now']:.2f} ({r['ratio']:.2f}x; {r['n_accepted']} steps, {r['n_rejected']} "
            f"rejected, {r['n_stiff']} Rosenbrock-W, {r['n_eval']} rate evaluations, {r['samples']} samples); "
            f"goal >= {r['goal']:g}: {met}; load {r['load'][0]:.2f}-{r['load'][1]:.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("duration", nargs="?", type=float, default=1.0, help="simulated seconds per run")
    ap.add_argument("--json", default=None, help="write the figures to this JSON file")
    ap.add_argument("--no-numpy", action="store_true", help="skip the (slow) NumPy baseline")
    args = ap.parse_args(argv)
    T = args.duration
    p = get_preset("sidlof2005")
    print(f"load average at start: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); {T:g} s simulated per run, "
          f"best of {REPEAT} interleaved runs, CPU time of this process")
    rows = []
    for name, over, U0, P_lung, goal in CASES:
        rows.append(measure_inlet(p, name, over, U0, P_lung, goal, T))
        print(line(rows[-1]), flush=True)
    if not args.no_numpy:
        # the fixed steps, open glottis only, in plain NumPy (short stretch: it is slow)
        Tn = 0.01
        model = Model.from_params(p.with_overrides({"rtol": 0.0}))
        t0 = time.process_time()
        numpy_integrate(model, np.zeros(4), 2.8, Tn, p.numerics.dt)
        cpu_np = time.process_time() - t0
        _, cpu_nb = _timed(model, 2.8, None, Tn)
        print(f"numpy baseline of the fixed step: {Tn / cpu_np:.4f} simulated s per CPU s; compiled over the same "
              f"{Tn} s: {Tn / cpu_nb:.3f} ({cpu_np / cpu_nb:.1f}x)")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"inlets": rows, "cores": os.cpu_count()}, indent=1))


if __name__ == "__main__":
    main()
