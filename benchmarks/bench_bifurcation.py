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


def measure(points=(0, 99)) -> dict:
    """The figures :func:`main` prints, as a dict (``scripts/bifurcation_report.py speed`` writes them
    into docs/bifurcation.md): ``baseline`` (CPU s of 1 s simulated), ``branches`` (per corrector:
    orbits, CPU s, fold), ``points`` (per study point: its values, CPU s fast and careful, the careful
    results and fast / careful - 1), the load average before and after."""
    import os

    load0 = os.getloadavg()[0]
    model = Model.from_params(get_preset("sidlof2005"))
    simulate(model, 2.8, 0.01)                      # warm-up (compilation)
    ds, base = cpu(lambda: simulate(model, 2.8, 1.0))
    th = find_threshold(model)
    branches = []
    for name, qn in (("Newton (careful, the CLI's)", False), ("quasi-Newton", True)):
        br, c = cpu(lambda: bifurcation_branch(OrbitProblem(model), th, 0.3, 3.0, quasi_newton=qn))
        branches.append({"name": name, "quasi_newton": qn, "orbits": len(br.orbits), "cpu": c, "fold": fold_of(br)})

    from phonation_sweep.sweeps.study import parse_study
    from phonation_sweep.sweeps.sweep import evaluate_point

    fast = parse_study(tomllib.loads(STUDY.read_text()), name="bench")
    careful = dataclasses.replace(fast, bifurcation=dataclasses.replace(fast.bifurcation, fast=False))
    simulate(Model.from_params(fast.params_at(fast.point(0))), 2.0, 0.01)    # warm-up of the cavity kernel
    rows = []
    for i in points:
        r, c = {}, {}
        for is_fast, st in ((True, fast), (False, careful)):
            r[is_fast], c[is_fast] = cpu(lambda: evaluate_point(st, st.point(i)))
        f, s = r[True], r[False]
        rows.append({"index": i, "values": dict(fast.point(i)), "cpu_fast": c[True], "cpu_careful": c[False],
                     "careful": {k: s[k] for k in ("U0_offset_fold", "hysteresis_width", "amplitude_at")},
                     "rel_diff": {k: f[k] / s[k] - 1 for k in ("U0_offset_fold", "hysteresis_width", "amplitude_at",
                                                             "F0_at")},
                     "status": f["bifurcation_status"]})
    return {"baseline": base, "n_impacts": int(ds.attrs["n_impacts"]), "branches": branches, "points": rows,
            "study": STUDY.name, "load_before": load0, "load_after": os.getloadavg()[0], "cores": os.cpu_count()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", default="0,99", help="flat indices of the study points (default 0,99: "
                    "the grid's corners)")
    args = ap.parse_args()
    m = measure(tuple(int(k) for k in args.points.split(",")))
    base = m["baseline"]
    print(f"load average {m['load_before']:.2f} before, {m['load_after']:.2f} after ({m['cores']} cores)")
    print(f"baseline: 1 s of simulated vibration at 2.8 m/s in {base:.2f} s CPU ({m['n_impacts']} impacts)")
    for b in m["branches"]:
        n, c = b["orbits"], b["cpu"]
        print(f"branch, {b['name']}: {n} orbits in {c:.1f} s CPU ({c / n * 1e3:.0f} ms per orbit), fold "
              f"U0 = {b['fold']:.6f} m/s; ratio branch / baseline {c / base:.1f}; target <= 60 s per 50 "
              f"orbits: {'met' if c <= 60 * n / 50 else 'NOT met'}")
    newton, qn = m["branches"]
    print(f"fold (corner) quasi-Newton / Newton - 1 = {qn['fold'] / newton['fold'] - 1:+.2e}")
    for p in m["points"]:
        s, d = p["careful"], p["rel_diff"]
        print(f"  point {p['index']} {p['values']}: fast {p['cpu_fast']:.1f} s CPU, careful {p['cpu_careful']:.1f} s "
              f"CPU (ratio {p['cpu_careful'] / p['cpu_fast']:.2f}); U0_offset_fold {s['U0_offset_fold']:.6f} m/s, "
              f"fast/careful - 1 = {d['U0_offset_fold']:+.1e}; hysteresis_width "
              f"{s['hysteresis_width']:.5f} m/s, {d['hysteresis_width']:+.1e}; "
              f"amplitude_at {d['amplitude_at']:+.1e}; {p['status']}")
    per, per_c = study_minutes(m)
    cf, cc = (sum(p[k] for p in m["points"]) / len(m["points"]) for k in ("cpu_fast", "cpu_careful"))
    print(f"[bifurcation] study ({m['study']}): {cf:.1f} s CPU per point fast, {cc:.1f} s "
          f"careful (ratio {cc / cf:.2f}); a 10 x 10 grid on 2 workers would take about {per:.1f} "
          f"min fast, {per_c:.1f} min careful (extrapolated from CPU per point, ignoring "
          f"worker start-up; target <= 15 min: {'met' if per <= 15 else 'NOT met'})")


def study_minutes(m: dict) -> tuple[float, float]:
    """(fast, careful) minutes of the 10 x 10 study on 2 workers, extrapolated from the mean CPU per
    point of ``measure``'s points (worker start-up ignored)."""
    n = len(m["points"])
    return tuple(100 * sum(p[k] for p in m["points"]) / n / 2 / 60 for k in ("cpu_fast", "cpu_careful"))


if __name__ == "__main__":
    main()
