"""A large threshold study to a .zarr result with the real solver, interrupted once and resumed.

    python benchmarks/bench_large_store.py [--points 20000] [--workers 2] [--interrupt 0.5]
                                           [--signal int|kill] [--out DIR] [--write]

Runs ``phonation-sweep sweep`` (the command line, the real threshold solver: no synthetic point)
on an eta x gap grid of about ``--points`` points into ``X.zarr`` on a local cluster of
``--workers`` processes; when a fraction ``--interrupt`` of the chunks is saved it sends the
command SIGINT (Ctrl-C) or SIGKILL, then runs the same command again, which resumes.  Prints the
wall time of both runs, the peak resident memory of the client and of the largest worker (psutil,
sampled every 0.2 s), the chunks computed twice, the files and the bytes per point of the finished
store, and the time and memory of opening it and taking a mean over all points.  It checks the
result: every point present and verified (``phonation-sweep verify``).  ``--write`` puts the
figures into the ``large_store`` block of docs/sweeps.md.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

from shared import MemorySampler     # benchmarks/shared.py (this script's folder is on the path)

ROOT = Path(__file__).resolve().parents[1]


def study_toml(path: Path, points: int) -> tuple[Path, int]:
    side = max(2, round(math.sqrt(points)))
    from shared import eta_gap_toml     # benchmarks/shared.py: the map of bench_sweep.py too

    path.write_text(eta_gap_toml(side))
    return path, side * side


#: issue 19's goal for the client's peak resident memory at 10^6 points [MB]
GOAL_MB = 400


def goal_verdict(client_mb: float, n: int) -> str:
    """Whether ``client_mb`` meets issue 19's goal (<= :data:`GOAL_MB` at 10^6 points), in words."""
    if n < 1_000_000:
        return f"the goal of {GOAL_MB} MB is set for 10^6 points"
    return (f"{'meets' if client_mb <= GOAL_MB else 'misses'} issue 19's goal of at most {GOAL_MB} MB "
            f"at 10^6 points")


def records(store: Path) -> int:
    d = store / "chunk_record" / "c"
    return len(list(d.iterdir())) if d.is_dir() else 0


