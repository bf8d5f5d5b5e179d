"""Generate the blocks of docs/performance.md (``performance``, ``search_cost``) from the benchmarks.

    .venv/bin/python scripts/performance_report.py [--points 10000] [--grid 50] [--write]
    .venv/bin/python scripts/performance_report.py --block search_cost [--write]   # that block alone

Runs, each in its own process so that nothing is warm that should not be:
* ``benchmarks/bench_threshold.py --grid N --default-study``: one threshold of the preset and
  the grids, today's (reference) search beside the fast one;
* ``benchmarks/bench_sweep.py --points P``: a P-point threshold map serial, on 1 and on 2 worker
  processes, and today's per-point method on a smaller map;
* ``phonation-sweep threshold --json`` cold (an empty ``NUMBA_CACHE_DIR``) and warm (CPU s), and
  ``simulate --U0 2.8 --duration 0.01`` cold on an empty cache of its own;
* ``benchmarks/bench_simulate.py 1.0 --no-numpy``: simulated s per CPU s of 1 s runs at 2.8 m/s (pressure: 2400 Pa) on
  each inlet, the error-controlled integrator beside the fixed RK4 step (today's) in the same process.
and ``scripts/search_statistics.py`` (block ``search_cost``: the search's eigen-solves per point, the
benchmark map's median U0_crit, the cost outside the search, a chunk's store write; several minutes).
Prints the blocks; ``--write`` puts them into docs/performance.md.  Takes several minutes (the cold
compile and the 10^4-point map); the load average is part of the table, since the machine is shared.
``--block search_cost`` measures and writes only that block.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

#: issue 17's measurements of main at 3bc1d3c where no same-process baseline exists (start-up)
ISSUE_TODAY = {"cold_threshold": "22.9 s (issue, idle, wall)", "warm_threshold": "0.86 s (issue, wall)",
               "cold_simulate": "19 s (issue, after threshold's compile, wall)"}


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg", **extra)
    return env


def _run_json(args, timeout=7200):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out.json"
        subprocess.run([sys.executable, *args, "--json", str(out)], cwd=ROOT, env=_env(), check=True,
                       timeout=timeout, stdout=sys.stderr)
        return json.loads(out.read_text())


def _cpu_of(cmd, env, stderr=None) -> float:
    """CPU seconds (user + system) of a child process (its stderr appended to the list ``stderr``
    if one is given)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    run = subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL, timeout=1800,
                         stderr=subprocess.PIPE if stderr is not None else None, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if stderr is not None:
        stderr.append(run.stderr)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _startup_env(cache: str) -> dict:
    """The environment of a start-up measurement: an empty numba cache of its own (``cache``) and
    Python's bytecode files used as an installed package has them (the tree is byte-compiled
    first: PYTHONDONTWRITEBYTECODE, if set here, would make every start compile the sources)."""
    env = _env(NUMBA_CACHE_DIR=cache)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def startup() -> dict:
    """CPU s of the command line's first results, each on an empty numba cache of its own (cold)
    with the default tier rule (``--jit auto``, cli/tier.py): ``threshold --json`` cold and warm
    (best of 3), ``simulate --U0 2.8 --duration 0.01`` cold, and ``simulate --duration 0.2`` (what
    ``make seed`` runs) cold in each tier and with auto, to show that auto takes the cheaper one;
    and the compiled tier's own cold compile (``threshold --json --jit on``, then warm)."""
    subprocess.run([sys.executable, "-m", "compileall", "-q", "phonation_sweep"], cwd=ROOT, check=True)
    th = [sys.executable, "-m", "phonation_sweep", "threshold", "--json"]
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = _startup_env(cache)
        out["cold"] = _cpu_of(th, env)
        out["warm"] = min(_cpu_of(th, env) for _ in range(3))
    with tempfile.TemporaryDirectory() as cache:
        env = _startup_env(cache)
        out["compile_on"] = _cpu_of([*th, "--jit", "on"], env)
        out["warm_on"] = min(_cpu_of([*th, "--jit", "on"], env) for _ in range(2))

    def simulate(duration, jit, cache, stderr=None):
        cmd = [sys.executable, "-m", "phonation_sweep", "simulate", "--U0", "2.8", "--duration", str(duration),
               "--out", str(Path(cache) / "sim.nc"), "--jit", jit]
        return _cpu_of(cmd, _startup_env(cache), stderr)

    said = []
    for key, duration, jit in (("cold_simulate", 0.01, "auto"), ("seed_auto", 0.2, "auto"),
                               ("seed_off", 0.2, "off"), ("seed_on", 0.2, "on")):
        with tempfile.TemporaryDirectory() as cache:
            out[key] = simulate(duration, jit, cache, said if key == "seed_auto" else None)
    # the tier auto ran: its stderr line says interpreted, the compiled cold path says compiling
    out["seed_auto_tier"] = "interpreted" if "solver interpreted" in said[0] else "compiled"
    return out


