"""Per-point statistics of the threshold search on the sweep benchmark's eta x gap map: the block
``search_cost`` of docs/performance.md (``scripts/performance_report.py --block search_cost --write``).

    .venv/bin/python scripts/search_statistics.py [--side 10] [--json out.json]

On the map of ``benchmarks/shared.py`` (eta 1.2-4 x gap 0.1-0.6 mm, side x side points, criticality
none), it measures:

* the kinds of the points and their median U0_crit (the compiled fast search);
* per point, the eigen-solves (calls of ``threshold_search._leading``: the characteristic quartic or a 4x4
  ``eigvals``) and the
  equilibria with their state matrices (calls of ``_growth``) of the fast and of the reference
  search, and the fast search's by phase (start, scan, regula falsi with the replayed bisection,
  plain bisection where a closure loses the equilibrium or regula falsi stops early, the final point, the
  check below a fold located): counted in a child process with numba's
  JIT disabled (``NUMBA_DISABLE_JIT=1``: the same algorithm run by the interpreter; its U0_crit is
  checked against the compiled one's);
* CPU per point of the compiled search by kind, and what a point costs outside the search: the chunk
  function (``sweep.run_chunk``: study point, overrides, model build, search, packing) against the
  search alone on models built beforehand, the two alternated, best of 3;
* the client's store write of one chunk of the 10^4-point map (``CheckpointStore.write`` of its
  400 points into a store that holds chunks already), best of 3, CPU and wall.

Takes several minutes on a shared machine (most of it the interpreted count: 9 min at load 13).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

#: the fast search's phases, by the kernel that calls ``_growth`` (the scan: ``_find_fast`` itself)
PHASES = {"_start": "start", "_refine": "regula falsi and replayed bisection", "_bisect": "plain bisection",
          "_conclude": "final point", "_at_fold": "fold check"}


def _study(side: int):
    from phonation_sweep.sweeps.study import parse_study
    from shared import eta_gap_study

    return parse_study(eta_gap_study(side), name="search_statistics")


def _points(side: int):
    st = _study(side)
    return st, [st.params_at(st.point(i)) for i in range(st.n_points)]


def count(side: int) -> dict:
    """The eigen-solves and ``_growth`` calls per point, fast (by phase) and reference search; run
    with NUMBA_DISABLE_JIT=1 (module globals are then looked up at each call and can be counted)."""
    from numba import config

    if not config.DISABLE_JIT:
        raise SystemExit("count() needs NUMBA_DISABLE_JIT=1 (it counts calls of the interpreted kernels)")
    from phonation_sweep.solvers import threshold as th
    from phonation_sweep.solvers import threshold_search as ts

    n = {"leading": 0, "growth": 0}
    phase = ["scan"]
    by_phase: dict[str, int] = {}

    def counted(fn, key):
        def wrapped(*a):
            n[key] += 1
            if key == "growth":
                by_phase[phase[-1]] = by_phase.get(phase[-1], 0) + 1
            return fn(*a)
        return wrapped

    def in_phase(fn, name):
        def wrapped(*a):
            phase.append(name)
            try:
                return fn(*a)
            finally:
                phase.pop()
        return wrapped

    for name in ("_growth", "_leading", *PHASES):
        if not hasattr(ts, name):
            raise SystemExit(f"threshold_search has no {name}: update scripts/search_statistics.py to the search")
    ts._leading = counted(ts._leading, "leading")
    ts._growth = th._growth = counted(ts._growth, "growth")
    for name, label in PHASES.items():
        setattr(ts, name, in_phase(getattr(ts, name), label))
    th._start = ts._start
    _, params = _points(side)
    rows = []
    for p in params:
        out = {}
        for search in ("fast", "reference"):
            n.update(leading=0, growth=0)
            by_phase.clear()
            r = th.find_threshold(p, criticality="none", mode=False, search=search)
            out[search] = {"kind": r.kind, "U0_crit": r.U0_crit, "eig": n["leading"], "growth": n["growth"],
                           "phases": dict(by_phase)}
        rows.append(out)
    return {"side": side, "rows": rows}


def _cpu() -> float:
    return time.process_time()


def timings(side: int, count_side: int, repeat: int = 3) -> dict:
    """Compiled: U0_crit and kind per point, CPU per point of the search by kind, of the chunk
    function against the search alone (alternated, best of ``repeat``), and a 400-point chunk's store
    write (best of ``repeat``)."""
    from phonation_sweep.physics.model import Model
    from phonation_sweep.solvers.threshold import find_threshold
    from phonation_sweep.sweeps.store import CheckpointStore
    from phonation_sweep.sweeps.sweep import run_chunk

    st, params = _points(side)
    kw = st.threshold.kwargs()
    models = [Model.from_params(p) for p in params]
    res = [find_threshold(m, mode=False, **kw) for m in models]       # warm (compile or cache load)
    per_kind: dict[str, list[float]] = {}
    for m, r in zip(models, res):
        c0 = _cpu()
        for _ in range(repeat):
            find_threshold(m, mode=False, **kw)
        per_kind.setdefault(r.kind, []).append((_cpu() - c0) / repeat)
    search, chunk = [], []
    for _ in range(repeat):          # alternated: a change of the load falls on both alike
        c0 = _cpu()
        for m in models:
            find_threshold(m, mode=False, **kw)
        search.append(_cpu() - c0)
        c0 = _cpu()
        for k in range(st.n_chunks):
            run_chunk(st, k)
        chunk.append(_cpu() - c0)
    big = _study(100)                  # the 10^4-point map: its chunks of study._default_chunk_size
    one = run_chunk(big, 0)
    cpu_w, wall_w = [], []
    with tempfile.TemporaryDirectory() as tmp:
        store = CheckpointStore(Path(tmp) / "s.zarr", big)
        for k in range(repeat + 1):     # chunk 0's numbers as chunks 0, 1, ...; the first write not timed
            c0, t0 = _cpu(), time.perf_counter()
            store.write(replace(one, k=k, flat_index=big.chunk_indices(k)))
            if k:
                cpu_w.append(_cpu() - c0)
                wall_w.append(time.perf_counter() - t0)
    U = np.array([r.U0_crit for r in res])
    _, small = _points(count_side)
    return {"side": side, "n": len(models), "kinds": [r.kind for r in res],
            "U0_crit_count_map": [find_threshold(q, mode=False, **kw).U0_crit for q in small],
            "median_U0_crit": float(np.nanmedian(U)) if np.isfinite(U).any() else float("nan"),
            "ms_search_by_kind": {k: 1e3 * float(np.mean(v)) for k, v in per_kind.items()},
            "ms_search": 1e3 * min(search) / len(models), "ms_chunk": 1e3 * min(chunk) / len(models),
            "chunk_points": big.chunk_size, "big_points": big.n_points, "big_chunks": big.n_chunks,
            "ms_write_cpu": 1e3 * min(cpu_w), "ms_write_wall": 1e3 * min(wall_w)}


def measure(side: int = 20, count_side: int = 6) -> dict:
    """Both parts: the count (a count_side x count_side map) in a child process without the JIT, the
    timings (side x side) here."""
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "count.json"
        env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_DISABLE_JIT="1")
        subprocess.run([sys.executable, __file__, "--count", "--count-side", str(count_side), "--json", str(out)],
                       cwd=ROOT, env=env, check=True, timeout=3600)
        counted = json.loads(out.read_text())
    loads.append(os.getloadavg()[0])
    t = timings(side, count_side)
    loads.append(os.getloadavg()[0])
    return {"count": counted, "timings": t, "loads": loads}


def _med(v) -> str:
    return f"{np.median(v):g}" if len(v) else "-"


def render(m: dict) -> str:
    """The block ``search_cost`` from ``measure``'s dict."""
    rows, t = m["count"]["rows"], m["timings"]
    same = sum(r["fast"]["U0_crit"] == u or (np.isnan(r["fast"]["U0_crit"]) and np.isnan(u))
               for r, u in zip(rows, t["U0_crit_count_map"]))
    kinds = [r["fast"]["kind"] for r in rows]
    lines = ["| kind | points | eigen-solves per point, fast search (median; mean) | reference search (median; mean) | "
             "equilibrium solves per point, fast (median) | CPU of the fast search per point (compiled) |",
             "|---|---|---|---|---|---|"]
    for k in sorted(set(kinds), key=lambda k: -kinds.count(k)):
        sel = [r for r, kk in zip(rows, kinds) if kk == k]
        fe, re_ = [r["fast"]["eig"] for r in sel], [r["reference"]["eig"] for r in sel]
        ms = t["ms_search_by_kind"].get(k)
        lines.append(f"| {k} | {len(sel)} | {_med(fe)}; {np.mean(fe):.1f} | {_med(re_)}; {np.mean(re_):.1f} | "
                     f"{_med([r['fast']['growth'] for r in sel])} | " + (f"{ms:.2f} ms |" if ms is not None else "- |"))
    flutter = [r for r, k in zip(rows, kinds) if k == "flutter"]
    phase_text = ""
    if flutter:
        names = ["start", "scan", *[v for v in PHASES.values() if v != "start"]]
        phase_text = ("  A flutter point's equilibrium solves in the fast search, by phase (median): " + ", ".join(
            f"{p} {_med([r['fast']['phases'].get(p, 0) for r in flutter])}" for p in names) + ".")
    folds = [r for r, k in zip(rows, kinds) if k == "divergence"]
    if folds:
        names = ["start", "scan", *[v for v in PHASES.values() if v != "start"]]
        phase_text += ("  A divergence point's, by phase (median): " + ", ".join(
            f"{p} {_med([r['fast']['phases'].get(p, 0) for r in folds])}" for p in names) + ".")
    ratio = sum(r["fast"]["eig"] for r in rows) / sum(r["reference"]["eig"] for r in rows)
    c, n = m["count"]["side"], t["side"]
    lo, hi = min(m["loads"]), max(m["loads"])
    return "\n".join(lines) + (
        f"\n\nOn the sweep benchmark's eta x gap map (eta 1.2-4, gap 0.1-0.6 mm, criticality none; {n} x {n} "
        f"points) the median U0_crit is {t['median_U0_crit']:.2f} m/s.  The counts (table, {c} x {c} points of the "
        f"same map) are of the same algorithm run by the interpreter (numba's JIT disabled; its U0_crit is the "
        f"compiled search's bit for bit at {same} of {len(rows)} points): an eigen-solve is one call of `_leading` (the characteristic quartic, or a 4x4 `eigvals`), an "
        f"equilibrium solve one call of `_growth` (an equilibrium and, where one is found, its state matrix; at a "
        f"divergence point one of them locates the fold); over "
        f"these points the fast search takes {ratio:.2f} of the reference's eigen-solves.{phase_text}  CPU per point "
        f"on the {n} x {n} map: the chunk function (`run_chunk`: study point, overrides, model arrays, search, "
        f"packing) {t['ms_chunk']:.2f} ms against the search alone on models built beforehand {t['ms_search']:.2f} ms "
        f"(alternated, best of 3), i.e. {t['ms_chunk'] - t['ms_search']:.2f} ms outside the search.  The client's "
        f"store write of one chunk of the {t['big_points']}-point map ({t['chunk_points']} points; {t['big_chunks']} "
        f"chunks) takes {t['ms_write_cpu']:.1f} ms CPU, {t['ms_write_wall']:.1f} ms wall (best of 3): "
        f"{t['big_chunks'] * t['ms_write_wall'] / 1e3:.2f} s of the client's wall time for the map.  Load average "
        f"{lo:.1f}-{hi:.1f} on {os.cpu_count()} shared cores (CPU times vary less with it than wall times).  "
        f"Generated by `scripts/performance_report.py --block search_cost --write` (`scripts/search_statistics.py`).")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=20, help="points per axis of the eta x gap map (timings)")
    ap.add_argument("--count-side", type=int, default=6, help="points per axis of the map the count runs on")
    ap.add_argument("--count", action="store_true", help="only the count (needs NUMBA_DISABLE_JIT=1)")
    ap.add_argument("--json", default=None, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    out = count(args.count_side) if args.count else measure(args.side, args.count_side)
    if args.json:
        Path(args.json).write_text(json.dumps(out, default=float))
    if not args.count:
        print(render(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