def run(cmd: list[str], store: Path, stop_at: int | None, sig: int) -> dict:
    """Run ``cmd``, sampling memory; send ``sig`` when ``stop_at`` chunk records exist."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    meter = MemorySampler(proc.pid, every=0.2, children=True)
    load = [os.getloadavg()[0]] * 2     # the 1-minute load average's least and largest, sampled
    sent = False
    while proc.poll() is None:
        now = os.getloadavg()[0]
        load = [min(load[0], now), max(load[1], now)]
        if stop_at is not None and not sent and records(store) >= stop_at:
            proc.send_signal(sig)
            sent = True
        time.sleep(0.2)
    out, err = proc.communicate()
    client, worker = meter.stop()
    return {"rc": proc.returncode, "wall": time.perf_counter() - t0, "client": client / 1e6,
            "worker": worker / 1e6, "out": out.strip(), "err": err.strip(), "load": load}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=20_000, help="about this many points (a square grid)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--interrupt", type=float, default=0.5, help="fraction of chunks saved before the interrupt")
    ap.add_argument("--signal", choices=("int", "kill"), default="int", help="Ctrl-C (SIGINT) or SIGKILL")
    ap.add_argument("--out", default=None, help="directory for the store (default: a temporary one)")
    ap.add_argument("--write", action="store_true", help="write the figures into docs/sweeps.md (block large_store)")
    args = ap.parse_args(argv)
    base = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="large_store_"))
    base.mkdir(parents=True, exist_ok=True)
    toml, n = study_toml(base / "large.toml", args.points)
    store = base / "large.zarr"
    for old in (store, Path(f"{store}.lock")):      # start from nothing
        shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "phonation_sweep", "sweep", str(toml), "--out", str(store),
           "--workers", str(args.workers)]
    from phonation_sweep.sweeps.study import load_study

    study = load_study(toml)
    load0 = os.getloadavg()[0]
    print(f"study: {n} threshold points in {study.n_chunks} chunks of {study.chunk_size}, {args.workers} workers; "
          f"load {load0:.1f} on {os.cpu_count()} cores")
    sig = signal.SIGINT if args.signal == "int" else signal.SIGKILL
    first = run(cmd, store, max(1, int(args.interrupt * study.n_chunks)), sig)
    saved = records(store)
    print(f"run 1: interrupted ({args.signal}) after {first['wall']:.0f} s, rc {first['rc']}, {saved} of "
          f"{study.n_chunks} chunks saved; peak RSS client {first['client']:.0f} MB, worker {first['worker']:.0f} MB; "
          f"last line: {first['err'].splitlines()[-1] if first['err'] else ''}")
    second = run(cmd, store, None, sig)
    print(f"run 2: resumed, {second['wall']:.0f} s, rc {second['rc']}; peak RSS client {second['client']:.0f} MB, "
          f"worker {second['worker']:.0f} MB; {second['out']}")
    redone = [ln for ln in second["err"].splitlines() if "redone" in ln or "waiting on" in ln]
    print("  " + ("\n  ".join(redone) if redone else "nothing redone"))
    total = first["wall"] + second["wall"]
    files = [p for p in store.rglob("*") if p.is_file()]
    size = sum(p.stat().st_size for p in files)
    print(f"total {total:.0f} s = {1e3 * total * args.workers / n:.1f} ms of worker time per point "
          f"({1e3 * total / n:.2f} ms wall per point); store: {len(files)} files, {size / 1e6:.2f} MB, "
          f"{size / n:.1f} B per point on disk")
    v = subprocess.run([sys.executable, "-m", "phonation_sweep", "verify", str(store)], capture_output=True, text=True)
    print(f"verify: rc {v.returncode}: {v.stdout.strip()[:120]}")

    from phonation_sweep.sweeps.sweep import open_cube

    rss0 = psutil.Process().memory_info().rss
    t0 = time.perf_counter()
    with open_cube(store) as ds:
        mean = float(ds["U0_crit"].mean())
        sizes = dict(ds.sizes)
    t_open, rss_open = time.perf_counter() - t0, (psutil.Process().memory_info().rss - rss0) / 1e6
    print(f"open_cube + mean over {n} points (each chunk checked): {t_open:.1f} s, "
          f"RSS +{rss_open:.0f} MB; mean U0_crit {mean:.4g} m/s over {sizes}")
    ok = second["rc"] == 0 and v.returncode == 0
    if args.write and ok:
        import sys as _sys

        _sys.path.insert(0, str(ROOT / "scripts"))
        from airways_tables import write_blocks

        lo = min(first["load"][0], second["load"][0])
        hi = max(first["load"][1], second["load"][1])
        client = max(first["client"], second["client"])
        write_blocks({"large_store": (
            f"Measured with `benchmarks/bench_large_store.py --points {args.points} --workers {args.workers} --write` "
            f"(the real threshold solver, load average {lo:.0f}-{hi:.0f} during the runs on {os.cpu_count()} cores shared with "
            f"other jobs): {n:,} points in {study.n_chunks} chunks, interrupted with "
            f"{'Ctrl-C' if args.signal == 'int' else 'SIGKILL'} when {saved} chunks were saved, then resumed "
            f"({'nothing redone' if not redone else '; '.join(redone)}).  Wall time {first['wall']:.0f} s + "
            f"{second['wall']:.0f} s, i.e. {1e3 * total * args.workers / n:.0f} ms of worker time per point under "
            f"this load (each run includes starting the cluster); peak resident memory of the client "
            f"{client:.0f} MB ({goal_verdict(client, n)}), of a worker "
            f"{max(first['worker'], second['worker']):.0f} MB; "
            f"the finished store: {len(files)} files, {size / 1e6:.2f} MB, {size / n:.1f} B per point; "
            f"`open_cube` and a mean over all points, every chunk checked: {t_open:.1f} s, +{rss_open:.0f} MB.")})
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
