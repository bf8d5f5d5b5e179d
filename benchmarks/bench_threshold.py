"""Threshold speed and accuracy: the fast search against today's (reference) search in one process.

    python benchmarks/bench_threshold.py [--grid 50] [--default-study] [--json out.json]

1. One point of the preset (criticality none and lyapunov): ms per threshold, both searches
   (today's lyapunov: the reference search, the mode description and the Lyapunov coefficient
   with one ``Model.rate`` call per stencil point), and the plain NumPy/SciPy path of ``numpy_reference.py`` (the original 20 ms target).
2. A grid of eta x gap (``--grid N``: N x N over the default study's ranges, eta 1.1-5,
   gap 0.05-0.8 mm log) and, with ``--default-study``, every point of studies/default.toml:
   CPU per point with the model build included (today: every geometry built anew and the
   critical mode described; fast: cached geometry, no mode description, as a sweep does),
   the largest relative difference of U0_crit where both are finite and the share of points
   whose kind agrees.  Goals of issue 17: <= 0.5 ms per point, U0_crit within 0.05 %, kind at
   >= 99.5 % of points.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
ROOT = Path(__file__).resolve().parents[1]

from phonation_sweep.physics.model import Model  # noqa: E402
from phonation_sweep.physics.presets import get_preset  # noqa: E402
from phonation_sweep.solvers.lyapunov import first_lyapunov_coefficient  # noqa: E402
from phonation_sweep.solvers.threshold import find_threshold  # noqa: E402
from shared import PointByPoint, reference_threshold  # noqa: E402  (benchmarks/shared.py)


def _cpu_per(fn, n):
    fn()
    t0 = time.process_time()
    for _ in range(n):
        r = fn()
    return (time.process_time() - t0) / n, r


def today_point(params, **kw):
    """Today's per-point work in a sweep (``shared.reference_threshold``): the model built from
    scratch, the reference search and the critical mode's description."""
    return reference_threshold(params, **kw)


def fast_point(params, **kw):
    """The sweep's per-point work now: cached geometry, the fast search, no mode description."""
    return find_threshold(Model.from_params(params), mode=False, **kw)


def grid_points(n):
    base = get_preset("sidlof2005")
    return [((float(e), float(g)), base.with_overrides({"eta": float(e), "gap": float(g)}))
            for e in np.linspace(1.1, 5.0, n) for g in np.geomspace(0.05e-3, 0.8e-3, n)]


def default_study_points():
    from phonation_sweep.sweeps.study import load_study

    st = load_study(ROOT / "studies" / "default.toml")
    return [(tuple(st.point(i).values()), st.params_at(st.point(i))) for i in range(st.n_points)], \
        st.threshold.kwargs()


def compare(points, kw):
    """Run both searches over ``points``; returns the summary dict."""
    t_ref = t_fast = 0.0
    worst, worst_at, same_kind, both, only, mismatch = 0.0, None, 0, 0, [], []
    for where, p in points:
        t0 = time.process_time()
        r = today_point(p, **kw)
        t1 = time.process_time()
        f = fast_point(p, **kw)
        t2 = time.process_time()
        t_ref += t1 - t0
        t_fast += t2 - t1
        if r.kind == f.kind and r.status == f.status:
            same_kind += 1
        else:
            mismatch.append((where, r.kind, r.U0_crit, f.kind, f.U0_crit))
        if np.isfinite(r.U0_crit) and np.isfinite(f.U0_crit):
            both += 1
            d = abs(f.U0_crit / r.U0_crit - 1)
            if d > worst:
                worst, worst_at = d, where
        elif np.isfinite(r.U0_crit) != np.isfinite(f.U0_crit):
            only.append(where)
    n = len(points)
    return {"points": n, "ms_today": 1e3 * t_ref / n, "ms_fast": 1e3 * t_fast / n,
            "speedup": t_ref / t_fast, "max_rel_diff_U0_crit": worst, "worst_at": worst_at,
            "both_finite": both, "kind_agreement": same_kind / n, "finite_in_one_only": only,
            "kind_mismatch": mismatch}


