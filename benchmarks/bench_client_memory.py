"""Peak resident memory of a sweep's client, per phase, for an interrupted and resumed ``.zarr`` run.

    python benchmarks/bench_client_memory.py [--points 100000,1000000] [--workers 2] [--interrupt 0.5]
                                             [--trace] [--write]

Runs the command line ``phonation-sweep sweep STUDY --out X.zarr --workers N`` (the client code of
the real runs: the rerun rule, the size check, the local cluster, saving, finalising, the summary)
in a child process on the eta x gap grid of ``bench_large_store.py``, with a synthetic point
(``tests/sweep_drivers.point_with_messages``: no solver, so that the grid can be large and the
client's own work dominates; a message at about 7 % of the points, like the real solver's divergence
edge), sends it Ctrl-C when a fraction ``--interrupt`` of the chunks is saved, then runs the same
command again, which resumes (as ``bench_large_store.py`` does with the real solver).  The child
samples its own RSS every 0.05 s (``shared.MemorySampler``) and books it to the phase it is in:

* ``prepare``: the rerun rule (``resume.prepare_output``), ``verify``: the check of the saved chunks
  before the run, ``running``: the chunks on the cluster, ``finalize``: the finished store made a
  result (records, message table, attributes), ``compact``: its rewrite into shards, ``summary``:
  the summary line (a verified read of the result), ``other``: the rest (start-up, the cluster).

Prints, per size, the peak of each phase of the resumed run and the peak of the interrupted one,
and the growth of the overall peak per point between the sizes (bytes per point: what the client
holds per point of the grid).  ``--trace`` also books tracemalloc's peak (Python and numpy
allocations) per phase (slower).  ``--write`` puts the figures into the ``client_memory`` block of
docs/sweeps.md.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from shared import MemorySampler     # benchmarks/shared.py (this script's folder is on the path)

ROOT = Path(__file__).resolve().parents[1]
PHASES = ("prepare", "verify", "running", "finalize", "compact", "summary", "other")


class PhaseMeter:
    """RSS (and optionally tracemalloc) peaks per phase; phases nest (a stack)."""

    def __init__(self, trace: bool = False):
        self.trace = trace
        self.rss = dict.fromkeys(PHASES, 0)
        self.traced = dict.fromkeys(PHASES, 0)
        self.stack = ["other"]
        self.top: dict[str, list[str]] = {}
        if trace:
            import tracemalloc

            tracemalloc.start()
        self.meter = MemorySampler(every=0.05, book=self._book)

    def _book(self, rss: int, _children: int) -> None:
        ph = self.stack[-1]
        self.rss[ph] = max(self.rss[ph], rss)

    def _switch(self, leaving: bool = False) -> None:
        self.meter.sample()
        if self.trace:
            import tracemalloc

            ph = self.stack[-1]
            self.traced[ph] = max(self.traced[ph], tracemalloc.get_traced_memory()[1])
            tracemalloc.reset_peak()
            if leaving:     # what is still allocated when the phase ends, by line (the largest)
                stats = tracemalloc.take_snapshot().statistics("lineno")[:8]
                self.top[ph] = [f"{st.size / 1e6:.1f} MB in {st.count} blocks: {st.traceback[0]}" for st in stats]

    def wrap(self, owner, name: str, phase: str) -> None:
        """Book the time inside ``owner.name`` (a function or method) to ``phase``."""
        fn = getattr(owner, name)

        def wrapped(*a, **kw):
            self._switch()
            self.stack.append(phase)
            try:
                return fn(*a, **kw)
            finally:
                self._switch(leaving=True)
                self.stack.pop()
        setattr(owner, name, wrapped)

    def result(self) -> dict:
        self._switch()
        self.meter.stop()
        return {"rss": {k: v / 1e6 for k, v in self.rss.items()},
                "traced": {k: v / 1e6 for k, v in self.traced.items()} if self.trace else None,
                "top": self.top}


def child(toml: str, out: str, workers: int, trace: bool) -> int:
    """One run of the command line with the synthetic point; prints ``PHASES {json}`` at the end."""
    signal.signal(signal.SIGINT, signal.default_int_handler)   # also when started in the background
    sys.path[:0] = [str(ROOT / "tests")]
    import functools

    from sweep_drivers import point_with_messages

    from phonation_sweep.cli.main import main
    from phonation_sweep.sweeps import resume, store, sweep as sw, sweep_summary

    meter = PhaseMeter(trace)
    meter.wrap(resume, "prepare_output", "prepare")
    meter.wrap(store.CheckpointStore, "verify", "verify")
    meter.wrap(sw, "_run_distributed", "running")
    meter.wrap(store.CheckpointStore, "finalize", "finalize")
    meter.wrap(store.CheckpointStore, "compact", "compact")
    meter.wrap(sweep_summary, "sweep_summary", "summary")
    sw.run_sweep = functools.partial(sw.run_sweep, point_fn=point_with_messages)   # the CLI imports it per call
    rc = main(["sweep", toml, "--out", out, "--workers", str(workers)])
    print("PHASES " + json.dumps({"rc": rc, **meter.result()}), flush=True)
    return rc


def _records(store: Path) -> int:
    d = store / "chunk_record" / "c"
    return len(list(d.iterdir())) if d.is_dir() else 0


def _run_child(toml: Path, store: Path, workers: int, trace: bool, stop_at: int | None) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), str(ROOT),
                                                        os.environ.get("PYTHONPATH", "")])}
    cmd = [sys.executable, __file__, "--child", str(toml), str(store), "--workers", str(workers)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd + (["--trace"] if trace else []), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    sent = False
    while proc.poll() is None:
        if stop_at is not None and not sent and _records(store) >= stop_at:
            proc.send_signal(signal.SIGINT)
            sent = True
        time.sleep(0.1)
    out, err = proc.communicate()
    line = next((ln for ln in out.splitlines() if ln.startswith("PHASES ")), None)
    if line is None:
        raise RuntimeError(f"the child printed no PHASES line (rc {proc.returncode}): {err[-2000:]}")
    return {**json.loads(line[7:]), "wall": time.perf_counter() - t0, "err": err}


def measure(points: int, workers: int, base: Path, interrupt: float, trace: bool) -> dict:
    sys.path[:0] = [str(ROOT / "benchmarks")]
    from bench_large_store import study_toml

    from phonation_sweep.sweeps.study import load_study

    where = base / f"p{points}"
    shutil.rmtree(where, ignore_errors=True)
    where.mkdir(parents=True)
    toml, n = study_toml(where / "large.toml", points)
    study = load_study(toml)
    store = where / "large.zarr"
    try:
        first = _run_child(toml, store, workers, trace, max(1, int(interrupt * study.n_chunks)))
        saved = _records(store)
        second = _run_child(toml, store, workers, trace, None)
        if second["rc"] != 0:
            raise RuntimeError(f"the resumed run failed (rc {second['rc']}): {second['err'][-2000:]}")
    finally:
        shutil.rmtree(where, ignore_errors=True)
    return {"n": n, "chunks": study.n_chunks, "saved": saved, "first": first, "second": second}


def _line(r: dict) -> str:
    from bench_large_store import goal_verdict

    s, f = r["second"]["rss"], r["first"]["rss"]
    phases = ", ".join(f"{p} {s[p]:.0f}" for p in PHASES if s[p])
    peak_phase = max(PHASES, key=lambda p: s[p])
    text = (f"{r['n']:,} points, {r['chunks']} chunks: the run interrupted at {r['saved']} chunks peaked at "
            f"{max(f.values()):.0f} MB; the resumed run peaked at {s[peak_phase]:.0f} MB ({peak_phase}), per phase "
            f"(MB): {phases}; {r['first']['wall']:.0f} s + {r['second']['wall']:.0f} s; the client's peak "
            f"{peak(r):.0f} MB ({goal_verdict(peak(r), r['n'])})")
    if r["second"].get("traced"):
        t = r["second"]["traced"]
        text += "; tracemalloc peaks (MB): " + ", ".join(f"{p} {t[p]:.1f}" for p in PHASES if t[p])
    return text


def peak(r: dict) -> float:
    """The client's peak over both runs [MB]."""
    return max(max(r["first"]["rss"].values()), max(r["second"]["rss"].values()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", default="100000,1000000", help="comma-separated grid sizes (about; square grids)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--interrupt", type=float, default=0.5, help="fraction of chunks saved before Ctrl-C")
    ap.add_argument("--trace", action="store_true", help="also tracemalloc's peak per phase (slower)")
    ap.add_argument("--write", action="store_true", help="write the figures into docs/sweeps.md (block client_memory)")
    ap.add_argument("--child", nargs=2, metavar=("TOML", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return child(*args.child, args.workers, args.trace)
    base = Path(tempfile.mkdtemp(prefix="client_memory_"))
    load0 = os.getloadavg()[0]
    print(f"load {load0:.1f} on {os.cpu_count()} cores; synthetic point, {args.workers} workers", flush=True)
    rows = []
    for p in (int(x) for x in args.points.split(",")):
        rows.append(measure(p, args.workers, base, args.interrupt, args.trace))
        print(_line(rows[-1]), flush=True)
        for ph, lines in rows[-1]["second"].get("top", {}).items():     # --trace: what each phase left allocated
            print(f"  allocated at the end of {ph}:\n    " + "\n    ".join(lines), flush=True)
    shutil.rmtree(base, ignore_errors=True)
    growth = ""
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        per = (peak(b) - peak(a)) * 1e6 / (b["n"] - a["n"])
        growth = (f"\n\nThe client's peak grows by {per:.0f} B per point of the grid from {a['n']:,} to "
                  f"{b['n']:,} points.")
    print(growth.strip())
    if args.write:
        sys.path.insert(0, str(ROOT / "scripts"))
        from airways_tables import write_blocks

        write_blocks({"client_memory": (
            f"Measured with `benchmarks/bench_client_memory.py --points {args.points} --workers {args.workers} --write` "
            f"(synthetic point with a message at 7 % of the points, Ctrl-C at {args.interrupt:.0%} of the chunks, then "
            f"resumed; load average {load0:.0f}-{os.getloadavg()[0]:.0f} on {os.cpu_count()} cores shared with other "
            "jobs; RSS of the client process, which holds the local scheduler):\n\n"
            + "\n".join(f"- {_line(r)}" for r in rows) + growth)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
