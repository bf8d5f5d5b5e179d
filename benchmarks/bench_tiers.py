"""The constants of the command line's tier rule (``phonation_sweep/cli/tier.py``) measured again:
the CPU of each workload's work alone in an interpreted and a compiled process (imports excluded;
a simulation after a 1 ms warm-up run, which takes the compile and the first run's one-time
costs; a threshold on its first call), printed beside the constant the rule uses and their
ratio.  The rule only orders two costs that differ by 10x or more, so a ratio within about 2 of 1
keeps its choices.  Usage: python benchmarks/bench_tiers.py [--json FILE]"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: name -> (preset overrides, what, keyword arguments, the rule's constant: key of the table, inlet)
WORKLOADS = {
    "threshold, flow inlet": ({}, "threshold", {}, ("THRESHOLD_S", "flow")),
    "threshold, cavity inlet": ({"inlet": "cavity"}, "threshold", {}, ("THRESHOLD_S", "cavity")),
    "threshold, pressure inlet": ({"inlet": "pressure", "L_supra": 680.0}, "threshold", {}, ("THRESHOLD_S", "pressure")),
    "threshold with all sensitivities, flow inlet": ({}, "threshold", {"sensitivities": "all"},
                                                     ("SENSITIVITIES", "flow")),
    "simulate, flow inlet (per simulated s)": ({}, "simulate", {"U0": 2.8}, ("SIMULATE_S", "flow")),
    "simulate, cavity inlet (per simulated s)": ({"inlet": "cavity"}, "simulate", {"U0": 2.8},
                                                 ("SIMULATE_S", "cavity")),
    "simulate, pressure inlet (per simulated s)": ({"inlet": "pressure", "L_supra": 680.0}, "simulate",
                                                   {"U0": None, "P_lung": 2400.0}, ("SIMULATE_S", "pressure")),
}
#: simulated seconds timed per tier (the interpreted tier runs about 100x slower)
DURATION = {"off": 0.03, "on": 0.3}

_CHILD = """
import json, sys, time
from phonation_sweep.physics.presets import get_preset
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.solvers.threshold import find_threshold
overrides, what, kw, duration = json.loads(sys.argv[1])
p = get_preset("sidlof2005").with_overrides(overrides)
def work(d):
    return find_threshold(p, **kw) if what == "threshold" else simulate(p, duration=d, **kw)
if what == "simulate":      # the first run's one-time costs (the compile, xarray's first Dataset)
    work(0.001)
c = time.process_time()
work(duration)
cpu = time.process_time() - c
print(json.dumps(cpu / duration if what == "simulate" else cpu))
"""


def measure(name: str, jit: str) -> float:
    """CPU s of workload ``name``'s work in a fresh process of tier ``jit`` (on/off)."""
    overrides, what, kw, _ = WORKLOADS[name]
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", PHONATION_SWEEP_JIT=jit)
    arg = json.dumps([overrides, what, kw, DURATION[jit]])
    out = subprocess.run([sys.executable, "-c", _CHILD, arg], cwd=ROOT, env=env, capture_output=True,
                         text=True, check=True, timeout=3600)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    from phonation_sweep.cli import tier

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    args = ap.parse_args(argv)
    load = [os.getloadavg()[0]]
    rows = {}
    print(f"{'workload':46s} {'interpreted':>12s} {'rule':>8s} {'ratio':>6s} {'compiled':>9s}")
    for name, (*_, constant) in WORKLOADS.items():
        off, on = measure(name, "off"), measure(name, "on")
        if constant[0] == "SENSITIVITIES":      # a factor on the threshold's own constant
            rule = tier.THRESHOLD_S[constant[1]] * tier.SENSITIVITIES_FACTOR
        else:
            rule = getattr(tier, constant[0])[constant[1]]
        rows[name] = {"interpreted": off, "compiled": on, "rule": rule}
        print(f"{name:46s} {off:12.3f} {rule:8.3g} {off / rule:6.2f} {on:9.3f}", flush=True)
    load.append(os.getloadavg()[0])
    print(f"CPU s (simulate: CPU s per simulated s); load average {min(load):.1f}-{max(load):.1f} on "
          f"{os.cpu_count()} cores")
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "load": load}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