def _met(ok: bool) -> str:
    return "met" if ok else "**not met**"


def verdict(rows) -> str:
    """The sentence saying which goals are met, from the rows' flags (``_met``), never written by hand."""
    met = [r[0] for r in rows if r[4] == _met(True)]
    not_met = [r[0] for r in rows if r[4] == _met(False)]
    say = lambda names: "; ".join(names) if names else "none"   # noqa: E731
    return f"Goals not met: {say(not_met)}.  Goals met: {say(met)}."


def simulate_rows(sim: dict) -> list[tuple]:
    """The nonlinear integrator's rows (``benchmarks/bench_simulate.py --json``): per inlet, simulated s
    per CPU s of the default against the fixed RK4 step run in the same process, goal and flag, with
    the load average around that inlet's runs."""
    rows = []
    for r in sim["inlets"]:
        lo, hi = min(r["load"]), max(r["load"])
        rows.append((f"{r['inlet']} inlet, {r.get('drive', 'U0 = 2.8 m/s')} ({r['duration']:g} s runs, load {lo:.1f}-{hi:.1f}): simulated s "
                     f"per CPU s", f"{r['rate_fixed']:.2f} (fixed RK4, same process)",
                     f"{r['rate_now']:.2f} ({r['ratio']:.1f}x; {r['n_eval'] / r['duration']:.3g} rate evaluations "
                     f"per simulated s)", f">= {r['goal']:g}", _met(r["rate_now"] >= r["goal"])))
    return rows


