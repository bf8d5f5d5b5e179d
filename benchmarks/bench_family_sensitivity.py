"""Cost of a model family's local sensitivities (all parameters) against one family threshold, in
the same process: the Ishizaka & Flanagan (1972) preset and its asymmetric convergent variant
(``ASYMMETRIC_CONVERGENT`` of the preset module), find_threshold with criticality none (the study
default; the ramps of ``ramp`` cost seconds) at its default tol, then
family_threshold_sensitivities at its result, central and forward differences.  The threshold and
the sensitivities are timed alternately (best of 5 each, CPU time), so that a change of the load
falls on both alike.  Say the load (uptime) with it."""
import os
import time

from phonation_sweep.physics.presets import get_preset
from phonation_sweep.physics.presets.ishizaka_flanagan1972 import ASYMMETRIC_CONVERGENT
from phonation_sweep.solvers.family_sensitivity import family_threshold_sensitivities
from phonation_sweep.solvers.threshold import find_threshold

from bench_sensitivity import _best_pair   # noqa: E402  (benchmarks/ is the script's directory)


def main():
    print(f"load average: {os.getloadavg()[0]:.2f} (1 min)")
    base = get_preset("ishizaka_flanagan1972")
    for label, p in (("IF72", base), ("asym", base.with_overrides(ASYMMETRIC_CONVERGENT))):
        res = find_threshold(p, criticality="none")
        for diff in ("central", "forward"):
            sens = family_threshold_sensitivities(p, res, difference=diff)
            t_thr, t_s = _best_pair(lambda: find_threshold(p, criticality="none"),
                                    lambda: family_threshold_sensitivities(p, res, difference=diff), 5,
                                    time.process_time)
            print(f"{label:>5s} {diff:>7s}: one threshold {t_thr * 1e3:6.1f} ms, sensitivities of {len(sens)} "
                  f"parameters {t_s * 1e3:6.1f} ms = {t_s / t_thr:4.1f}x one threshold")


if __name__ == "__main__":
    main()
