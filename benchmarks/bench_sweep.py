"""Throughput of a threshold sweep: serial in-process against 1-worker and N-worker LocalClusters.

    python benchmarks/bench_sweep.py [--points 1200] [--workers 2] [--check 1.7]

Both runs do the same study (eta x gap, criticality "none") after a warm-up, so numba's JIT
(or cache load) is not timed: in-process by one point, on the cluster by one task per worker.
Each is timed ``--repeat`` times and the best is kept (as timeit does: the machine is shared).
Prints points per second for each and the ratios to serial; ``--check R`` exits with 1 if the ratio is
below R.
"""
from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from distributed import Client

from phonation_sweep.sweeps.cluster import local_cluster
from phonation_sweep.sweeps.study import parse_study
from phonation_sweep.sweeps.sweep import evaluate_point, run_chunk, run_sweep

from shared import eta_gap_study, reference_threshold   # benchmarks/shared.py (the script's directory)


def bench_study(points: int, chunk_size: int | None = None):
    """The eta x gap map of about ``points`` points (``shared.eta_gap_study``)."""
    n = max(2, int(round(math.sqrt(points))))
    extra = {"chunk_size": chunk_size} if chunk_size else {}
    return parse_study(eta_gap_study(n, **extra), name="bench")


def today_point(study, values):
    """A point as main at 3bc1d3c evaluated it (``shared.reference_threshold``: issue 17's baseline)."""
    return {"status": "ok", "message": "",
            **reference_threshold(study.params_at(values), **study.threshold.kwargs()).to_dict()}


def _warm(study):
    evaluate_point(study, study.point(0))
    return True


def _cpu() -> float:
    """CPU seconds (user + system) of this process so far."""
    import psutil

    t = psutil.Process().cpu_times()
    return t.user + t.system


def _chunks_cpu(study, point_fn=None) -> float:
    """CPU s of this process for ``run_chunk`` over every chunk of ``study`` (serial)."""
    c0 = _cpu()
    for k in range(study.n_chunks):
        run_chunk(study, k, point_fn)
    return _cpu() - c0


def _timed(fn, *args, client=None, **kw) -> tuple[float, float]:
    """(wall s, CPU s of this process and of the client's workers) of one call."""
    cpu0 = _cpu() + (sum(client.run(_cpu).values()) if client is not None else 0.0)
    t0 = time.perf_counter()
    fn(*args, client=client, **kw) if client is not None else fn(*args, **kw)
    wall = time.perf_counter() - t0
    cpu1 = _cpu() + (sum(client.run(_cpu).values()) if client is not None else 0.0)
    return wall, cpu1 - cpu0