def render(th: dict, sw: dict, st: dict, loads: list[float], sim: dict | None = None) -> str:
    g, d = th["grid"], th.get("default_study")
    t = sw["today"]
    rows = [
        ("threshold per point inside a sweep (CPU of the chunk function, model build included)",
         f"{t['ms_cpu_today']:.2f} ms", f"{t['ms_cpu_now']:.2f} ms", "<= 0.5 ms", _met(t["ms_cpu_now"] <= 0.5)),
        (f"one threshold of the preset, criticality none (CPU)", f"{th['preset_none']['ms_today']:.2f} ms",
         f"{th['preset_none']['ms_fast']:.2f} ms", "", ""),
        (f"one threshold of the preset, criticality lyapunov (the CLI default)",
         f"{th['preset_lyapunov']['ms_today']:.2f} ms", f"{th['preset_lyapunov']['ms_fast']:.2f} ms", "", ""),
        (f"{sw['points']}-point threshold map, {sw['workers']} workers (wall)", "about 40 s (issue, idle)",
         f"{sw['wall_two']:.1f} s", "<= 10 s (10^4 points, idle)", _met(sw["wall_two"] <= 10)),
        (f"{sw['workers']} workers / serial; 1 worker / serial (points/s)", "1.74; 1.05 (issue)",
         f"{sw['ratio_two']:.2f}; {sw['ratio_one']:.2f}", ">= 1.8; >= 0.95",
         _met(sw["ratio_two"] >= 1.8 and sw["ratio_one"] >= 0.95)),
        ("cold `threshold --json`, empty NUMBA_CACHE_DIR (CPU, --jit auto)",
         ISSUE_TODAY["cold_threshold"], f"{st['cold']:.1f} s", "<= 8 s", _met(st["cold"] <= 8)),
        ("cold `simulate --U0 2.8 --duration 0.01`, empty NUMBA_CACHE_DIR (CPU, --jit auto)",
         ISSUE_TODAY["cold_simulate"], f"{st['cold_simulate']:.1f} s", "<= 12 s", _met(st["cold_simulate"] <= 12)),
        ("warm `threshold --json` (CPU, --jit auto)", ISSUE_TODAY["warm_threshold"],
         f"{st['warm']:.2f} s", "<= 0.5 s", _met(st["warm"] <= 0.5)),
        ("cold `simulate --duration 0.2` (`make seed`): auto (the tier it ran); interpreted; compiled (CPU)", "",
         f"{st['seed_auto']:.1f} ({st['seed_auto_tier']}); {st['seed_off']:.1f}; {st['seed_on']:.1f} s",
         "auto runs the cheaper tier", _met(st["seed_off" if st["seed_auto_tier"] == "interpreted" else "seed_on"]
                                           <= min(st["seed_off"], st["seed_on"]))),
        ("the compiled tier's own cold compile: `threshold --json --jit on`, empty cache; then warm (CPU)",
         ISSUE_TODAY["cold_threshold"], f"{st['compile_on']:.1f} s; {st['warm_on']:.2f} s", "", ""),
        (f"U0_crit, {g['n']} x {g['n']} eta x gap grid: largest relative difference", "", f"{g['max_rel_diff_U0_crit']:.1e}",
         "<= 5e-4", _met(g["max_rel_diff_U0_crit"] <= 5e-4)),
        (f"kind agreeing, {g['n']} x {g['n']} grid", "", f"{100 * g['kind_agreement']:.2f} %", ">= 99.5 %",
         _met(g["kind_agreement"] >= 0.995)),
    ]
    if d:
        rows += [(f"U0_crit, studies/default.toml ({d['points']} points): largest relative difference", "",
                  f"{d['max_rel_diff_U0_crit']:.1e}", "<= 5e-4", _met(d["max_rel_diff_U0_crit"] <= 5e-4)),
                 ("kind agreeing, studies/default.toml", "", f"{100 * d['kind_agreement']:.2f} %", ">= 99.5 %",
                  _met(d["kind_agreement"] >= 0.995))]
    rows += simulate_rows(sim) if sim else []
    lines = ["| what | today | now | goal | |", "|---|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {e} | {f} |" for a, b, c, e, f in rows]
    lines += ["", verdict(rows)]
    lines += ["", f"Measured on {os.cpu_count()} cores shared with other work: load average "
              f"{min(loads):.1f}-{max(loads):.1f} during the run (an idle machine has about 0; the wall "
              f"times and the worker ratios scale with the load, the CPU times much less).  \"today\" is "
              f"main at 3bc1d3c's method run in the same process (``search=\"reference\"``, no geometry cache, "
              f"the critical mode described) except where marked \"issue\" (start-up: no same-process "
              f"baseline; the issue's own measurement).  Serial CPU per point of the {sw['points']}-point map: "
              f"{sw['ms_cpu_serial']:.2f} ms; with 1 and {sw['workers']} workers (client + workers) "
              f"{sw['ms_cpu_one']:.2f} and {sw['ms_cpu_two']:.2f} ms; {sw['chunk_size']} points per task.  The "
              f"first row is the CPU of the chunk function (what a worker runs: model build, search, "
              f"packing) over a {t['points']}-point map in chunks of {t.get('chunk_size', '?')}, today's "
              f"point method against now's; with the client's store writes and the cube of that small "
              f"map (fixed costs per run and per chunk) it is {t.get('ms_run_today', float('nan')):.2f} "
              f"and {t.get('ms_run_now', float('nan')):.2f} ms."]
    mism = g.get("kind_mismatch") or []
    if mism:
        lines += ["", "Points of the grid whose kind differs (eta, gap [m]): " + "; ".join(
            f"({w[0]:.3g}, {w[1]:.3g}): today {k0} at {u0:.4f} m/s, fast {k1} at {u1:.4f} m/s"
            for w, k0, u0, k1, u1 in mism) + "."]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=10000, help="points of the sweep benchmark's map")
    ap.add_argument("--grid", type=int, default=50, help="N of the N x N eta x gap accuracy grid")
    ap.add_argument("--repeat", type=int, default=1, help="timings of each sweep mode (best kept)")
    ap.add_argument("--write", action="store_true", help="rewrite the block(s) in docs/performance.md")
    ap.add_argument("--block", choices=("search_cost",), default=None,
                    help="measure and write only this block (search_cost: several minutes)")
    args = ap.parse_args(argv)
    import search_statistics

    cost = search_statistics.render(search_statistics.measure())
    if args.block == "search_cost":
        print(cost)
        if args.write:
            from airways_tables import write_blocks

            write_blocks({"search_cost": cost})
        return 0
    loads = [os.getloadavg()[0]]
    th = _run_json(["benchmarks/bench_threshold.py", "--grid", str(args.grid), "--default-study"])
    loads.append(os.getloadavg()[0])
    sw = _run_json(["benchmarks/bench_sweep.py", "--points", str(args.points), "--repeat", str(args.repeat)])
    loads.append(os.getloadavg()[0])
    st = startup()
    loads.append(os.getloadavg()[0])
    sim = _run_json(["benchmarks/bench_simulate.py", "1.0", "--no-numpy"])
    loads.append(os.getloadavg()[0])
    text = render(th, sw, st, loads, sim)
    print(text + "\n\n" + cost)
    if args.write:
        from airways_tables import write_blocks

        write_blocks({"performance": text, "search_cost": cost})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
