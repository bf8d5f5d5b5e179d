"""Measure the times of `make run` that docs/sweeps.md quotes (cold and warm cache) and write them with
load and date.  The first commands' own compile times (cold and warm `threshold --json`, cold
`simulate`) are docs/performance.md's ``performance`` block (``scripts/performance_report.py``), not
measured here again.

    .venv/bin/python scripts/timings.py           # print the block
    .venv/bin/python scripts/timings.py --write   # also rewrite the `timings` block of docs/sweeps.md

Each step runs as its own process, as a user would run it, twice: with an empty numba cache of
its own (``NUMBA_CACHE_DIR`` pointed at a new directory, so every kernel it uses is compiled, as
on a fresh clone) and again with that cache warm.  ``make run`` is its two commands: the default study's
sweep on 2 workers and its maps.  The machine's cores and load average (before and after) are
written beside the times, because on a shared machine they move the times by a factor of several.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(argv: list[str], env: dict) -> float:
    """Wall time [s] of ``python -m phonation_sweep ARGV`` (raises if it fails)."""
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-m", "phonation_sweep", *argv], cwd=ROOT, env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.monotonic() - t0


def measure() -> dict:
    """The wall times [s] of each step, cold and warm, and the machine's state."""
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="timings_") as tmp:
        env = {**os.environ, "MPLBACKEND": "Agg",
               "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        cube = str(Path(tmp) / "default.nc")
        steps = {
            "sweep": ["sweep", "studies/default.toml", "--out", cube, "--workers", "2", "--force", "--quiet"],
            "maps": ["plot", "map", cube, "--var", "auto"],
        }
        times = {}
        for name, argv in steps.items():     # each step on its own empty cache, then again on it warm
            cache_dir = {"NUMBA_CACHE_DIR": str(Path(tmp) / f"numba_cache_{name}")}
            for cache in ("cold", "warm"):
                print(f"timing {name} ({cache} cache)...", file=sys.stderr, flush=True)
                times[(name, cache)] = _run(argv, {**env, **cache_dir})
    return {"times": times, "load": (load0, os.getloadavg()[0]), "cores": os.cpu_count(),
            "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}


def _fmt(t: float) -> str:
    return f"{t:.0f} s" if t < 90 else f"{int(t // 60)} min {t % 60:02.0f} s"


def block(m: dict) -> str:
    """The `timings` block: a table of the measured times, with date, cores and load."""
    t = m["times"]
    rows = [("`make run`, its sweep: `sweep studies/default.toml --workers 2` (2700 points)", "sweep"),
            ("`make run`, its maps: `plot map results/default.nc --var auto`", "maps")]
    lines = [f"Measured by `scripts/timings.py` on {m['date']}, {m['cores']} cores, load average "
             f"{m['load'][0]:.1f} before and {m['load'][1]:.1f} after (a shared machine: under other load the "
             "times differ by a factor of several):", "",
             "| step | empty numba cache (fresh clone) | warm cache |", "|---|---|---|"]
    for text, name in rows:
        lines.append(f"| {text} | {_fmt(t[(name, 'cold')])} | {_fmt(t[(name, 'warm')])} |")
    run_cold = t[("sweep", "cold")] + t[("maps", "cold")]
    run_warm = t[("sweep", "warm")] + t[("maps", "warm")]
    lines += ["", f"`make run` as a whole (after the venv is installed): {_fmt(run_cold)} with an empty cache, "
              f"{_fmt(run_warm)} warm.  The difference between the columns is mostly numba compiling; what the "
              "first `threshold` and `simulate` commands compile, and how long, is in docs/performance.md "
              "(block `performance`, the cold and warm start-up rows)."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="rewrite the timings block of docs/sweeps.md")
    args = ap.parse_args(argv)
    text = block(measure())
    print(text)
    if args.write:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from airways_tables import write_blocks

        write_blocks({"timings": text})
    return 0


if __name__ == "__main__":
    sys.exit(main())
