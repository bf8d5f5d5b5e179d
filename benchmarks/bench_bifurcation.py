"""CPU time of a branch of periodic orbits and of points of a ``[bifurcation]`` study, with ratios
against 1 s of plain time integration run in the same process (the baseline).

CPU time (``time.process_time``) is measured, not wall time: the machine may be shared.

1. The branch of the default preset (flow inlet) from the Hopf point to U0 = 3 m/s, both pieces
   joined at the closure corner (about 50 orbits), with Newton's corrector (the CLI's, careful)
   and with the quasi-Newton corrector (``continuation.broyden_correct``).  Target: a branch of
   about 50 orbits in at most 60 s of one core.
2. Points of ``studies/hysteresis_cavity.toml`` (cavity inlet), fast path (the study's default)
   and careful path (``fast = false``): CPU per point, the fold and width of the fast path against
   the careful one, and the 10 x 10 study on 2 workers extrapolated from the CPU per point
   (target <= 15 min).

    .venv/bin/python benchmarks/bench_bifurcation.py [--points 0,99]
"""
import argparse
import dataclasses
import time
import tomllib
from pathlib import Path

from phonation_sweep.physics.model import Model
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.continuation import bifurcation_branch
from phonation_sweep.solvers.orbits import OrbitProblem
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.solvers.threshold import find_threshold

STUDY = Path(__file__).resolve().parents[1] / "studies" / "hysteresis_cavity.toml"


def cpu(fn):
    """(fn(), CPU seconds of this process)."""
    t0 = time.process_time()
    out = fn()
    return out, time.process_time() - t0


def fold_of(br):
    folds = [p for p in br.special if p["kind"] == "fold"]
    return folds[0]["value"] if folds else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", default="0,99", help="flat indices of the study points (default 0,99: "
                    "the grid's corners)")
    args = ap.parse_args()
    model = Model.from_params(get_preset("sidlof2005"))
    simulate(model, 2.8, 0.01)                      # warm-up (compilation)
    ds, base = cpu(lambda: simulate(model, 2.8, 1.0))
    print(f"baseline: 1 s of simulated vibration at 2.8 m/s in {base:.2f} s CPU ({ds.attrs['n_impacts']} impacts)")
    th = find_threshold(model)
    folds = {}
    for name, qn in (("Newton (careful, the CLI's)", False), ("quasi-Newton", True)):
        br, c = cpu(lambda: bifurcation_branch(OrbitProblem(model), th, 0.3, 3.0, quasi_newton=qn))
        n = len(br.orbits)
        folds[qn] = fold_of(br)
        print(f"branch, {name}: {n} orbits in {c:.1f} s CPU ({c / n * 1e3:.0f} ms per orbit), fold "
              f"U0 = {folds[qn]:.6f} m/s; ratio branch / baseline {c / base:.1f}; target <= 60 s per 50 "
              f"orbits: {'met' if c <= 60 * n / 50 else 'NOT met'}")
    print(f"fold (corner) quasi-Newton / Newton - 1 = {folds[True] / folds[False] - 1:+.2e}")

    from phonation_sweep.sweeps.study import parse_study
    from phonation_sweep.sweeps.sweep import evaluate_point

    fast = parse_study(tomllib.loads(STUDY.read_text()), name="bench")
    careful = dataclasses.replace(fast, bifurcation=dataclasses.replace(fast.bifurcation, fast=False))
    simulate(Model.from_params(fast.params_at(fast.point(0))), 2.0, 0.01)    # warm-up of the cavity kernel
    cpus = {True: [], False: []}
    for i in (int(k) for k in args.points.split(",")):
        r = {}
        for is_fast, st in ((True, fast), (False, careful)):
            r[is_fast], c = cpu(lambda: evaluate_point(st, st.point(i)))
            cpus[is_fast].append(c)
        f, s = r[True], r[False]
        print(f"  point {i} {fast.point(i)}: fast {cpus[True][-1]:.1f} s CPU, careful {cpus[False][-1]:.1f} s "
              f"CPU (ratio {cpus[False][-1] / cpus[True][-1]:.2f}); U0_offset_fold {s['U0_offset_fold']:.6f} m/s, "
              f"fast/careful - 1 = {f['U0_offset_fold'] / s['U0_offset_fold'] - 1:+.1e}; hysteresis_width "
              f"{s['hysteresis_width']:.5f} m/s, {f['hysteresis_width'] / s['hysteresis_width'] - 1:+.1e}; "
              f"amplitude_at {f['amplitude_at'] / s['amplitude_at'] - 1:+.1e}; {f['bifurcation_status']}")
    per = sum(cpus[True]) / len(cpus[True])
    per_c = sum(cpus[False]) / len(cpus[False])
    print(f"[bifurcation] study ({STUDY.name}): {per:.1f} s CPU per point fast, {per_c:.1f} s careful "
          f"(ratio {per_c / per:.2f}); a 10 x 10 grid on 2 workers would take about {100 * per / 2 / 60:.1f} "
          f"min fast, {100 * per_c / 2 / 60:.1f} min careful (extrapolated from CPU per point, ignoring "
          f"worker start-up; target <= 15 min: {'met' if 100 * per / 2 <= 900 else 'NOT met'})")


if __name__ == "__main__":
    main()