def _print_cmp(name, c):
    print(f"{name}: {c['points']} points, CPU per point (model build included): today {c['ms_today']:.2f} ms, "
          f"fast {c['ms_fast']:.3f} ms, ratio {c['speedup']:.1f}x")
    print(f"  U0_crit max |fast/today - 1| = {c['max_rel_diff_U0_crit']:.2e} over {c['both_finite']} points "
          f"(goal <= 5e-4; at {c['worst_at']}); kind agrees at {100 * c['kind_agreement']:.2f} % (goal >= 99.5 %); "
          f"finite in only one: {len(c['finite_in_one_only'])}")
    for where, k0, u0, k1, u1 in c["kind_mismatch"]:
        print(f"  kind differs at {where}: today {k0} at {u0:.5f} m/s, fast {k1} at {u1:.5f} m/s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=50, help="N for the N x N eta x gap grid (0: skip)")
    ap.add_argument("--default-study", action="store_true", help="also compare every point of studies/default.toml")
    ap.add_argument("--json", default=None, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    out = {"load": os.getloadavg()[0]}
    p = get_preset("sidlof2005")
    model = Model.from_params(p)
    t_ref, r = _cpu_per(lambda: find_threshold(model, criticality="none", search="reference"), 30)
    t_new, f = _cpu_per(lambda: find_threshold(model, criticality="none", mode=False), 30)
    V = np.array(r.V_eq)
    t_l1_old, l1_old = _cpu_per(lambda: first_lyapunov_coefficient(PointByPoint(model), r.U0_crit, V), 30)
    t_l1_new, l1_new = _cpu_per(lambda: first_lyapunov_coefficient(model, r.U0_crit, V), 30)
    t_ly, fl = _cpu_per(lambda: find_threshold(model), 30)
    rows = {"none": (t_ref, t_new, r, f), "lyapunov": (t_ref + t_l1_old, t_ly, r, fl)}
    for crit, (t_ref, t_new, r, f) in rows.items():
        print(f"preset, criticality {crit}: today {1e3 * t_ref:.2f} ms, fast {1e3 * t_new:.2f} ms "
              f"({t_ref / t_new:.1f}x); U0_crit {r.U0_crit:.6f} / {f.U0_crit:.6f} m/s, f_crit {r.f_crit:.4f} / "
              f"{f.f_crit:.4f} Hz")
        out[f"preset_{crit}"] = {"ms_today": 1e3 * t_ref, "ms_fast": 1e3 * t_new, "U0_today": r.U0_crit,
                                 "U0_fast": f.U0_crit}
    print(f"Lyapunov coefficient alone: one rate call per stencil point {1e3 * t_l1_old:.2f} ms, batched "
          f"{1e3 * t_l1_new:.2f} ms ({t_l1_old / t_l1_new:.1f}x); l1 {l1_old!r} / {l1_new!r}"
          f" ({'identical' if l1_old == l1_new else 'DIFFERENT'})")
    out["lyapunov"] = {"ms_today": 1e3 * t_l1_old, "ms_fast": 1e3 * t_l1_new, "identical": l1_old == l1_new}
    from numpy_reference import numpy_threshold

    t0 = time.process_time()
    u = numpy_threshold(model)
    print(f"plain numpy/scipy path: U0_crit = {u:.5f} m/s, {1e3 * (time.process_time() - t0):.0f} ms "
          f"(target of the compiled path: <= 20 ms)")
    if args.grid:
        c = compare(grid_points(args.grid), {"criticality": "none"})
        _print_cmp(f"eta x gap grid {args.grid} x {args.grid}", c)
        out["grid"] = {**c, "n": args.grid}
    if args.default_study:
        pts, kw = default_study_points()
        c = compare(pts, kw)
        _print_cmp("studies/default.toml", c)
        out["default_study"] = c
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main()
