"""Where the CPU seconds of a run of ``simulate`` go, per inlet (the cases of bench_simulate.py):
the compiled integrator against the Python around it (checks, concatenation, the Dataset), the
right-hand side's share (at most: rate evaluations x the CPU of one evaluation at the run's own
open-glottis states, timed in one compiled loop; a closed glottis's costs less), the steps (accepted,
rejected, Rosenbrock-W), the evaluations per step and what they are for (the steps' stages, the
Rosenbrock-W steps' Jacobians, the output samples' diagnostics).  CPU time of this process, best of 3; the load is printed.
Usage: python benchmarks/profile_simulate.py [duration_s] [inlet ...]"""
import os
import sys
import time

import numpy as np

from bench_simulate import CASES, _timed
from phonation_sweep.physics.model import Model
from phonation_sweep.physics.presets import get_preset
import phonation_sweep.solvers.simulate as sim


def _states(model, ds):
    """The run's sampled states (every 5th, at most 10^4) as rows for ``Model.rates``."""
    cols = [ds[v].values for v in ("V1", "V2", "V1_dot", "V2_dot")]
    if model.n_state > 4:
        cols.append(ds["Q_in"].values / (2 * model.params.geometry.h))
    if model.n_state > 5:
        cols.append(ds["P_sub"].values)
    open_ = ds["is_open"].values[::5][:10000] > 0.5
    return np.ascontiguousarray(np.stack(cols, axis=1)[::5][:10000][open_])


def main():
    T = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
    only = set(sys.argv[2:])
    kernel_cpu = [0.0]
    counts = np.zeros(sim.N_STATS, dtype=np.int64)
    integrate = sim.integrate_adaptive

    def timed(*a):
        c0 = time.process_time()
        r = integrate(*a)
        kernel_cpu[0] += time.process_time() - c0
        counts[:] += r[15]
        return r

    sim.integrate_adaptive = timed
    p = get_preset("sidlof2005")
    print(f"load average at start: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); {T:g} s simulated, best of 3")
    for name, over, U0, P_lung, _ in CASES:
        if only and name not in only:
            continue
        m = Model.from_params(p.with_overrides(over))
        _timed(m, U0, P_lung, 0.01)                   # compile / load the cache
        best = None
        for _ in range(3):
            kernel_cpu[0] = 0.0
            counts[:] = 0
            ds, total = _timed(m, U0, P_lung, T)
            if best is None or total < best[0]:
                best = (total, kernel_cpu[0], ds, counts.copy())
        total, kern, ds, cnt = best
        Y = _states(m, ds)
        drive = P_lung if P_lung is not None else U0
        m.rates(Y[:2], drive, phase=1)                # compile / load the cache
        t_eval = np.inf
        for _ in range(5):
            c0 = time.process_time()
            m.rates(Y, drive, phase=1)
            t_eval = min(t_eval, (time.process_time() - c0) / len(Y))
        a = ds.attrs
        n_ev, n_acc, n_rej, n_w = (a["n_rate_evaluations"], a["n_steps_accepted"], a["n_steps_rejected"],
                                   a["n_steps_stiff"])
        print(f"{name:9s}: {T / total:.2f} simulated s per CPU s; CPU {total:.3f} s = integrator {kern:.3f} s + Python "
              f"{total - kern:.3f} s; {n_ev} rate evaluations x {t_eval * 1e6:.2f} us (open glottis) = "
              f"{n_ev * t_eval:.3f} s (at most {100 * n_ev * t_eval / total:.0f} % of the CPU: closed, it costs less); steps: {n_acc} explicit, "
              f"{n_w} Rosenbrock-W, {n_rej} rejected; {n_ev / max(1, n_acc + n_w):.1f} evaluations per accepted step; of the evaluations "
              f"{cnt[3] - cnt[4] - cnt[5]} by the steps' stages, {cnt[4]} by Rosenbrock-W Jacobians, {cnt[5]} by "
              f"the samples' diagnostics", flush=True)
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