def _cluster(n_workers, study):
    """A warmed LocalCluster of ``n_workers`` and its client; (cluster, client, start s, warm-up s).
    The sweep's own cluster (``sweeps.cluster.local_cluster``, what ``sweep --workers`` starts):
    every listener on 127.0.0.1 on a free port, no dashboard (two clusters never ask for one port)."""
    t0 = time.perf_counter()
    cluster = local_cluster(n_workers)
    client = Client(cluster)
    t_start = time.perf_counter() - t0
    workers = list(client.scheduler_info()["workers"])
    client.gather([client.submit(_warm, study, workers=[w], pure=False) for w in workers])
    return cluster, client, t_start, time.perf_counter() - t0 - t_start


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=1200, help="approximate number of grid points")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the larger LocalCluster")
    ap.add_argument("--chunk-size", type=int, default=None, help="points per task (default: the study's)")
    ap.add_argument("--repeat", type=int, default=3, help="timings of each mode; the best is kept")
    ap.add_argument("--check", type=float, default=None, help="fail unless distributed/serial >= this")
    ap.add_argument("--json", default=None, help="write the figures to this JSON file")
    ap.add_argument("--today-points", type=int, default=400,
                    help="points of the serial run with today's per-point method (0: skip)")
    args = ap.parse_args(argv)

    logging.getLogger("distributed").setLevel(logging.ERROR)
    study = bench_study(args.points, args.chunk_size)
    print(f"study: {study.n_points} threshold points in {study.n_chunks} chunks of {study.chunk_size}")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        _warm(study)
        if args.today_points:
            small = bench_study(args.today_points, args.chunk_size)
            today_point(small, small.point(0))
            w, c = _timed(run_sweep, small, Path(tmp) / "today.nc", serial=True, progress=False,
                          point_fn=today_point)
            w2, c2 = _timed(run_sweep, small, Path(tmp) / "now.nc", serial=True, progress=False)
            # what a worker spends per point: the chunk function over every chunk (model build,
            # search, packing), without the client's store writes and cube (fixed per run and chunk)
            k1, k2 = (min(_chunks_cpu(small, fn) for _ in range(2)) for fn in (today_point, None))
            n = small.n_points
            today = {"points": n, "chunk_size": small.chunk_size, "ms_cpu_today": 1e3 * k1 / n,
                     "ms_cpu_now": 1e3 * k2 / n, "ms_run_today": 1e3 * c / n, "ms_run_now": 1e3 * c2 / n}
            print(f"serial, {n} points in chunks of {small.chunk_size}: per point in the chunk function, today's "
                  f"method {1e3 * k1 / n:.2f} ms CPU, now {1e3 * k2 / n:.2f} ms ({k1 / k2:.1f}x); the whole "
                  f"run_sweep (store, cube) {1e3 * c / n:.2f} and {1e3 * c2 / n:.2f} ms")
        one, two = _cluster(1, study), _cluster(args.workers, study)
        times: dict[str, list[float]] = {"serial": [], "one": [], "two": []}
        try:  # round robin, so that the load of a shared machine hits every mode alike
            for i in range(args.repeat):
                times["serial"].append(_timed(run_sweep, study, Path(tmp) / f"s{i}.nc", serial=True, progress=False))
                times["one"].append(_timed(run_sweep, study, Path(tmp) / f"o{i}.nc", client=one[1], progress=False))
                times["two"].append(_timed(run_sweep, study, Path(tmp) / f"t{i}.nc", client=two[1], progress=False))
        finally:
            for cluster, client, *_ in (one, two):
                client.close()
                cluster.close()
    t_serial, t_one, t_dist = (min(t[0] for t in times[m]) for m in ("serial", "one", "two"))
    c_serial, c_one, c_dist = (min(t[1] for t in times[m]) for m in ("serial", "one", "two"))
    s1, w1, t_start, t_warm = one[2], one[3], two[2], two[3]
    rs, r1, rd = (study.n_points / t for t in (t_serial, t_one, t_dist))
    print(f"best of {args.repeat} runs each")
    print(f"serial:      {rs:8.1f} points/s  ({t_serial:.2f} s, {1e3 * t_serial / study.n_points:.2f} ms/point)")
    print(f"1 worker:    {r1:8.1f} points/s  ({t_one:.2f} s; cluster start {s1:.1f} s, warm-up {w1:.1f} s, not timed)")
    print(f"{args.workers} workers:   {rd:8.1f} points/s  ({t_dist:.2f} s; "
          f"cluster start {t_start:.1f} s, warm-up {t_warm:.1f} s, not timed)")
    print(f"ratio 1 worker / serial:    {r1 / rs:6.2f}   (points/s)")
    print(f"ratio {args.workers} workers / serial:   {rd / rs:6.2f}   (points/s)")
    print(f"CPU per point (client + workers; load-independent): serial {1e3 * c_serial / study.n_points:.2f} ms, "
          f"1 worker {1e3 * c_one / study.n_points:.2f} ms, {args.workers} workers {1e3 * c_dist / study.n_points:.2f} ms")
    if args.json:
        import json

        Path(args.json).write_text(json.dumps({
            "load": os.getloadavg()[0], "points": study.n_points, "chunk_size": study.chunk_size,
            "workers": args.workers, "wall_serial": t_serial, "wall_one": t_one, "wall_two": t_dist,
            "ratio_one": r1 / rs, "ratio_two": rd / rs, "ms_cpu_serial": 1e3 * c_serial / study.n_points,
            "ms_cpu_one": 1e3 * c_one / study.n_points, "ms_cpu_two": 1e3 * c_dist / study.n_points,
            "today": today if args.today_points else None}, indent=1))
    if args.check is not None and rd / rs < args.check:
        print(f"speed-up {rd / rs:.2f} is below {args.check}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
