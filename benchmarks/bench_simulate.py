"""Simulated seconds per wall-clock second at U0 = 2.8 m/s (preset sidlof2005, converged
resolution), and the ratio against a straightforward NumPy implementation of the same step run in
the same process.  Target: 1 s of phonation in at most 2 s of one core."""
import time

import numpy as np

from numpy_reference import numpy_integrate
from phonation_sweep.physics.model import Model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.simulate import simulate

#: interleaved repetitions of the CPU-time comparison
REPEAT = 3


def _timed(model, T):
    """(run of T s at U0 = 2.8 m/s, its wall time [s], its CPU time [s])."""
    t0, c0 = time.perf_counter(), time.process_time()
    ds = simulate(model, 2.8, T)
    return ds, time.perf_counter() - t0, time.process_time() - c0


def main():
    p = get_preset("sidlof2005")
    model = Model.from_params(p)
    simulate(model, 2.8, 0.01)                      # compile / load the cache
    T = 1.0
    ds, wall, cpu = _timed(model, T)
    print(f"compiled solver: {T:.2f} s simulated in {wall:.3f} s wall -> {T / wall:.2f} simulated s per wall s "
          f"({ds.attrs['n_impacts']} impacts, status {ds.attrs['status']}, dt = {p.numerics.dt:g} s, "
          f"{model.geometry.x.size} grid nodes)")
    # the same steps, open glottis only, in plain NumPy (short stretch: it is slow)
    Tn = 0.01
    t0 = time.perf_counter()
    numpy_integrate(model, np.zeros(4), 2.8, Tn, p.numerics.dt)
    wall_np = time.perf_counter() - t0
    t0 = time.perf_counter()
    simulate(model, 2.8, Tn)
    wall_nb = time.perf_counter() - t0
    print(f"numpy baseline: {Tn / wall_np:.4f} simulated s per wall s; compiled over the same {Tn} s: "
          f"{Tn / wall_nb:.3f}")
    print(f"speed ratio compiled / numpy: {wall_np / wall_nb:.1f}x")
    print(f"target 1 s of phonation in <= 2 s wall: {'met' if wall <= 2.0 else 'NOT met'} ({wall:.3f} s)")
    # the cavity inlet (V_sub = 50 cm^3): Q_in and P_sub are states; near closure, where the
    # relaxation time of Q_in is below the step, Rosenbrock-W steps (solvers/stiff_step.py);
    # ratio against the flow inlet above, in the same process
    cav = Model.from_params(p.with_overrides({"inlet": "cavity", "V_sub": 5e-5}))
    simulate(cav, 2.8, 0.01)
    dc, wall_c, cpu_c = _timed(cav, T)
    print(f"cavity inlet: {T:.2f} s simulated in {wall_c:.3f} s wall -> {T / wall_c:.2f} simulated s per wall s "
          f"({dc.attrs['n_impacts']} impacts, status {dc.attrs['status']}, g_min = {cav.params.airways.g_min:g} m); "
          f"cost relative to the flow inlet: {wall_c / wall:.2f}x")
    print(f"target >= 1 s of phonation per wall s (cavity): {'met' if wall_c <= T else 'NOT met'}")
    # on a shared machine the wall time includes waiting for a core; the process's CPU time is the
    # cost on one core (the solver is single-threaded).  Best of REPEAT interleaved runs of each inlet
    # (the first pair is the one above), and the former scheme (RK4 sub-steps of the relaxation time,
    # gap_fraction = 0) for comparison, at the former closure defaults (g_min = 2 um, continuum loss):
    # at today's g_min = 4 nm its sub-steps blow up
    old = Model.from_params(p.with_overrides({"inlet": "cavity", "V_sub": 5e-5, "gap_fraction": 0.0,
                                              "g_min": 2e-6, "mean_free_path": 0.0}))
    simulate(old, 2.8, 0.01)
    best = {"flow": cpu, "cavity": cpu_c, "cavity, RK4 sub-steps": np.inf}
    runs = {"flow": model, "cavity": cav, "cavity, RK4 sub-steps": old}
    for k in range(REPEAT):
        for name, m in runs.items():
            if k == 0 and name != "cavity, RK4 sub-steps":
                continue
            ds, _, c = _timed(m, T)
            if ds.attrs["status"] != "ok":
                raise SystemExit(f"{name}: status {ds.attrs['status']} ({ds.attrs['message']}): no timing")
            best[name] = min(best[name], c)
    cf, cc, co = best["flow"], best["cavity"], best["cavity, RK4 sub-steps"]
    print(f"CPU time of this process (best of {REPEAT}) for {T:.2f} s simulated: flow inlet {cf:.3f} s, cavity {cc:.3f} s "
          f"-> cavity {T / cc:.2f} simulated s per CPU s (ratio cavity / flow {cc / cf:.2f}x); former RK4 sub-steps "
          f"at the former g_min = 2 um, continuum loss "
          f"{co:.3f} s ({T / co:.2f} per CPU s, {co / cc:.2f}x the cost)")
    print(f"target >= 1 s of phonation per second of one core (cavity): {'met' if cc <= T else 'NOT met'}; "
          f">= 1.5 s: {'met' if 1.5 * cc <= T else 'NOT met'}")

if __name__ == "__main__":
    main()
