"""Convergence of F0 and peak impact stress at U0 = 2.8 m/s under dt and grid refinement, and
their sensitivity to the closure gap; prints Markdown tables (used in docs/verification.md)."""
import numpy as np

from phonation_sweep.analysis.measures import vibration_measures
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.solvers.threshold import find_threshold


def measures(ds, t_settle=0.1):
    """(F0, peak impact stress, max gap) of the dt/grid table: the mean impact rate [Hz], the largest
    impact stress [Pa] and the largest gap [m] after ``t_settle`` [s]."""
    if ds.attrs["status"] != "ok":
        return np.nan, np.nan, np.nan
    imp = ds.impact_time.values
    imp = imp[imp > t_settle]
    late = ds.time.values > t_settle
    return 1 / np.mean(np.diff(imp)), ds.impact_stress.values[late].max(), ds.gap.values[late].max()


def run_measures(ds):
    """(state, F0 [Hz], peak impact stress [Pa], max gap [m]) of the closure table, as
    ``phonation-sweep measures`` reports them (``vibration_measures``: F0 the cycle rate, the stress
    the per-cycle peak averaged over the settled cycles), and the largest gap over those cycles."""
    m = vibration_measures(ds)
    settled = m["settled"] and np.isfinite(m["F0"])
    gmax = float(ds.gap.values[ds.time.values >= m["transient_length"]].max()) if settled else np.nan
    return m["state"], m["F0"], m["peak_impact_stress"], gmax


def main():
    p = get_preset("sidlof2005")
    print("| dt [s] | n_body | F0 [Hz] | peak impact stress [Pa] | max gap [mm] | U0_crit [m/s] |")
    print("|---|---|---|---|---|---|")
    for dt, nb in ((4e-5, 32), (2e-5, 64), (1e-5, 128), (5e-6, 256)):
        q = p.with_overrides({"dt": dt, "n_body": nb})
        F0, s, gmax = measures(simulate(q, 2.8, 0.3))
        u = find_threshold(q, criticality="none", tol=1e-6).U0_crit
        print(f"| {dt:g} | {nb} | {F0:.3f} | {s:.1f} | {gmax*1e3:.4f} | {u:.5f} |")
    print()
    print("| g_closure [mm] | state | F0 [Hz] | peak impact stress [Pa] | max gap [mm] |")
    print("|---|---|---|---|---|")
    for gc in (0.04e-3, 0.03e-3, 0.02e-3, 0.015e-3, 0.01e-3, 0.005e-3, 0.0025e-3):
        state, F0, s, gmax = run_measures(simulate(p.with_overrides({"g_closure": gc}), 2.8, 0.3))
        print(f"| {gc*1e3:g} | {state} | {F0:.3f} | {s:.1f} | {gmax*1e3:.4f} |")


if __name__ == "__main__":
    main()
